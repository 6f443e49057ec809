"""Tests of the triangle-mesh shape (issue 11 item 2): closest points, normals, curvature,
rays, mass properties, file reading, errors, and the position controllers on meshes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.box import Box
from drake_grasp.geometry.ellipsoid import Sphere
from drake_grasp.geometry.mesh import MeshShape
from drake_grasp.geometry.normal_cones import strict_equilibrium_check
from drake_grasp.geometry.triangles import closest_points_on_triangles
from drake_grasp.mechanics.residuals import force_residual, moment_residual
from drake_grasp.position.controllers import optimize_contact_positions

R = 0.04
YCB = Path(os.environ.get("DRAKE_MODELS_PATH", "/nonexistent")) / "ycb" / "meshes"


def _brute_force_distance(mesh: MeshShape, points: np.ndarray) -> np.ndarray:
    """Distance to the mesh by trimesh's own point-triangle routine over EVERY triangle (an
    independent implementation, no spatial index)."""
    triangles = mesh.vertices[mesh.faces]
    out = []
    for x in points:
        closest = trimesh.triangles.closest_point(triangles, np.repeat(x[None], len(triangles), 0))
        out.append(np.linalg.norm(closest - x, axis=1).min())
    return np.array(out)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)))


@pytest.fixture(scope="module")
def icosphere() -> MeshShape:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=R)
    return MeshShape(sphere.vertices, sphere.faces, name="icosphere")


def test_point_triangle_regions_by_hand():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    points = np.array(
        [[0.2, 0.2, 0.5], [-1, -1, 0], [2, -0.5, 0], [0.5, -1, 0], [1, 1, 0], [-0.5, 0.5, 0]]
    )
    q, w = closest_points_on_triangles(points, *(np.repeat(v[None], 6, 0) for v in (a, b, c)))
    expected = [[0.2, 0.2, 0], [0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0], [0, 0.5, 0]]
    assert np.allclose(q, expected)
    assert np.allclose(w.sum(axis=1), 1.0) and (w >= -1e-15).all()
    assert np.allclose(w @ np.stack([a, b, c]), q)


def test_icosphere_against_the_analytic_sphere(icosphere):
    sphere = Sphere(R)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(40, 3)) * R * rng.uniform(0.3, 1.6, size=(40, 1))
    q = icosphere.project(points)
    # exact closest points: the distance equals the brute-force one over all triangles
    assert np.allclose(np.linalg.norm(q - points, axis=1), _brute_force_distance(icosphere, points))
    assert np.abs(icosphere.signed_distance(q)).max() < 1e-15
    # the tessellation lies within its chord error of the sphere: 1 - cos(edge / 2r) ~ 0.5 %
    assert np.abs(np.linalg.norm(q, axis=1) - R).max() < 0.01 * R
    sd = icosphere.signed_distance(points)
    assert np.array_equal(np.sign(sd), np.sign(sphere.signed_distance(points)))
    assert np.abs(sd - sphere.signed_distance(points)).max() < 0.01 * R
    # interpolated normals: within a fraction of a degree of the sphere's, far closer than the
    # flat triangles' (which are off by up to half the angle between neighbouring faces)
    surface = icosphere.sample_surface(500, rng)
    smooth = _angle_deg(icosphere.normal(surface), sphere.normal(surface))
    flat = _angle_deg(
        icosphere.face_normals[icosphere.triangle_index(surface)], sphere.normal(surface)
    )
    assert smooth.max() < 0.5 and smooth.mean() < 0.2 * flat.mean()
    # curvature: the Weingarten map of the sphere is I / r
    k = icosphere.curvature(surface)
    assert np.allclose(k.mean(axis=0) * R, np.eye(2), atol=0.02)
    t1, t2 = icosphere.tangent_frame(surface)
    assert np.allclose(np.cross(t1, t2), icosphere.normal(surface))


@pytest.mark.slow
def test_curvature_is_the_derivative_of_the_normal(icosphere):
    """dn = [t1 t2] K du for an in-plane step (central differences; K is not symmetric in
    general on a mesh, so both columns are checked)."""
    mesh = (
        MeshShape.from_file(YCB / "005_tomato_soup_can_textured.gltf")
        if YCB.is_dir()
        else icosphere
    )
    for x in mesh.sample_surface(5, np.random.default_rng(2)):
        fn = mesh.face_normals[mesh.triangle_index(x)]
        t1, t2 = mesh.tangent_frame(x)
        k = mesh.curvature(x)
        h = 1e-8 * mesh.characteristic_length
        for col, t in enumerate((t1, t2)):
            step = t - (t @ fn) * fn  # the retraction moves the point in the triangle's plane
            dn = (mesh.normal(x + h * step) - mesh.normal(x - h * step)) / (2 * h)
            assert np.allclose([dn @ t1, dn @ t2], k[:, col], rtol=1e-3, atol=1e-3 / h**0 * 1e-2)


def test_cube_mesh_agrees_with_box():
    box = Box(0.05)
    cube = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    mesh = MeshShape(cube.vertices, cube.faces, name="cube")
    points = np.random.default_rng(1).uniform(-0.04, 0.04, size=(400, 3))
    assert np.allclose(mesh.project(points), box.project(points), atol=1e-15)
    assert np.allclose(mesh.signed_distance(points), box.signed_distance(points), atol=1e-15)
    surface = box.sample_surface(400, np.random.default_rng(2))
    assert np.array_equal(mesh.normal(surface), box.normal(surface))  # creases kept sharp
    assert not mesh.curvature(surface).any()
    assert mesh.characteristic_length == pytest.approx(box.characteristic_length)
    assert np.allclose(mesh.ray_exit([0.01, 0.02, 0.025], [0, 0, -1]), [0.01, 0.02, -0.025])
    # mass properties by hand: volume a^3, centre 0, inertia per unit mass a^2 / 6
    assert mesh.watertight and mesh.mass_properties_from == "mesh"
    assert mesh.volume == pytest.approx(0.05**3)
    assert np.allclose(mesh.center_of_mass, 0.0, atol=1e-15)
    assert np.allclose(mesh.unit_inertia, np.eye(3) * 0.05**2 / 6)
    assert np.allclose(mesh.inertia(2.0), np.eye(3) * 2.0 * 0.05**2 / 6)
    # the controllers on the mesh do what they do on the Box (flat faces, edges unfolded)
    start = np.array([[0.025, 0.004, 0.003], [0.002, 0.025, -0.005]])
    on_mesh = optimize_contact_positions(mesh, start)
    on_box = optimize_contact_positions(box, start)
    assert on_mesh.converged and on_box.converged
    assert np.allclose(on_mesh.normals, on_box.normals)


def test_open_mesh_takes_mass_properties_from_its_hull_and_inverted_winding_is_fixed():
    cube = trimesh.creation.box(extents=[0.02, 0.04, 0.06])
    up = cube.face_normals[:, 2] > 0.5
    open_mesh = MeshShape(cube.vertices, cube.faces[~up], name="open box")
    assert not open_mesh.watertight and open_mesh.mass_properties_from == "convex_hull"
    assert open_mesh.volume == pytest.approx(0.02 * 0.04 * 0.06)
    assert np.allclose(np.diag(open_mesh.unit_inertia), np.array([52, 40, 20]) * 1e-4 / 12)
    inverted = MeshShape(cube.vertices, cube.faces[:, ::-1], name="inverted")
    assert inverted.volume == pytest.approx(0.02 * 0.04 * 0.06)
    assert inverted.normal([0.0, 0.0, 0.1]) == pytest.approx([0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    ("vertices", "faces", "match"),
    [
        (np.empty((0, 3)), np.empty((0, 3), dtype=int), "empty"),
        (np.eye(3), np.empty((0, 3), dtype=int), "empty"),
        ([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], "finite"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]], "indices"),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], "non-zero area"),
        ([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], "volume"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0.0, 1.0, 2.0]], "integer"),
    ],
)
def test_bad_meshes_raise_grasp_input_error(vertices, faces, match):
    with pytest.raises(GraspInputError, match=match):
        MeshShape(vertices, faces)


def test_from_file_formats_scale_and_errors(tmp_path):
    cube = trimesh.creation.box(extents=[50.0, 50.0, 50.0])  # millimetres
    for suffix in (".obj", ".stl", ".ply", ".glb"):
        path = tmp_path / f"cube{suffix}"
        cube.export(path)
        mesh = MeshShape.from_file(path, scale=0.001)
        assert mesh.watertight and mesh.volume == pytest.approx(0.05**3)
        assert mesh.characteristic_length == pytest.approx(np.sqrt(3) * 0.025)
    pose = np.eye(4)
    pose[:3, 3] = [0.1, 0.0, 0.0]
    moved = MeshShape.from_file(tmp_path / "cube.obj", scale=0.001, transform=pose)
    assert np.allclose(moved.center_of_mass, [0.1, 0.0, 0.0])
    with pytest.raises(GraspInputError, match="not found"):
        MeshShape.from_file(tmp_path / "missing.obj")
    (tmp_path / "notes.txt").write_text("v 0 0 0\n")
    with pytest.raises(GraspInputError, match="unknown format"):
        MeshShape.from_file(tmp_path / "notes.txt")
    with pytest.raises(GraspInputError, match="scale"):
        MeshShape.from_file(tmp_path / "cube.obj", scale=0.0)
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(GraspInputError, match="empty"):
        MeshShape.from_file(tmp_path / "empty.obj")


def _torus() -> MeshShape:
    torus = trimesh.creation.torus(0.05, 0.02, major_sections=64, minor_sections=32)
    return MeshShape(torus.vertices, torus.faces, name="torus")


def _l_shape() -> MeshShape:
    a, b, h = 0.06, 0.03, 0.04
    outline = np.array([[0, 0], [a, 0], [a, b], [b, b], [b, a], [0, a]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]])
    prism = trimesh.creation.extrude_triangulation(outline, triangles, h)
    return MeshShape(prism.vertices, prism.faces, name="L-shape")


def _assert_mesh_ufe(mesh: MeshShape, solution) -> None:
    """UFE by the residuals module, contacts on the surface, normals near their triangles'
    (the smooth field's at the contacts, or on the faces' own normals the strict check)."""
    p, n = solution.positions, np.asarray(solution.normals)
    if solution.normal_model == "smooth":
        assert np.allclose(n, mesh.normal(p), atol=1e-12)
    else:
        assert strict_equilibrium_check(mesh, p, n).ufe
    assert solution.converged
    assert np.abs(mesh.signed_distance(p)).max() < 1e-6
    assert force_residual(n) <= 1e-12
    assert moment_residual(p, n) / mesh.characteristic_length**2 <= 1e-12
    if solution.normal_model == "smooth":
        triangle = mesh.face_normals[mesh.triangle_index(p)]
        assert _angle_deg(n, triangle).max() < 10.0


@pytest.mark.slow
def test_torus_pinch_reaches_ufe_across_the_tube():
    """Two contacts on the top and the bottom of the tube (z = +-r at radius R), 0.1 rad apart
    around the axis. Every pair antipodal across the tube (same azimuth, through the core
    circle rho = R, z = 0) is a UFE: normals opposite, along the chord of length 2 r."""
    mesh = _torus()
    assert mesh.watertight
    start = np.array([[0.05, 0.0, 0.02], [0.05 * np.cos(0.1), 0.05 * np.sin(0.1), -0.02]])
    # on the faces' own normals: a double normal of the tessellated tube, a chord across it
    faceted = optimize_contact_positions(mesh, start)
    _assert_mesh_ufe(mesh, faceted)
    assert np.linalg.norm(faceted.positions[0] - faceted.positions[1]) == pytest.approx(
        0.04, rel=0.05
    )
    # the smooth field: exactly the smooth torus' antipodal pairs
    solution = optimize_contact_positions(mesh, start, normals="smooth")
    _assert_mesh_ufe(mesh, solution)
    p = solution.positions
    middle = p.mean(axis=0)
    assert np.hypot(middle[0], middle[1]) == pytest.approx(0.05, abs=5e-4)
    assert middle[2] == pytest.approx(0.0, abs=5e-4)
    assert np.linalg.norm(p[0] - p[1]) == pytest.approx(0.04, abs=1e-3)
    azimuth = np.arctan2(p[:, 1], p[:, 0])
    assert azimuth[0] == pytest.approx(azimuth[1], abs=1e-3)
    chord = (p[0] - p[1]) / np.linalg.norm(p[0] - p[1])
    assert abs(chord @ solution.normals[0]) == pytest.approx(1.0, abs=1e-6)


def test_l_shape_same_face_start_escapes_to_the_opposite_face():
    """Both contacts on the L's outer face x = 0 (a flat face of a non-convex prism): the escape
    restarts one on the face x = 0.06 behind it, and the pair faces each other along x."""
    mesh = _l_shape()
    assert mesh.watertight
    # the face x = 0 spans y in [0, 0.06], z in [0, 0.04]; behind y < 0.03 lies x = 0.06
    start = np.array([[0.0, 0.01, 0.025], [0.0, 0.02, 0.01]])
    solution = optimize_contact_positions(mesh, start, normals="smooth")  # the controllers
    _assert_mesh_ufe(mesh, solution)
    assert solution.escapes and solution.escapes[0][2] == "opposite"
    assert np.allclose(np.abs(solution.normals[:, 0]), 1.0)
    assert np.allclose(solution.positions[0, 1:], solution.positions[1, 1:], atol=1e-9)
    assert np.ptp(solution.positions[:, 0]) == pytest.approx(0.06)


def test_l_shape_mass_properties_by_hand():
    mesh = _l_shape()
    # two boxes: 0.06 x 0.03 and 0.03 x 0.03 (x 0.04 high): area 0.0027, centroid by hand
    area = 0.06 * 0.03 + 0.03 * 0.03
    cx = (0.06 * 0.03 * 0.03 + 0.03 * 0.03 * 0.015) / area
    cy = (0.06 * 0.03 * 0.015 + 0.03 * 0.03 * 0.045) / area
    assert mesh.volume == pytest.approx(area * 0.04)
    assert np.allclose(mesh.center_of_mass, [cx, cy, 0.02])


@pytest.mark.slow
@pytest.mark.skipif(not YCB.is_dir(), reason="DRAKE_MODELS_PATH has no ycb/meshes")
def test_ycb_mustard_bottle_mesh():
    mesh = MeshShape.from_file(YCB / "006_mustard_bottle_textured.gltf")
    assert len(mesh.faces) > 10_000
    # not closed: mass properties from the convex hull, which holds the mesh's volume
    assert mesh.mass_properties_from == "convex_hull"
    assert mesh.volume >= abs(mesh._mesh.volume)
    rng = np.random.default_rng(0)
    surface = mesh.sample_surface(200, rng)
    assert np.abs(mesh.signed_distance(surface)).max() < 1e-12
    solution = optimize_contact_positions(mesh, mesh.sample_surface(2, rng))
    _assert_mesh_ufe(mesh, solution)


@pytest.mark.slow
@pytest.mark.skipif(not YCB.is_dir(), reason="DRAKE_MODELS_PATH has no ycb/meshes")
def test_ycb_sugar_box_start_that_stalled_reaches_ufe_with_joint_steps():
    """Start 13 of the benchmark's sugar-box set (seed 1): the switching controller alone ends
    with normals 3.6 degrees off antipodal (eps_f 2e-3) after its escapes (before the joint
    steps existed: stalled after 360 steps and 5 escapes); the mesh's second stage (joint
    Gauss-Newton on [f; tau / L]) reaches UFE."""
    mesh = MeshShape.from_file(YCB / "004_sugar_box_textured.gltf")
    rng = np.random.default_rng(1)
    starts = [mesh.sample_surface(2, rng) for _ in range(14)]
    alone = optimize_contact_positions(mesh, starts[13], joint_step=False, normals="smooth")
    assert not alone.converged
    assert alone.force_residual > 1e-6
    solution = optimize_contact_positions(mesh, starts[13], normals="smooth")
    _assert_mesh_ufe(mesh, solution)
    assert solution.iterations > alone.iterations  # the second stage ran after the first
