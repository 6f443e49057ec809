"""The facts of a URDF model file, as :mod:`drake_grasp.model_io.sdf` reads an SDF's.

URDF says the same things in attributes: ``<inertial><origin xyz rpy/><mass value/><inertia
ixx=.../>``, ``<collision>``/``<visual>`` with ``<origin>`` and ``<geometry>`` (``box size``,
``cylinder radius length``, ``sphere radius``, ``mesh filename scale``), Drake's friction
extension ``<drake:proximity_properties><drake:mu_dynamic value=.../>``, joints with
``<limit lower upper effort/>``. A link has no pose of its own in URDF (its joints place it), so
:attr:`LinkFacts.pose` is zero; an inertial origin rotated by ``rpy`` is turned into the link
frame (I_link = R I R^T).
"""

from __future__ import annotations

import re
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


def _attribute(
    element, name: str, where: str, default: float = float("nan"), finite: bool = True
) -> float:
    """The number in attribute ``name`` (``default`` when absent), else GraspInputError."""
    if element is None or element.get(name) is None:
        return default
    return number(element.get(name), f"{where}: {name}", default, finite)


def _origin(element, where: str) -> np.ndarray:
    origin = element.find("origin")
    if origin is None:
        return np.zeros(6)
    xyz = _numbers(origin.get("xyz"), 3, f"{where} origin xyz", default=(0, 0, 0))
    rpy = _numbers(origin.get("rpy"), 3, f"{where} origin rpy", default=(0, 0, 0))
    return np.concatenate([xyz, rpy])


def _geometry(element, where: str) -> GeometryFacts | None:
    geometry = _read_geometry(element, where)
    return None if geometry is None else check_geometry(geometry, where)


def _read_geometry(element, where: str) -> GeometryFacts | None:
    name, pose = element.get("name", ""), _origin(element, where)
    geometry = element.find("geometry")
    if geometry is None:
        return None
    where = f"{where} {name!r}"
    if (box := geometry.find("box")) is not None:
        return GeometryFacts(name, pose, "box", size=_numbers(box.get("size"), 3, where))
    if (cylinder := geometry.find("cylinder")) is not None:
        radius, length = (_attribute(cylinder, k, where) for k in ("radius", "length"))
        return GeometryFacts(name, pose, "cylinder", radius=radius, length=length)
    if (sphere := geometry.find("sphere")) is not None:
        return GeometryFacts(name, pose, "sphere", radius=_attribute(sphere, "radius", where))
    if (mesh := geometry.find("mesh")) is not None:
        scale = _numbers(mesh.get("scale"), 3, f"{where} scale", default=(1, 1, 1))
        return GeometryFacts(name, pose, "mesh", uri=mesh.get("filename", ""), scale=scale)
    return None


def _friction(collision, where: str) -> float | None:
    properties = collision.find("drake_proximity_properties")
    declared = []  # every declared value is checked, the one Drake uses is returned
    for tag in ("drake_mu_dynamic", "drake_mu_static"):
        label = f"{where} <{tag.replace('drake_', 'drake:')}>"
        value = _attribute(properties.find(tag) if properties is not None else None, "value", label)
        if np.isfinite(value):
            declared.append(as_friction(value, label, positive=False))
    return declared[0] if declared else None


def _link_facts(link, where: str) -> LinkFacts:
    from drake_grasp.geometry.transforms import rotation_from_rpy

    mass = inertia = None
    com = np.zeros(3)
    inertial = link.find("inertial")
    if inertial is not None:
        value = _attribute(inertial.find("mass"), "value", f"{where} mass")
        mass = value if np.isfinite(value) else None
        origin = _origin(inertial, f"{where} inertial")
        com = origin[:3]
        block = inertial.find("inertia")
        if block is not None:
            i = {
                k: _attribute(block, k, f"{where} inertia", 0.0)
                for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
            }
            local = np.array(
                [
                    [i["ixx"], i["ixy"], i["ixz"]],
                    [i["ixy"], i["iyy"], i["iyz"]],
                    [i["ixz"], i["iyz"], i["izz"]],
                ]
            )
            R = rotation_from_rpy(*origin[3:])
            inertia = R @ local @ R.T
    collisions, friction = [], {}
    for element in link.findall("collision"):
        if (geometry := _geometry(element, where)) is not None:
            collisions.append(geometry)
        if (mu := _friction(element, where)) is not None:
            friction[element.get("name", "")] = mu
    visuals = [g for g in (_geometry(v, where) for v in link.findall("visual")) if g is not None]
    return LinkFacts(mass, inertia, com, np.zeros(6), friction, tuple(collisions), tuple(visuals))


def _unit(vector: np.ndarray, where: str) -> tuple[float, float, float]:
    norm = float(np.linalg.norm(vector))
    if not norm > 0.0:
        raise GraspInputError(f"{where}: a zero axis {vector.tolist()}")
    return tuple(float(v) / norm for v in vector)


def _link_of(joint, tag: str) -> str:
    element = joint.find(tag)
    return "" if element is None else element.get("link", "")


def read_urdf_facts(path: Path) -> ModelFacts:
    """The :class:`ModelFacts` of the URDF file at ``path`` (module docstring)."""
    text = re.sub(r"<(/?)drake:", r"<\1drake_", read_model_text(Path(path)))
    root = parse_model_xml(text, path, "URDF")
    if root.tag != "robot":
        raise GraspInputError(f"{path}: no <robot> element")
    links = {
        link.get("name", ""): _link_facts(link, f"{path} link {link.get('name')!r}")
        for link in root.findall("link")
    }
    joints = {}
    for joint in root.findall("joint"):
        where = f"{path} joint {joint.get('name')!r}"
        limit, axis = joint.find("limit"), joint.find("axis")
        xyz = None if axis is None else _numbers(axis.get("xyz"), 3, f"{where} axis", (1, 0, 0))
        joints[joint.get("name", "")] = JointFacts(
            type=joint.get("type", ""),
            parent=_link_of(joint, "parent"),
            child=_link_of(joint, "child"),
            lower=_attribute(limit, "lower", where, -np.inf, finite=False),
            upper=_attribute(limit, "upper", where, np.inf, finite=False),
            effort=_attribute(limit, "effort", where, np.inf, finite=False),
            axis=None if xyz is None else _unit(xyz, f"{where} axis"),
            origin=tuple(float(v) for v in _origin(joint, where)),
        )
    return ModelFacts(Path(path), root.get("name", ""), links, joints)


__all__ = ["read_urdf_facts"]
