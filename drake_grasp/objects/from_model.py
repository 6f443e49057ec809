"""Objects from model files: an SDF or URDF file, or a ``package://`` URL of one.

:func:`~drake_grasp.objects.load.load_object` calls :func:`load_model_object` for such a source;
the :mod:`drake_grasp.objects` docstring says where each fact comes from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.model_io.facts import geometry_points, link_friction, pose_matrix
from drake_grasp.model_io.packages import resolve_relative
from drake_grasp.model_io.sdf import read_sdf
from drake_grasp.objects.description import (
    DEFAULT_FRICTION,
    DEFAULT_TORSIONAL_FRICTION,
    GraspObject,
    check_extent,
)
from drake_grasp.objects.rest_pose import rest_poses

#: glTF is y-up; Drake turns a glTF file's frame to its z-up one by +90 degrees about x
#: ((x, y, z) -> (x, -z, y)), so a visual's pose in an SDF applies to the turned mesh.
GLTF_TO_DRAKE = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


def load_model_object(
    url: str, *, max_width: float = float("inf"), mass: float | None = None
) -> GraspObject:
    """The object of an SDF or URDF model file (one link with an inertial; the heaviest if
    several), at rest for a hand opening ``max_width`` [m]
    (:func:`~drake_grasp.objects.rest_pose.hand_opening`)."""
    from drake_grasp.geometry.mesh import MeshShape

    facts = read_sdf(url)
    path = facts.path
    links = [(name, link) for name, link in facts.links.items() if link.mass is not None]
    if not links:
        raise GraspInputError(f"{url!r}: no link with an <inertial><mass>")
    name, link = max(links, key=lambda item: item[1].mass)
    if link.mass is None and mass is None:
        raise GraspInputError(f"{url!r}: link {name!r} has no mass; give mass=")
    collisions = [g for g in link.collisions if not (g.kind == "sphere" and g.radius < 1e-5)]
    if not collisions:
        raise GraspInputError(f"{url!r}: link {name!r} has no collision geometry")
    points = np.vstack([geometry_points(g, path) for g in collisions])
    check_extent(points, repr(url))
    meshes = [g for g in link.visuals if g.kind == "mesh"]
    if meshes:  # the real surface
        visual = meshes[0]
        file = resolve_relative(visual.uri, path)
        transform = pose_matrix(visual.pose)
        if file.suffix.lower() in (".gltf", ".glb"):
            transform = transform @ GLTF_TO_DRAKE  # as Drake reads glTF
        shape = MeshShape.from_file(file, scale=float(visual.scale[0]), transform=transform)
    elif len(collisions) == 1 and collisions[0].kind == "box":
        from drake_grasp.geometry.polyhedron import ConvexPolyhedron

        shape = ConvexPolyhedron(geometry_points(collisions[0]))
    else:
        raise GraspInputError(f"{url!r}: no visual mesh and no single collision box for the shape")
    try:
        friction, source = link_friction(facts, name), "model"
    except GraspInputError:
        friction, source = DEFAULT_FRICTION, "default"
    rest_pose, grasp_yaw, stable_pose = rest_poses(points, link.center_of_mass, max_width)
    return GraspObject(
        name=facts.model_name or name,
        shape=shape,
        mass=link.mass,
        center_of_mass=link.center_of_mass,
        friction=friction,
        torsional_friction=DEFAULT_TORSIONAL_FRICTION,
        model_url=_as_url(url, path),
        body_name=name,
        rest_pose=rest_pose,
        grasp_yaw=grasp_yaw,
        friction_source=source,
        inertia=link.inertia,
        stable_rest_pose=stable_pose,
    )


def _as_url(url: str, path: Path) -> str:
    """A URL Drake's parser takes: package and file URLs as given, a path as ``file://``."""
    text = str(url)
    return text if text.startswith(("package://", "file://")) else "file://" + str(path.resolve())
