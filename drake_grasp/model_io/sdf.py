"""What an SDF file says: the facts the rest of drake_grasp takes from a model file, read once.

:func:`read_sdf` reads a link's mass and inertia (``<inertial>``), the friction of its
collision geometries (``drake:mu_dynamic`` / ``drake:mu_static``, or SDFormat's
``<surface><friction><ode><mu>``), joint limits and effort limits, link poses; a ``.urdf`` file
is read by :mod:`drake_grasp.model_io.urdf` into the same :class:`ModelFacts`. It reads the XML
itself (no pydrake), so it is cheap and cannot crash the way a malformed model can crash Drake's
parser. Model files with a DTD or entities are refused
(:func:`~drake_grasp.model_io.facts.parse_model_xml`), every number is checked
(:func:`~drake_grasp.model_io.facts.number`, :func:`~drake_grasp.model_io.facts.check_geometry`).
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import numpy as np

from drake_grasp._validation import as_friction
from drake_grasp.errors import GraspInputError
from drake_grasp.model_io.facts import (
    GeometryFacts,
    JointFacts,
    LinkFacts,
    ModelFacts,
    check_geometry,
    number,
    parse_model_xml,
    read_model_text,
)
from drake_grasp.model_io.facts import numbers as _numbers
from drake_grasp.model_io.packages import resolve_url
from drake_grasp.model_io.urdf import read_urdf_facts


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
    checked (:func:`~drake_grasp.model_io.facts.check_geometry`)."""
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
    :mod:`drake_grasp.model_io.urdf`); package URL or path; cached per file."""
    path = resolve_url(str(url_or_path))
    if path.suffix.lower() == ".urdf":
        return _read_urdf_cached(str(path), path.stat().st_mtime)
    return _read_sdf_cached(str(path), path.stat().st_mtime)


@lru_cache(maxsize=64)
def _read_urdf_cached(path: str, mtime: float) -> ModelFacts:
    del mtime  # part of the cache key only
    return read_urdf_facts(Path(path))
