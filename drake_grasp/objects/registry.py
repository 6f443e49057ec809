"""The registered (shipped) objects: each one's model, shape, rest pose, gamma and closing yaw.

``models/README_*.md`` gives each model's geometry and why; the mass and friction are read from
the model file (:func:`load_registered`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from drake_grasp.errors import GraspInputError
from drake_grasp.model_io.facts import link_friction
from drake_grasp.model_io.sdf import read_sdf
from drake_grasp.objects.description import GraspObject


@dataclass(frozen=True)
class _Registered:
    """A shipped object: its model, the shape matching the model's collision geometry, the
    pose in which it rests on the table top, gamma and the default closing yaw."""

    model_url: str
    body_name: str
    shape: Callable
    rest_pose: tuple[float, float, float, float, float, float]
    torsional_friction: float
    grasp_yaw: float


def _cube_shape():
    from drake_grasp.geometry.box import Box

    return Box(0.05)


def _prism_shape():
    from drake_grasp.geometry.polyhedron import ConvexPolyhedron

    return ConvexPolyhedron.hexagonal_prism()


#: The registered objects (models/README_*.md gives each model's geometry and why). Rest poses
#: put the object on the table top z = 0: the cube's 1 mm corner spheres stand 0.5 mm proud of
#: its faces; the prism stands on an end cap (O's y axis vertical, roll 90 degrees). The default
#: closing yaw closes the cube along O's y and the standing prism across its vertical faces.
REGISTERED = {
    "cube": _Registered(
        "package://drake_grasp/cube.sdf", "cube", _cube_shape, (0, 0, 0.0255, 0, 0, 0), 0.2, 0.0
    ),
    "hexagonal_prism": _Registered(
        "package://drake_grasp/hexagonal_prism.sdf",
        "hexagonal_prism",
        _prism_shape,
        (0, 0, 0.0505, math.pi / 2, 0, 0),
        0.2,
        math.pi / 2,
    ),
}


def load_registered(name: str) -> GraspObject:
    """The description of the registered object ``name`` (a key of :data:`REGISTERED`)."""
    entry = REGISTERED[name]
    facts = read_sdf(entry.model_url)
    link = facts.link(entry.body_name)
    if link.mass is None:
        raise GraspInputError(f"{entry.model_url}: link {entry.body_name!r} has no <mass>")
    return GraspObject(
        name=name,
        shape=entry.shape(),
        mass=link.mass,
        center_of_mass=link.center_of_mass,
        friction=link_friction(facts, entry.body_name),
        torsional_friction=entry.torsional_friction,
        model_url=entry.model_url,
        body_name=entry.body_name,
        rest_pose=entry.rest_pose,
        grasp_yaw=entry.grasp_yaw,
    )
