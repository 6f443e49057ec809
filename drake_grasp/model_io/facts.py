"""What a model file (SDF or URDF) says, as plain data: links, their geometry, joints; the
checks every number read from one passes (:func:`number`, :func:`parse_model_xml`); and what
follows from the facts (:func:`geometry_points`, :func:`link_friction`, :func:`pose_matrix`)."""

from __future__ import annotations

import math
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


class _Declaration(Exception):
    pass


def _refuse(*_args) -> None:
    raise _Declaration


def parse_model_xml(text: str, path, kind: str):
    """The ElementTree root of a model file's ``text`` (``kind``: "SDF" or "URDF").

    GraspInputError for malformed XML and for any document type declaration or entity
    (``<!DOCTYPE ...>``, ``<!ENTITY ...>``, an external or undefined entity reference):
    Drake's parser expands no entities, so a model that uses them would be read one way by
    Drake and another by drake_grasp; refusing them also refuses entity-expansion bombs and
    external entities (XXE) by this check, not by the XML library's defaults. Expat reads
    the text once with those declarations turned into errors, then ElementTree builds the
    tree."""
    import xml.etree.ElementTree as ET
    import xml.parsers.expat

    checker = xml.parsers.expat.ParserCreate()
    checker.StartDoctypeDeclHandler = _refuse
    checker.EntityDeclHandler = _refuse
    checker.UnparsedEntityDeclHandler = _refuse
    checker.ExternalEntityRefHandler = _refuse
    try:
        checker.Parse(text, True)
    except _Declaration:
        raise GraspInputError(
            f"{path}: a {kind} file with a DTD or entity declarations (<!DOCTYPE>, <!ENTITY>) "
            "is refused (Drake's parser does not expand entities)"
        ) from None
    except xml.parsers.expat.ExpatError as exc:
        raise GraspInputError(f"{path}: not a valid {kind} file: {exc}") from None
    return ET.fromstring(text)


def number(text: str | None, where: str, default: float = float("nan"), finite: bool = True):
    """The number in ``text`` (``default`` when it is None or blank); GraspInputError naming
    ``where`` when it is not a number, NaN, or (with ``finite``) infinite."""
    if text is None or not text.strip():
        return default
    try:
        value = float(text)
    except ValueError:
        raise GraspInputError(f"{where}: {text.strip()[:60]!r} is not a number") from None
    if math.isnan(value) or (finite and math.isinf(value)):
        raise GraspInputError(f"{where}: must be a finite number, got {text.strip()!r}")
    return value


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


def check_inertia(inertia, where: str) -> np.ndarray:
    """A rotational inertia about the centre of mass (3 x 3) [kg m^2] that a body can have,
    as a float array; GraspInputError naming ``where`` otherwise.

    Physically valid as Drake judges it (``RotationalInertia.CouldBePhysicallyValid``: the
    principal moments non-negative and obeying the triangle inequality), symmetric, and with
    every principal moment > 0 (a zero moment is a point or a rod, not an object to grasp)."""
    from pydrake.multibody.tree import RotationalInertia

    J = np.asarray(inertia, dtype=float)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise GraspInputError(f"{where}: must be a finite 3 x 3 matrix, got {inertia!r}")
    scale = float(np.abs(J).max())
    if not np.allclose(J, J.T, rtol=0.0, atol=1e-12 * scale):
        raise GraspInputError(f"{where}: must be symmetric, got {J.tolist()}")
    moments = np.linalg.eigvalsh(J)
    drake = RotationalInertia(J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])
    if not drake.CouldBePhysicallyValid() or not moments[0] > 0.0:
        raise GraspInputError(
            f"{where}: not a physically valid inertia (principal moments "
            f"{', '.join(f'{m:.4g}' for m in moments)} kg m^2: each must be > 0 and at most "
            f"the sum of the other two), got {J.tolist()}"
        )
    return J


def check_geometry(geometry: GeometryFacts, where: str) -> GeometryFacts:
    """``geometry`` when every size it has (box size, radius, length, mesh scale) is finite
    and > 0; GraspInputError naming ``where`` and the geometry otherwise."""
    sizes = {
        "size": geometry.size,
        "radius": geometry.radius,
        "length": geometry.length,
        "scale": geometry.scale,
    }
    for name, value in sizes.items():
        if value is None:
            continue
        values = np.atleast_1d(np.asarray(value, dtype=float))
        if not np.all(np.isfinite(values)) or not np.all(values > 0.0):
            raise GraspInputError(
                f"{where} {geometry.kind} {geometry.name!r}: every {name} must be a finite "
                f"number > 0, got {values.tolist()}"
            )
    return geometry


#: Largest model file read [bytes]: the shipped and YCB SDFs are a few kB.
MAX_MODEL_BYTES = 16 * 2**20


def read_model_text(path: Path) -> str:
    """The text of a model file: GraspInputError when it is larger than
    :data:`MAX_MODEL_BYTES`, not UTF-8, or unreadable."""
    try:
        size = path.stat().st_size
        if size > MAX_MODEL_BYTES:
            raise GraspInputError(
                f"{path}: a model file of {size:,} bytes (at most {MAX_MODEL_BYTES:,})"
            )
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise GraspInputError(f"{path}: not a UTF-8 text file ({exc.reason})") from None
    except OSError as exc:
        raise GraspInputError(f"cannot read {path}: {exc.strerror or exc}") from None


def pose_matrix(pose6) -> np.ndarray:
    """The 4x4 transform of [x, y, z, roll, pitch, yaw] (Drake's roll-pitch-yaw)."""
    from drake_grasp.geometry.transforms import rotation_from_rpy

    pose = np.asarray(pose6, dtype=float)
    matrix = np.eye(4)
    matrix[:3, :3] = rotation_from_rpy(*pose[3:])
    matrix[:3, 3] = pose[:3]
    return matrix


def geometry_points(geometry: GeometryFacts, model_path: Path | None = None) -> np.ndarray:
    """Points bounding a geometry in its link frame: a box's corners, a cylinder's rims
    (64 points each), a sphere's six extreme points, a mesh's vertices (read with trimesh)."""
    if geometry.kind == "box":
        half = 0.5 * geometry.size
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = local * half
    elif geometry.kind == "cylinder":
        angles = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        ring = np.column_stack([np.cos(angles), np.sin(angles)]) * geometry.radius
        local = np.vstack(
            [np.column_stack([ring, np.full(64, s * 0.5 * geometry.length)]) for s in (-1, 1)]
        )
    elif geometry.kind == "sphere":
        local = np.vstack([np.eye(3), -np.eye(3)]) * geometry.radius
    else:
        from drake_grasp.geometry.mesh_files import read_mesh_file
        from drake_grasp.model_io.packages import resolve_relative

        if model_path is None:
            raise GraspInputError(f"mesh geometry {geometry.name!r} needs its model's path")
        vertices, _ = read_mesh_file(resolve_relative(geometry.uri, model_path))
        local = vertices * geometry.scale
    X = pose_matrix(geometry.pose)
    return local @ X[:3, :3].T + X[:3, 3]


def link_friction(facts: ModelFacts, link: str) -> float:
    """The one friction coefficient of a link's collision geometries; GraspInputError if
    they have none or disagree (drake_grasp models one coefficient per object)."""
    values = facts.link(link).friction
    if not values:
        raise GraspInputError(f"{facts.path}: link {link!r} declares no friction coefficient")
    distinct = sorted(set(values.values()))
    if distinct[-1] - distinct[0] > 1e-12:
        raise GraspInputError(
            f"{facts.path}: link {link!r} has different friction on its geometries {values}"
        )
    return distinct[0]
