"""Where model files are and what they say: package URLs and the facts read from SDF files.

Two packages resolve:

* ``package://drake_grasp/...``: this project's ``models/`` folder (installed as
  ``drake_grasp.models``, found with ``importlib.resources`` so a wheel works too);
* ``package://drake_models/...``: Drake's model package: the folder named by the environment
  variable ``DRAKE_MODELS_PATH`` (``package.xml`` at its top: offline, or to pin a copy),
  else Drake's own ``PackageMap`` entry, which downloads it into the user's cache on first
  use (a connected machine); when both fail, GraspInputError says to set the variable.

A package URL must name a file inside its package (no leading ``/``, no ``..``, no symbolic
link out of it). Model files with a DTD or entities are refused
(:func:`~drake_grasp.model_facts.parse_model_xml`), every number is checked
(:func:`~drake_grasp.model_facts.number`, :func:`~drake_grasp.model_facts.check_geometry`).

:func:`read_sdf` reads the facts the rest of drake_grasp takes from a model file, once: a
link's mass and inertia (``<inertial>``), the friction of its collision geometries
(``drake:mu_dynamic`` / ``drake:mu_static``, or SDFormat's ``<surface><friction><ode><mu>``),
joint limits and effort limits, link poses. It reads the XML itself (no pydrake), so it is
cheap and cannot crash the way a malformed model can crash Drake's parser.
"""

from __future__ import annotations

import importlib.resources
import os
import re
from functools import lru_cache
from pathlib import Path

import numpy as np

from drake_grasp._validation import MAX_PATH_LENGTH, as_friction, is_file, short
from drake_grasp.errors import GraspInputError
from drake_grasp.model_facts import (
    GeometryFacts,
    JointFacts,
    LinkFacts,
    ModelFacts,
    check_geometry,
    number,
    parse_model_xml,
    read_model_text,
)
from drake_grasp.model_facts import numbers as _numbers
from drake_grasp.model_urdf import read_urdf_facts

PACKAGE_NAME = "drake_grasp"
DRAKE_MODELS = "drake_models"
DRAKE_MODELS_ENV = "DRAKE_MODELS_PATH"


def models_directory() -> Path:
    """The folder holding drake_grasp's ``package.xml`` and models (checkout or wheel)."""
    return Path(str(importlib.resources.files("drake_grasp.models")))


def drake_models_directory() -> Path | None:
    """The local ``drake_models`` folder named by ``DRAKE_MODELS_PATH``, or None if unset.

    Raises GraspInputError when the variable names a folder without ``package.xml``."""
    value = os.environ.get(DRAKE_MODELS_ENV)
    if not value:
        return None
    path = Path(value).expanduser()
    if not (path / "package.xml").is_file():
        raise GraspInputError(
            f"{DRAKE_MODELS_ENV}={value!r} is not a drake_models folder (no package.xml there)"
        )
    return path.resolve()


def drake_package_map():
    """Drake's default ``PackageMap``: its ``drake_models`` entry is a remote archive that
    Drake downloads into the user's cache (``$XDG_CACHE_HOME/drake/package_map``) on first
    use, at the version this Drake pins."""
    from pydrake.multibody.parsing import PackageMap

    return PackageMap()


def _drake_models_from_drake(text: str) -> Path:
    """The ``drake_models`` folder from Drake's own ``PackageMap`` entry
    (:func:`drake_package_map`); GraspInputError saying how to work offline when that
    fails."""
    import logging

    package_map = drake_package_map()
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)  # not Drake's "Downloading ..." line on a CLI's stderr
    try:
        return Path(package_map.GetPath(DRAKE_MODELS))
    except RuntimeError as exc:
        reason = " ".join(str(exc).split())
        raise GraspInputError(
            f"{short(text)!r}: package {DRAKE_MODELS!r} is not available offline: "
            f"{DRAKE_MODELS_ENV} is not set and Drake could not fetch it ({short(reason, 160)}); "
            f"set {DRAKE_MODELS_ENV} to a local copy (or pass --models-path)"
        ) from None
    finally:
        logger.setLevel(level)


def package_root(package: str, text: str = "") -> Path:
    """The folder of package ``package`` (``drake_grasp`` or ``drake_models``)."""
    if package == PACKAGE_NAME:
        return models_directory()
    if package == DRAKE_MODELS:
        root = drake_models_directory()
        return root if root is not None else _drake_models_from_drake(text)
    raise GraspInputError(f"{short(text)!r}: unknown package {package!r}")


def _inside_package(text: str) -> Path:
    """The file a ``package://NAME/RELATIVE`` URL names, refused unless it lies inside the
    package: RELATIVE must be a relative path without ``..`` (``package://drake_models//x``
    and ``package://drake_models/../x`` name files outside it, and Drake resolves the first
    differently), and the file, symbolic links followed, must be inside the package folder."""
    package, _, relative = text[len("package://") :].partition("/")
    parts = relative.split("/")
    if not relative or relative.startswith("/") or "\\" in relative or ".." in parts:
        raise GraspInputError(
            f"{short(text)!r}: a package URL must name a file inside its package "
            "(a relative path, no leading '/', no '..')"
        )
    root = package_root(package, text).resolve()
    path = root / relative
    try:
        inside = path.resolve().is_relative_to(root)
    except OSError as exc:
        raise GraspInputError(f"cannot read {short(text)!r}: {exc.strerror or exc}") from None
    if not inside:
        raise GraspInputError(f"{short(text)!r} leads outside package {package!r} ({root})")
    return path


def resolve_url(url: str) -> Path:
    """The local file of a ``package://`` URL, a ``file://`` URL or a path.

    Raises GraspInputError naming the URL when its package is unknown, it leads outside its
    package, it is longer than :data:`MAX_PATH_LENGTH` or the file is missing."""
    text = str(url)
    if len(text) > MAX_PATH_LENGTH:
        raise GraspInputError(
            f"path or URL of {len(text)} characters (at most {MAX_PATH_LENGTH}): {short(text)!r}"
        )
    if text.startswith("package://"):
        path = _inside_package(text)
    elif text.startswith("file://"):
        path = Path(text[len("file://") :])
    else:
        path = Path(text).expanduser()
    if not is_file(path, text):
        raise GraspInputError(f"model file not found: {short(text)!r} ({short(str(path))})")
    return path


def _float(element, tag: str, where: str, default: float = float("nan"), finite=True) -> float:
    """The number in ``element``'s child ``tag`` (``default`` when absent), else
    GraspInputError naming ``where`` and the tag."""
    found = element.find(tag) if element is not None else None
    if found is None:
        return default
    return number(found.text, f"{where} <{tag.replace('drake_', 'drake:')}>", default, finite)


def _friction(collision, where: str) -> float | None:
    """mu of one collision: drake:mu_dynamic (what SAP uses), else drake:mu_static, else
    SDFormat's surface/friction/ode/mu; None when it declares none. A declared value must be
    a finite number in [0, 1e6] (a NaN is an error, not "no friction")."""
    where = f"{where} collision {collision.get('name', '')!r}"
    properties = collision.find("drake_proximity_properties")
    declared = {}  # every declared value is checked, the one Drake uses is returned
    for tag in ("drake_mu_dynamic", "drake_mu_static"):
        value = _float(properties, tag, where)
        if np.isfinite(value):
            label = f"{where} <{tag.replace('drake_', 'drake:')}>"
            declared[tag] = as_friction(value, label, positive=False)
    value = _float(collision, "surface/friction/ode/mu", where)
    if np.isfinite(value):
        declared["ode"] = as_friction(value, f"{where} friction mu", False)
    return next(iter(declared.values()), None)


def _link_facts(link, where: str) -> LinkFacts:
    inertial = link.find("inertial")
    mass = inertia = None
    com = np.zeros(3)
    if inertial is not None:
        mass = _float(inertial, "mass", where)
        mass = mass if np.isfinite(mass) else None
        block = inertial.find("inertia")
        if block is not None:
            # SDFormat's defaults for a missing entry (what Drake reads): 1 on the diagonal
            i = {
                k: _float(block, k, f"{where} inertia", 1.0 if k[1] == k[2] else 0.0)
                for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
            }
            inertia = np.array(
                [
                    [i["ixx"], i["ixy"], i["ixz"]],
                    [i["ixy"], i["iyy"], i["iyz"]],
                    [i["ixz"], i["iyz"], i["izz"]],
                ]
            )
        if inertial.find("pose") is not None:
            com = _numbers(inertial.find("pose").text, 6, f"{where} inertial pose")[:3]
    pose = np.zeros(6)
    if link.find("pose") is not None:
        pose = _numbers(link.find("pose").text, 6, f"{where} pose")
    friction = {}
    for collision in link.findall("collision"):
        mu = _friction(collision, where)
        if mu is not None:
            friction[collision.get("name", "")] = mu
    collisions = tuple(
        g for g in (_geometry(c, where) for c in link.findall("collision")) if g is not None
    )
    visuals = tuple(
        g for g in (_geometry(v, where) for v in link.findall("visual")) if g is not None
    )
    return LinkFacts(mass, inertia, com, pose, friction, collisions, visuals)


def _geometry(element, where: str) -> GeometryFacts | None:
    """The geometry of a <collision> or <visual> (None for kinds we do not read), every size
    checked (:func:`~drake_grasp.model_facts.check_geometry`)."""
    geometry = _read_geometry(element, where)
    return None if geometry is None else check_geometry(geometry, where)


def _read_geometry(element, where: str) -> GeometryFacts | None:
    name = element.get("name", "")
    pose = np.zeros(6)
    if element.find("pose") is not None:
        pose = _numbers(element.find("pose").text, 6, f"{where} {name!r} pose")
    geometry = element.find("geometry")
    if geometry is None:
        return None
    if geometry.find("box") is not None:
        size = _numbers(geometry.findtext("box/size"), 3, f"{where} {name!r} box size")
        return GeometryFacts(name, pose, "box", size=size)
    if geometry.find("cylinder") is not None:
        return GeometryFacts(
            name,
            pose,
            "cylinder",
            radius=_float(geometry, "cylinder/radius", where),
            length=_float(geometry, "cylinder/length", where),
        )
    if geometry.find("sphere") is not None:
        radius = _float(geometry, "sphere/radius", where)
        return GeometryFacts(name, pose, "sphere", radius=radius)
    if geometry.find("mesh") is not None:
        scale = np.ones(3)
        if geometry.find("mesh/scale") is not None:
            scale = _numbers(geometry.findtext("mesh/scale"), 3, f"{where} {name!r} scale")
        uri = (geometry.findtext("mesh/uri") or "").strip()
        return GeometryFacts(name, pose, "mesh", uri=uri, scale=scale)
    return None


@lru_cache(maxsize=64)
def _read_sdf_cached(path: str, mtime: float) -> ModelFacts:
    del mtime  # part of the cache key only: an edited file is read again
    text = read_model_text(Path(path))
    # ElementTree needs declared namespaces; Drake's SDF extensions use an undeclared
    # "drake:" prefix, so read "drake:x" as the plain tag "drake_x".
    text = re.sub(r"<(/?)drake:", r"<\1drake_", text)
    text = re.sub(r"(\s)drake:(\w+=)", r"\1drake_\2", text)
    root = parse_model_xml(text, path, "SDF")
    model = root.find("model") if root.tag == "sdf" else None
    if model is None:
        raise GraspInputError(f"{path}: no <sdf><model> element")
    links = {
        link.get("name", ""): _link_facts(link, f"{path} link {link.get('name')!r}")
        for link in model.findall("link")
    }
    joints = {}
    for joint in model.findall("joint"):
        limit = joint.find("axis/limit")
        xyz = joint.find("axis/xyz")
        axis = None
        if xyz is not None:
            where = f"{path} joint {joint.get('name')!r} axis"
            values = _numbers(xyz.text, 3, where)
            axis = tuple(float(v) for v in values / max(float(np.linalg.norm(values)), 1e-300))
        joints[joint.get("name", "")] = JointFacts(
            type=joint.get("type", ""),
            parent=(joint.findtext("parent") or "").strip(),
            child=(joint.findtext("child") or "").strip(),
            lower=_float(limit, "lower", f"{path} joint limit", -np.inf, finite=False),
            upper=_float(limit, "upper", f"{path} joint limit", np.inf, finite=False),
            effort=_float(limit, "effort", f"{path} joint limit", np.inf, finite=False),
            axis=axis,
            axis_frame="" if xyz is None else xyz.get("expressed_in", ""),
        )
    return ModelFacts(Path(path), model.get("name", ""), links, joints)


def read_sdf(url_or_path) -> ModelFacts:
    """The :class:`ModelFacts` of an SDF file, or of a URDF file (``.urdf``,
    :mod:`drake_grasp.model_urdf`); package URL or path; cached per file."""
    path = resolve_url(str(url_or_path))
    if path.suffix.lower() == ".urdf":
        return _read_urdf_cached(str(path), path.stat().st_mtime)
    return _read_sdf_cached(str(path), path.stat().st_mtime)


@lru_cache(maxsize=64)
def _read_urdf_cached(path: str, mtime: float) -> ModelFacts:
    del mtime  # part of the cache key only
    return read_urdf_facts(Path(path))


def resolve_relative(uri: str, model_path: Path) -> Path:
    """A geometry URI of a model file as a local path (package URLs, or relative to the
    model file's folder)."""
    if uri.startswith(("package://", "file://")):
        return resolve_url(uri)
    path = (model_path.parent / uri).resolve()
    if not path.is_file():
        raise GraspInputError(f"{model_path}: mesh {uri!r} not found ({path})")
    return path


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
