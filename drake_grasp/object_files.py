"""Objects from files: SDF models (and ``package://`` URLs of them) and bare meshes.

:func:`drake_grasp.load_object` calls these for a path or URL; the module docstring of
:mod:`drake_grasp.objects` says where each fact comes from.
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
from drake_grasp.grasp_object import DEFAULT_FRICTION, DEFAULT_TORSIONAL_FRICTION, GraspObject
from drake_grasp.model_files import (
    geometry_points,
    link_friction,
    pose_matrix,
    read_sdf,
    resolve_relative,
    resolve_url,
)

#: glTF is y-up; Drake turns a glTF file's frame to its z-up one by +90 degrees about x
#: ((x, y, z) -> (x, -z, y)), so a visual's pose in an SDF applies to the turned mesh.
GLTF_TO_DRAKE = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

#: Largest plausible object extent [m]: a mesh in millimetres read as metres is 1000x too big.
MAX_EXTENT = 2.0
#: Smallest object extent [m]: the fingers' pads are 1 mm spheres; a 5 um object (a mesh in
#: metres read with scale=0.001 twice) cannot be grasped or simulated.
MIN_EXTENT = 1e-3


#: Pads 20 mm square: an object standing lower than twice that is grasped near the table.
_MIN_HEIGHT = 0.04
#: A rest pose is stable when the centre of mass lies this far inside the support polygon
#: (the points within :data:`_SUPPORT_TOLERANCE` of the table): a cylinder lying on its side
#: touches along a line (margin 0) and rolls under the first unbalanced touch.
_MIN_SUPPORT_MARGIN = 0.005
_SUPPORT_TOLERANCE = 1e-4


def support_margin(points_W: np.ndarray, com_W: np.ndarray) -> float:
    """How far [m] the centre of mass ``com_W`` lies inside the support polygon of an object
    bounded by ``points_W`` resting on its lowest points (negative outside, 0 on a line)."""
    from scipy.spatial import ConvexHull, QhullError

    low = points_W[points_W[:, 2] <= points_W[:, 2].min() + _SUPPORT_TOLERANCE][:, :2]
    try:
        hull = ConvexHull(low)
    except (QhullError, ValueError):  # fewer than 3 points or all on a line
        return 0.0
    # hull.equations: n . x + d <= 0 inside, n unit: the margin is the least -(n . c + d)
    return float(np.min(-(hull.equations[:, :2] @ com_W[:2] + hull.equations[:, 2])))


def standing_rest_pose(
    points: np.ndarray, max_width: float, center_of_mass=(0.0, 0.0, 0.0), stable: bool = False
) -> tuple[tuple[float, ...], float]:
    """The rest pose X_WO [x, y, z, roll, pitch, yaw] on the table top (z = 0) and the grasp
    yaw (0: closing along W's y) for an object bounded by ``points`` (in O).

    The object rests on a face of its bounding box: among the three choices of vertical axis,
    those whose thinner horizontal side fits in ``max_width`` (the default hand's opening);
    of these (with ``stable``) the stable ones first (the centre of mass at least 5 mm inside
    the support polygon: a can stands rather than lying on its side), then the lowest that
    stands at least 4 cm (two pad heights) tall, else the lowest. The thinner horizontal side
    lies along W's y, the closing axis. GraspInputError when no side fits."""
    from pydrake.math import RollPitchYaw, RotationMatrix

    extent = np.ptp(points, axis=0)
    com = np.asarray(center_of_mass, dtype=float)
    choices = []
    for up in range(3):
        across, along = sorted((a for a in range(3) if a != up), key=lambda a: extent[a])
        if extent[across] > max_width:
            continue
        R_WO = _rest_rotation(up, across, along)
        margin = support_margin(points @ R_WO.T, R_WO @ com)
        unstable = bool(stable) and margin < _MIN_SUPPORT_MARGIN
        choices.append((unstable, extent[up] < _MIN_HEIGHT, extent[up], up, R_WO))
    if not choices:
        raise GraspInputError(
            f"the object ({extent[0]:.3f} x {extent[1]:.3f} x {extent[2]:.3f} m) is wider than "
            f"the hand opens ({max_width:.3f} m) on every side"
        )
    R_WO = min(choices, key=lambda c: c[:4])[4]
    z = -float((points @ R_WO.T)[:, 2].min())
    rpy = RollPitchYaw(RotationMatrix(R_WO)).vector()
    return (0.0, 0.0, z, *(float(a) for a in rpy)), 0.0


def _rest_rotation(up: int, across: int, along: int) -> np.ndarray:
    """R_WO with O's ``up`` axis along W's z, ``across`` along W's y, ``along`` along W's x
    (turned to a proper rotation by flipping W's x if needed)."""
    R_OW = np.zeros((3, 3))  # columns: W's x, y, z axes in O
    R_OW[along, 0] = 1.0
    R_OW[across, 1] = 1.0
    R_OW[up, 2] = 1.0
    if np.linalg.det(R_OW) < 0:
        R_OW[:, 0] *= -1.0
    return R_OW.T


def _default_opening() -> float:
    """The default hand's opening less 5 mm of clearance per finger [m]."""
    from drake_grasp.hands import load_hand

    return 2.0 * load_hand().finger_travel - 0.01


def _check_extent(points: np.ndarray, where: str) -> None:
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


def load_model_object(url: str, *, mass: float | None = None) -> GraspObject:
    """The object of an SDF or URDF model file (one link with an inertial; the heaviest if
    several)."""
    from drake_grasp.geometry.mesh import MeshShape

    path = resolve_url(url)
    facts = read_sdf(url)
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
    _check_extent(points, repr(url))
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
    rest_pose, grasp_yaw = standing_rest_pose(points, _default_opening(), link.center_of_mass)
    stable_pose, _ = standing_rest_pose(
        points, _default_opening(), link.center_of_mass, stable=True
    )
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


def load_mesh_object(
    path: str,
    *,
    mass: float | None = None,
    density: float | None = None,
    scale: float = 1.0,
    collision: str = "auto",
) -> GraspObject:
    """The object of a bare mesh file (module docstring of :mod:`drake_grasp.objects`)."""
    from drake_grasp.geometry.mesh import MeshShape

    file = Path(path)
    raw = MeshShape.from_file(file, scale=scale)
    _check_extent(raw.vertices, repr(str(path)))
    if mass is None and density is None:
        raise GraspInputError(f"{str(path)!r}: a bare mesh needs mass= (kg) or density= (kg/m^3)")
    if mass is None:
        mass = as_positive_float(density, "density") * raw.volume
    mass = as_mass(mass)
    # O: the mesh frame shifted to the centre of mass.
    shift = np.eye(4)
    shift[:3, 3] = -raw.center_of_mass
    shape = MeshShape.from_file(file, scale=scale, transform=shift)
    rest_pose, grasp_yaw = _mesh_rest_pose(shape.vertices)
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


def _mesh_rest_pose(vertices: np.ndarray) -> tuple[tuple[float, ...], float]:
    """A bare mesh's rest pose: as :func:`standing_rest_pose`, or (a mesh no side of which
    fits the hand: it can still be position-optimised) upright in its own frame."""
    try:
        return standing_rest_pose(vertices, _default_opening())
    except GraspInputError:
        return (0.0, 0.0, -float(vertices[:, 2].min()), 0.0, 0.0, 0.0), 0.0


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
