"""ObjectSpec: the object and hand fields of every config that grasps something, defined once.

:class:`~drake_grasp.sim.scene.SceneConfig`, :class:`~drake_grasp.sim.trial_types.GraspTrial`,
and the pipeline's ``run`` section
(:class:`~drake_grasp.pipeline.config.RunSection`) extend it, so that their YAML keys and
keyword arguments (``object``, ``hand``, ``scale``, ``mass``, ``friction``,
``torsional_friction``) and the way they turn into a :class:`GraspObject` are one definition.
"""

# No ``from __future__ import annotations``: pydrake's yaml_load_typed reads the fields'
# types from ``dataclasses.fields``, which must be types, not strings.
import dataclasses
from dataclasses import dataclass

from drake_grasp.objects.description import GraspObject
from drake_grasp.objects.load import load_object
from drake_grasp.sim.contracts import Hand

#: The hand spec of a config that names none (a run, a trial, the environment); defined with
#: the field it is the default of, re-exported as ``drake_grasp.hands.DEFAULT_HAND``.
DEFAULT_HAND = "parallel_jaw"


@dataclass
class ObjectSpec:
    """The object to grasp, its overrides and the hand (typed; readable from YAML).

    ``object`` names the description (:func:`~drake_grasp.objects.load.load_object`: a
    registered name, an SDF, URDF or mesh file, a ``package://`` URL); ``scale`` turns a mesh
    file's units into metres; ``mass`` [kg], ``friction`` (mu) and ``torsional_friction``
    (gamma [m]) override the object's own (None: from its model file or registry entry) for the
    optimiser and the simulation alike; ``hand`` is the hand's spec (a name, a plug-in's name
    or a ``*.yaml`` path), resolved above ``sim/`` (:func:`~drake_grasp.hands.load_hand`)."""

    object: str = "cube"
    hand: str = DEFAULT_HAND
    #: Mesh units to metres, for a mesh-file ``object``.
    scale: float = 1.0
    mass: float | None = None
    friction: float | None = None
    torsional_friction: float | None = None

    def grasp_object(self, hand: Hand, rest_opening: float) -> GraspObject:
        """The object description with these overrides: the one source of the mass, friction
        and shape every stage uses; a file's object at the rest pose that fits across
        ``rest_opening`` [m] (the opening of :func:`~drake_grasp.hands.rest_pose_hand`,
        :func:`drake_grasp.trials.rest_opening`), or its stable one when ``hand`` (the
        resolved hand ``self.hand`` names) asks for it (:meth:`GraspObject.resting`)."""
        obj = load_object(
            self.object,
            rest_opening=rest_opening,
            mass=self.mass,
            friction=self.friction,
            torsional_friction=self.torsional_friction,
            scale=self.scale,
        )
        return obj.resting(hand.stable_rest)

    def object_fields(self) -> dict:
        """This spec's fields by name (to build another config of the same object and hand)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(ObjectSpec)}


__all__ = ["DEFAULT_HAND", "ObjectSpec"]
