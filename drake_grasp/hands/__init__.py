"""Hands as data: what the scene, the sampler and the pipeline need of a gripper.

:func:`load_hand` returns a hand description by name. A description says which model to load,
which joints move the palm and the fingers, which bodies are the fingers (their collision
geometry is what touches the object), how the fingers are commanded and their force and stroke
limits; the limits are read from the model file, so the SDF is their one source. The interface
every description implements is listed in :mod:`drake_grasp.hands.radial`.
Implemented: ``"parallel_jaw"`` (:class:`~drake_grasp.hands.parallel_jaw.ParallelJawHand`) and
``"three_finger"`` (:class:`~drake_grasp.hands.radial.RadialHand` read from
models/three_finger_gripper.sdf) and ``"allegro"`` (:class:`~drake_grasp.hands.allegro.AllegroHand`,
Drake's Allegro model on our palm carriage; fingertip IK and J^T f torques, docs/allegro.md) and
``"panda"`` (:class:`~drake_grasp.hands.panda.PandaHand`, the Franka Panda hand built from
Franka's description, point pads; ``"panda_hydroelastic"`` the same with hydroelastic pads) and
``"robotiq_2f_85"`` (:class:`~drake_grasp.hands.robotiq.RobotiqHand`, the four-bar linkage
gripper of models/robotiq_2f_85); a ``*.yaml`` path is a description file
(:mod:`~drake_grasp.hands.description`, its other closing families
:mod:`~drake_grasp.hands.families`) and any other name may come from a plug-in (entry-point
group :data:`ENTRY_POINT_GROUP`). The
interface is :class:`~drake_grasp.hands.base.Hand`; :func:`register_hand` adds one.
"""

from __future__ import annotations

from pathlib import Path

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.allegro import AllegroHand
from drake_grasp.hands.base import Hand
from drake_grasp.hands.description import DescribedHand, is_description_path
from drake_grasp.hands.families import load_description
from drake_grasp.hands.panda import PandaHand
from drake_grasp.hands.parallel_jaw import ParallelJawHand
from drake_grasp.hands.radial import RadialHand
from drake_grasp.hands.robotiq import RobotiqHand
from drake_grasp.sim.object_spec import DEFAULT_HAND  # the configs' default hand spec

#: Hand name -> constructor (a new hand registers here: the CLI's --hand choices come from it).
HANDS = {
    "parallel_jaw": ParallelJawHand.from_model,
    "three_finger": RadialHand.from_model,
    "allegro": AllegroHand.from_model,
    "panda": PandaHand.from_model,
    # The same Panda with compliant hydroelastic pads (PandaHand.pad_model, docs/hands.md).
    "panda_hydroelastic": PandaHand.hydroelastic,
    "robotiq_2f_85": RobotiqHand.from_model,
}


def register_hand(name: str, factory) -> None:
    """Make ``load_hand(name)`` return ``factory()`` (a :class:`~drake_grasp.hands.base.Hand`):
    the one line a new hand adds (docs/hands.md). The CLI's ``--hand`` choices follow."""
    if not isinstance(name, str) or not name:
        raise GraspInputError(f"a hand's name must be a non-empty string, got {name!r}")
    HANDS[name] = factory


#: The entry-point group of hand plug-ins: ``name = "module:factory"``, the factory returns
#: a :class:`~drake_grasp.hands.base.Hand` (docs/hands.md "Plug-ins").
ENTRY_POINT_GROUP = "drake_grasp.hands"


def plugin_hands() -> dict:
    """The installed hand plug-ins: name -> entry point (group :data:`ENTRY_POINT_GROUP`)."""
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def hand_names() -> list[str]:
    """Every hand name ``load_hand`` takes: the registry's and the plug-ins'."""
    return sorted({*HANDS, *plugin_hands()})


def resolve_hand_spec(spec):
    """The spec a worker receives for the hand ``spec``: a name as it is, a description file's
    path made absolute (a worker may start elsewhere); GraspInputError for a file that is
    missing or a name that is neither registered nor a plug-in (checked before any job)."""
    if isinstance(spec, Hand):
        return spec
    if is_description_path(spec):
        path = Path(spec).expanduser().resolve()
        if not path.is_file():
            raise GraspInputError(f"hand description not found: {str(spec)!r}")
        return str(path)
    if not isinstance(spec, str) or (spec not in HANDS and spec not in plugin_hands()):
        raise GraspInputError(
            f"unknown hand {spec!r}; expected one of {hand_names()} or a description file (*.yaml)"
        )
    return spec


def load_hand(name_or_hand=DEFAULT_HAND):
    """The hand ``name_or_hand``: a registered name (:data:`HANDS`), a plug-in's name
    (:data:`ENTRY_POINT_GROUP`), the path of a description file (``*.yaml``,
    :mod:`drake_grasp.hands.description`), or a hand (returned as it is). The same function
    resolves the spec in the CLI, in process workers and in Ray workers."""
    if isinstance(name_or_hand, Hand):
        return name_or_hand
    if is_description_path(name_or_hand):
        return load_description(name_or_hand)
    if isinstance(name_or_hand, str) and name_or_hand in HANDS:
        return HANDS[name_or_hand]()
    plugins = plugin_hands() if isinstance(name_or_hand, str) else {}
    if name_or_hand not in plugins:
        raise GraspInputError(
            f"unknown hand {name_or_hand!r}; expected one of {hand_names()} or a description "
            "file (*.yaml)"
        )
    return _plugin_hand(name_or_hand, plugins[name_or_hand])


def _plugin_hand(name: str, entry_point) -> Hand:
    """The hand the plug-in ``entry_point`` makes (GraspInputError naming it when it fails or
    returns something else)."""
    try:
        hand = entry_point.load()()
    except GraspInputError:
        raise
    except Exception as exc:  # a third party's code: any failure is the plug-in's
        raise GraspInputError(
            f"hand plug-in {name!r} ({entry_point.value}) failed: {type(exc).__name__}: {exc}"
        ) from None
    if not isinstance(hand, Hand):
        raise GraspInputError(
            f"hand plug-in {name!r} ({entry_point.value}) returned {type(hand).__name__}, "
            "not a drake_grasp.hands.Hand"
        )
    return hand


def rest_pose_hand():
    """The hand whose opening a file object's rest pose fits
    (:func:`drake_grasp.objects.rest_pose.hand_opening`), whichever hand grasps it: the default
    hand, so that an object rests alike for every hand (the figures of benchmarks/RESULTS.md
    were measured at these rest poses)."""
    return load_hand(DEFAULT_HAND)


__all__ = [
    "DEFAULT_HAND",
    "ENTRY_POINT_GROUP",
    "HANDS",
    "AllegroHand",
    "DescribedHand",
    "Hand",
    "PandaHand",
    "ParallelJawHand",
    "RadialHand",
    "RobotiqHand",
    "hand_names",
    "load_description",
    "load_hand",
    "plugin_hands",
    "register_hand",
    "resolve_hand_spec",
    "rest_pose_hand",
]
