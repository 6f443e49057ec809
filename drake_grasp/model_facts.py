"""What a model file (SDF or URDF) says, as plain data: links, their geometry, joints."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError


@dataclass(frozen=True)
class GeometryFacts:
    """One collision or visual geometry of a link: its name, pose in the link frame
    [x, y, z, roll, pitch, yaw], kind (``box``, ``cylinder``, ``sphere``, ``mesh``), sizes
    (``size`` (3,), ``radius``, ``length``) and, for a mesh, its URI and scale (3,)."""

    name: str
    pose: np.ndarray
    kind: str
    size: np.ndarray | None = None
    radius: float | None = None
    length: float | None = None
    uri: str | None = None
    scale: np.ndarray | None = None


@dataclass(frozen=True)
class LinkFacts:
    """What an SDF link says: mass [kg], inertia about its centre of mass (3, 3) [kg m^2]
    and centre of mass in the link frame [m], the pose of the link frame in the model
    [x, y, z, roll, pitch, yaw], the friction of each collision geometry (by name) and its
    collision and visual geometries."""

    mass: float | None
    inertia: np.ndarray | None
    center_of_mass: np.ndarray
    pose: np.ndarray
    friction: dict[str, float] = field(default_factory=dict)
    collisions: tuple[GeometryFacts, ...] = ()
    visuals: tuple[GeometryFacts, ...] = ()


@dataclass(frozen=True)
class JointFacts:
    """A joint's type, parent, child, axis limits [lower, upper], effort limit and axis
    (``<axis><xyz>``, unit, with the frame it is ``expressed_in``; "" = the joint frame)."""

    type: str
    parent: str
    child: str
    lower: float
    upper: float
    effort: float
    axis: tuple[float, float, float] | None = None
    axis_frame: str = ""
    #: The joint frame in the parent link [x, y, z, roll, pitch, yaw] (URDF ``<origin>``).
    origin: tuple[float, ...] = (0.0,) * 6


@dataclass(frozen=True)
class ModelFacts:
    """The facts of one SDF model file."""

    path: Path
    model_name: str
    links: dict[str, LinkFacts]
    joints: dict[str, JointFacts]

    def link(self, name: str) -> LinkFacts:
        if name not in self.links:
            raise GraspInputError(f"{self.path}: no link {name!r}; links {sorted(self.links)}")
        return self.links[name]

    def joint(self, name: str) -> JointFacts:
        if name not in self.joints:
            raise GraspInputError(f"{self.path}: no joint {name!r}; joints {sorted(self.joints)}")
        return self.joints[name]


def numbers(text: str | None, count: int, where: str, default=None) -> np.ndarray:
    """``count`` finite numbers from a space-separated ``text`` (``default`` when it is None),
    else GraspInputError naming ``where``."""
    if text is None and default is not None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in (text or "").split()], dtype=float)
    except ValueError:
        values = np.array([])
    if values.size != count or not np.all(np.isfinite(values)):
        raise GraspInputError(f"{where}: expected {count} finite numbers, got {text!r}")
    return values
