"""Objects from bare mesh files (OBJ, STL, PLY, glTF/GLB) and the model generated for each.

:func:`~drake_grasp.objects.load.load_object` calls :func:`load_mesh_object` for a mesh file;
the :mod:`drake_grasp.objects` docstring says where each fact comes from.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import uuid
from pathlib import Path

import numpy as np

from drake_grasp._validation import as_mass, as_positive_float
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.decomposition import collision_pieces
from drake_grasp.objects.description import (
    DEFAULT_FRICTION,
    DEFAULT_TORSIONAL_FRICTION,
    GraspObject,
    check_extent,
)
from drake_grasp.objects.rest_pose import mesh_rest_pose


def load_mesh_object(
    path: str,
    *,
    mass: float | None = None,
    density: float | None = None,
    scale: float = 1.0,
    collision: str = "auto",
    max_width: float = float("inf"),
) -> GraspObject:
    """The object of a bare mesh file (module docstring of :mod:`drake_grasp.objects`), at
    rest for a hand opening ``max_width`` [m]
    (:func:`~drake_grasp.objects.rest_pose.hand_opening`)."""
    from drake_grasp.geometry.mesh import MeshShape

    file = Path(path)
    raw = MeshShape.from_file(file, scale=scale)
    check_extent(raw.vertices, repr(str(path)))
    if mass is None and density is None:
        raise GraspInputError(f"{str(path)!r}: a bare mesh needs mass= (kg) or density= (kg/m^3)")
    if mass is None:
        mass = as_positive_float(density, "density") * raw.volume
    mass = as_mass(mass)
    # O: the mesh frame shifted to the centre of mass.
    shift = np.eye(4)
    shift[:3, 3] = -raw.center_of_mass
    shape = MeshShape.from_file(file, scale=scale, transform=shift)
    rest_pose, grasp_yaw = mesh_rest_pose(shape.vertices, max_width)
    inertia = shape.inertia(mass)
    pieces, collision_from = collision_pieces(shape.vertices, shape.faces, collision)
    url = _write_mesh_model(file.stem, shape, pieces, mass, inertia, DEFAULT_FRICTION)
    return GraspObject(
        name=file.stem,
        shape=shape,
        mass=mass,
        center_of_mass=np.zeros(3),
        friction=DEFAULT_FRICTION,
        torsional_friction=DEFAULT_TORSIONAL_FRICTION,
        model_url=url,
        body_name=_body_name(file.stem),
        rest_pose=rest_pose,
        grasp_yaw=grasp_yaw,
        friction_source="default",
        mass_properties_from=shape.mass_properties_from,
        inertia=inertia,
        collision_from=collision_from,
    )


def _body_name(stem: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in stem) or "mesh"


def _write_mesh_model(
    stem: str, shape, pieces, mass: float, inertia: np.ndarray, friction: float
) -> str:
    """An SDF for a bare mesh: the mesh (OBJ, in O) as visual, its convex ``pieces`` as
    point-contact collision geometries, its mass and inertia; written once per content into a
    cache folder (``$DRAKE_GRASP_CACHE``, else the temporary directory)."""
    import trimesh

    body = _body_name(stem)
    ixx, iyy, izz = (float(v) for v in np.diag(inertia))
    ixy, ixz, iyz = float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])
    mass, friction = float(mass), float(friction)
    digest = hashlib.sha1(f"{mass!r}{friction!r}".encode())
    digest.update(np.ascontiguousarray(shape.vertices).tobytes())
    for vertices, _ in pieces:
        digest.update(np.ascontiguousarray(vertices).tobytes())
    cache = os.environ.get("DRAKE_GRASP_CACHE", Path(tempfile.gettempdir()) / "drake_grasp_models")
    folder = Path(cache) / f"{body}_{digest.hexdigest()[:16]}"
    sdf = folder / f"{body}.sdf"
    if sdf.is_file():
        return "file://" + str(sdf.resolve())
    # Written into a private folder, then renamed: a worker never reads a half-written piece.
    building = folder.with_name(f"{folder.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}")
    building.mkdir(parents=True)
    trimesh.Trimesh(shape.vertices, shape.faces, process=False).export(str(building / "mesh.obj"))
    proximity = (
        "<drake:proximity_properties><drake:point_contact_stiffness>200000"
        "</drake:point_contact_stiffness><drake:hunt_crossley_dissipation>20"
        "</drake:hunt_crossley_dissipation><drake:relaxation_time>0.002"
        f"</drake:relaxation_time><drake:mu_static>{friction}</drake:mu_static>"
        f"<drake:mu_dynamic>{friction}</drake:mu_dynamic></drake:proximity_properties>"
    )
    collisions = []
    for k, (vertices, faces) in enumerate(pieces):
        piece = trimesh.Trimesh(vertices, faces, process=False)
        piece.export(str(building / f"piece_{k}.obj"))
        collisions.append(
            f"""      <collision name="piece_{k}">
        <geometry><mesh><uri>piece_{k}.obj</uri><drake:declare_convex/></mesh></geometry>
        {proximity}
      </collision>"""
        )
    newline = "\n"
    text = f"""<?xml version="1.0"?>
<!-- Generated by drake_grasp.load_object from {stem}: {len(pieces)} convex collision piece(s). -->
<sdf version="1.9">
  <model name="{body}">
    <link name="{body}">
      <inertial>
        <mass>{mass!r}</mass>
        <inertia><ixx>{ixx!r}</ixx><iyy>{iyy!r}</iyy><izz>{izz!r}</izz><ixy>{ixy!r}</ixy><ixz>{ixz!r}</ixz><iyz>{iyz!r}</iyz></inertia>
      </inertial>
      <visual name="visual"><geometry><mesh><uri>mesh.obj</uri></mesh></geometry></visual>
{newline.join(collisions)}
    </link>
  </model>
</sdf>
"""
    (building / sdf.name).write_text(text)
    try:
        building.rename(folder)
    except OSError:  # another process finished the same model first: keep its copy
        shutil.rmtree(building, ignore_errors=True)
    return "file://" + str(sdf.resolve())
