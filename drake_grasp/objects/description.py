"""GraspObject: the description of one object (fields, derived facts, overrides).

:func:`~drake_grasp.objects.load.load_object` builds them (:mod:`drake_grasp.objects` says where
each fact comes from); every stage reads its facts from one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from drake_grasp._validation import (
    MAX_TORSIONAL_FRICTION,
    as_bounded_float,
    as_finite_array,
    as_friction,
    as_mass,
    as_nonnegative_float,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.transforms import rotation_from_rpy
from drake_grasp.mechanics.wrenches import GRAVITY, gravity_wrench

#: Largest plausible object extent [m]: a mesh in millimetres read as metres is 1000x too big.
MAX_EXTENT = 2.0
#: Smallest object extent [m]: the fingers' pads are 1 mm spheres; a 5 um object (a mesh in
#: metres read with scale=0.001 twice) cannot be grasped or simulated.
MIN_EXTENT = 1e-3

#: Mesh files load_object reads (with trimesh).
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".gltf", ".glb")
#: mu of an object whose model declares none (plastic or cardboard on a rubber pad, about 0.5).
DEFAULT_FRICTION = 0.5
#: gamma [m] of a file's object (the soft-finger model's torsion |tau_n| <= gamma f_n): what the
#: simulated 2 x 2-sphere pads can give, about mu x 11 mm at mu = 0.5, not the thesis' 0.2 m
#: (large even for its 5 cm cube; README "Where we differ").
DEFAULT_TORSIONAL_FRICTION = 0.005


@dataclass(frozen=True, eq=False)
class GraspObject:
    """One object to grasp, with every fact the pipeline needs.

    Attributes:
        name: the object's name (the model's body name for registered objects).
        shape: the :class:`~drake_grasp.geometry.shapes.Shape` the position controllers use,
            in O.
        mass: m [kg].
        center_of_mass: p_O,com (3,) in O [m] (the origin for the shipped models).
        friction: mu of the object-finger contact; the simulation sets it on the object's and
            the fingers' geometries so that Drake's combination 2 mu1 mu2 / (mu1 + mu2) gives
            exactly this value.
        torsional_friction: gamma [m] of the soft-finger model (2.4).
        model_url: the model the simulation loads (``package://`` URL).
        body_name: the body in that model that is the object.
        rest_pose: X_WO at rest on the table, [x, y, z, roll, pitch, yaw] [m, rad]; a file's
            object rests as :mod:`drake_grasp.objects.rest_pose` chooses for the hand given
            to :func:`~drake_grasp.objects.load.load_object`.
        grasp_yaw: the palm yaw [rad], about W's z relative to the rest pose, of the default
            (centred) parallel-jaw grasp.
        friction_source: ``"model"`` (the file declares mu), ``"default"`` or ``"override"``.
        mass_properties_from: ``"model"``, ``"mesh"`` or ``"convex_hull"``.
        inertia: I_O about the centre of mass [kg m^2] when the object came from a file.
        collision_from: the simulated collision geometry: ``"model"`` (the file's own),
            ``"convex_hull"`` or ``"convex_decomposition"`` (a bare mesh's generated model).
        stable_rest_pose: a rest pose in which the object cannot roll (the centre of mass
            inside its support polygon: a can standing), when it differs from ``rest_pose``
            (a can lying on its side, across the parallel jaw's opening); None: the same.
    """

    name: str
    shape: object
    mass: float
    center_of_mass: np.ndarray
    friction: float
    torsional_friction: float
    model_url: str
    body_name: str
    rest_pose: tuple[float, ...]
    grasp_yaw: float = 0.0
    friction_source: str = "model"
    mass_properties_from: str = "model"
    inertia: np.ndarray | None = None
    collision_from: str = "model"
    stable_rest_pose: tuple[float, ...] | None = None

    def __post_init__(self):
        # The limits of the grasp model (drake_grasp._validation), so that every object
        # loaded is one a Grasp, the optimiser and the simulation accept.
        object.__setattr__(self, "mass", as_mass(self.mass))
        object.__setattr__(self, "friction", as_friction(self.friction))
        object.__setattr__(
            self,
            "torsional_friction",
            as_bounded_float(self.torsional_friction, "torsional_friction", MAX_TORSIONAL_FRICTION),
        )
        if self.inertia is not None:
            from drake_grasp.model_io.facts import check_inertia

            object.__setattr__(self, "inertia", check_inertia(self.inertia, f"{self.name} inertia"))
        com = as_finite_array(self.center_of_mass, "center_of_mass", (3,))
        object.__setattr__(self, "center_of_mass", com)
        pose = as_finite_array(self.rest_pose, "rest_pose", (6,))
        object.__setattr__(self, "rest_pose", tuple(float(v) for v in pose))

    @property
    def rest_rotation(self) -> np.ndarray:
        """R_WO at rest (numpy, Drake's roll-pitch-yaw convention)."""
        return rotation_from_rpy(*self.rest_pose[3:])

    def weight_wrench(self, gravity: float = GRAVITY) -> np.ndarray:
        """The weight at the centre of mass, in O at rest: [R_OW (0, 0, -m g); 0]."""
        return gravity_wrench(self.mass, self.rest_rotation, gravity)

    def two_finger_bound(self, gravity: float = GRAVITY) -> float:
        """m g / (2 mu): the squeeze per finger a centred horizontal two-finger grasp needs
        (both contacts on their friction cones' boundary, thesis 4.2). GraspInputError when
        it is not a finite number (a friction so small that m g / (2 mu) overflows)."""
        g = as_nonnegative_float(gravity, "gravity")
        bound = self.mass * g / (2.0 * self.friction)
        if not math.isfinite(bound):
            raise GraspInputError(
                f"two_finger_bound: m g / (2 mu) overflows for mass {self.mass!r} kg, "
                f"friction {self.friction!r}, gravity {g!r} m/s^2"
            )
        return bound

    def resting(self, stable: bool) -> GraspObject:
        """This object, at its :attr:`stable_rest_pose` when ``stable`` (for a hand whose
        grasp pushes the object sideways while closing, as the Allegro's pinch does)."""
        if not stable or self.stable_rest_pose is None:
            return self
        return replace(self, rest_pose=tuple(self.stable_rest_pose))

    def with_overrides(self, *, mass=None, friction=None, torsional_friction=None) -> GraspObject:
        """A copy with the given facts replaced (None keeps the object's own)."""
        changes = {
            key: value
            for key, value in (
                ("mass", mass),
                ("friction", friction),
                ("torsional_friction", torsional_friction),
            )
            if value is not None
        }
        if "friction" in changes:
            changes["friction_source"] = "override"
        return replace(self, **changes) if changes else self


def check_extent(points: np.ndarray, where: str) -> None:
    """GraspInputError naming ``where`` unless the object bounded by ``points`` is between
    :data:`MIN_EXTENT` and :data:`MAX_EXTENT` across (a file in other units than metres)."""
    extent = float(np.ptp(points, axis=0).max())
    if not extent <= MAX_EXTENT:
        raise GraspInputError(
            f"{where}: the object is {extent:.3g} m across (more than {MAX_EXTENT} m): wrong "
            "units? (give scale=, e.g. 0.001 for a mesh in millimetres)"
        )
    if not extent >= MIN_EXTENT:
        raise GraspInputError(
            f"{where}: the object is {extent:.3g} m across (less than {MIN_EXTENT} m): wrong "
            "units? (scale= multiplies a mesh's coordinates)"
        )
