"""Position optimisation on a mesh's own normals (issue 19): normal cones, generalised double
normals, the families of benchmarks/mesh_families.py, rays from a cavity."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.mesh import MeshShape
from drake_grasp.geometry.normal_cones import (
    cone_angle,
    face_angles_deg,
    incident_triangles,
    pair_cone_normals,
    strict_equilibrium_check,
)
from drake_grasp.geometry.rays import exit_distance
from drake_grasp.position.controllers import optimize_contact_positions

ROOT = Path(__file__).resolve().parents[1]


def _families():
    spec = importlib.util.spec_from_file_location(
        "mesh_families", ROOT / "benchmarks" / "mesh_families.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def cube():
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    return MeshShape(box.vertices, box.faces, name="cube")


def test_incident_triangles_face_edge_vertex(cube):
    # a face interior: the two triangles of the +x face meet on its diagonal; a point off the
    # diagonal touches one, an edge point two faces (its side triangles), a corner all faces
    # of its star
    face = incident_triangles(cube, [[0.025, 0.01, -0.005]])[0]
    assert len(face) == 1 and np.allclose(cube.face_normals[face[0]], [1, 0, 0])
    edge = incident_triangles(cube, [[0.025, 0.025, 0.004]])[0]
    normals = {tuple(np.round(cube.face_normals[t], 12)) for t in edge}
    assert normals == {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)}
    corner = incident_triangles(cube, [[0.025, 0.025, 0.025]])[0]
    normals = {tuple(np.round(cube.face_normals[t], 12)) for t in corner}
    assert normals == {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)}


def test_cone_angle_by_hand():
    g = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert cone_angle(np.array([1.0, 1.0, 0.0]) / math.sqrt(2), g) == pytest.approx(0.0, abs=1e-12)
    # (1, 1, 1)/sqrt(3) projects onto (1, 1, 0)/sqrt(2): the angle is atan(1 / sqrt(2))
    d = np.ones(3) / math.sqrt(3)
    assert cone_angle(d, g) == pytest.approx(math.atan(1 / math.sqrt(2)), rel=1e-12)
    # outside the wedge: (1, -1, 0) is 45 degrees from its nearest generator (1, 0, 0)
    d = np.array([1.0, -1.0, 0.0]) / math.sqrt(2)
    assert cone_angle(d, g) == pytest.approx(math.pi / 4, rel=1e-12)


def test_face_angles_by_hand(cube):
    p = np.array([[0.025, 0.01, -0.005], [0.025, 0.025, 0.004], [0.025, 0.025, 0.004]])
    n = np.array([[1.0, 0.1, 0.0], [1.0, 2.0, 0.0], [1.0, 0.0, 1.0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    angles = face_angles_deg(cube, p, n)
    # on the face: atan(0.1); on the edge, inside the (x, y) wedge: 0; on the edge but tilted
    # out of the wedge towards z: 45 degrees to its nearest face normal (1, 0, 0)
    assert angles == pytest.approx([math.degrees(math.atan(0.1)), 0.0, 45.0], abs=1e-9)


def test_edge_straddling_start_on_the_cube_is_an_equilibrium(cube):
    # Two contacts on opposite vertical edges at the same height: u = (1, 1, 0)/sqrt(2) lies
    # in both edges' cones, a UFE on the normals the simulation sees. Today's method (the
    # interpolated field) moves both contacts off the edges onto a pair of faces.
    start = np.array([[0.025, 0.025, 0.004], [-0.025, -0.025, 0.004]])
    new = optimize_contact_positions(cube, start)
    assert new.remedy == "at_start" and new.iterations == 0 and new.converged
    np.testing.assert_allclose(new.positions, start, atol=1e-15)
    u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    np.testing.assert_allclose(new.normals, [u, -u], atol=1e-15)
    assert strict_equilibrium_check(cube, new.positions, new.normals).ufe
    old = optimize_contact_positions(cube, start, normals="smooth")
    assert old.iterations > 0 and np.abs(old.positions - start).max() > 0.01


def test_edge_start_that_alternates_today(cube):
    # opposite edges at different heights: today's switching controller meets the
    # alternation signature (both contacts hop over their edges); the default reaches a
    # strict UFE on the faces' own normals
    start = np.array([[0.025, 0.025, 0.0055], [-0.025, -0.025, -0.0092]])
    old = optimize_contact_positions(cube, start, normals="smooth")
    assert bool(old.history["alternation"].any())
    new = optimize_contact_positions(cube, start)
    check = strict_equilibrium_check(cube, new.positions, new.normals)
    assert check.ufe and new.converged and new.normal_model == "faces"
    assert max(new.face_angles_deg) == 0.0


@pytest.mark.slow
def test_concave_start_that_stalls_today():
    name, v, f = _families().family_meshes("cavity", 2, seed=0)[1]
    bowl = MeshShape(v, f, name=name)
    start = np.array([[0.00849, 0.02574, -0.01062], [-0.00682, 0.03568, -0.00544]])
    # contact 0 is inside the bowl, on its concave surface: its face looks up and inward
    face = bowl.face_normals[bowl.triangle_index(start[0])]
    assert face[2] > 0.5 and float(face[:2] @ start[0, :2]) < 0.0
    old = optimize_contact_positions(bowl, start, normals="smooth")
    assert old.stalled and not old.converged
    new = optimize_contact_positions(bowl, start)
    assert strict_equilibrium_check(bowl, new.positions, new.normals).ufe
    assert new.converged and new.force_residual <= 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("family", ["low_poly_convex", "organic", "cavity", "blocks"])
def test_family_slice_reaches_strict_ufe(family):
    """Two meshes of each generated family (seed 0), two seeded starts each: every result
    passes the strict check, recomputed from the triangles."""
    meshes = _families().family_meshes(family, 2, seed=0)
    for k, (name, v, f) in enumerate(meshes):
        mesh = MeshShape(v, f, name=name)
        rng = np.random.default_rng(k)
        for _ in range(2):
            sol = optimize_contact_positions(mesh, mesh.sample_surface(2, rng))
            check = strict_equilibrium_check(mesh, sol.positions, sol.normals)
            assert check.ufe, (name, check)
            assert sol.converged and sol.normal_model == "faces"
            # the residuals the solution reports are those of its normals
            assert sol.force_residual == pytest.approx(check.force_residual, abs=1e-30)


@pytest.mark.slow
def test_max_separation_is_respected():
    name, v, f = _families().family_meshes("blocks", 1, seed=0)[0]
    block = MeshShape(v, f, name=name)
    rng = np.random.default_rng(3)
    extent = float(np.ptp(block.vertices, axis=0).min())
    for _ in range(3):
        start = block.sample_surface(2, rng)
        sol = optimize_contact_positions(block, start, max_separation=1.01 * extent)
        if sol.converged:
            assert np.linalg.norm(sol.positions[0] - sol.positions[1]) <= 1.01 * extent
    # nothing is reachable within a tenth of the smallest extent: not converged, "none"
    sol = optimize_contact_positions(block, start, max_separation=0.1 * extent)
    assert not sol.converged and sol.remedy == "none"


def test_pair_cone_normals_rejects_a_non_equilibrium(cube):
    assert pair_cone_normals(cube, [[0.025, 0.0, 0.0], [-0.025, 0.01, 0.0]]) is None
    n = pair_cone_normals(cube, [[0.025, 0.0, 0.0], [-0.025, 0.0, 0.0]])
    np.testing.assert_allclose(n, [[1, 0, 0], [-1, 0, 0]], atol=1e-15)


def test_exit_distance_from_a_cavity():
    # a cup: outer wall from radius 0.04 at z = 0 to 0.045 at z = 0.05, bottom 4 mm thick;
    # its centre of mass lies in the cavity
    profile = np.array(
        [[0, 0], [0.04, 0], [0.045, 0.05], [0.041, 0.05], [0.036, 0.004], [0, 0.004]]
    )
    mesh = trimesh.creation.revolve(profile, sections=64)
    cup = MeshShape(mesh.vertices, mesh.faces, name="cup")
    c = cup.center_of_mass
    assert cup.signed_distance(c) > 0.0
    # sideways: the outer wall's radius at the height of c (between two sections' planes the
    # wall is a chord, so within the 64-gon's sagitta)
    radius = 0.04 + 0.005 * c[2] / 0.05
    assert exit_distance(cup, c, [1.0, 0.0, 0.0]) == pytest.approx(radius, rel=2e-3)
    assert exit_distance(cup, c, [0.0, 0.0, -1.0]) == pytest.approx(c[2], rel=1e-9)
    # up, through the opening: the cup's extent above c
    assert exit_distance(cup, c, [0.0, 0.0, 1.0]) == pytest.approx(0.05 - c[2], rel=1e-9)


def test_level_keeps_the_contact_line_horizontal(cube):
    # a jaw that closes horizontally: from a start on the top and bottom faces (a vertical
    # pair, a UFE) the search keeps only pairs within 2 degrees of the plane z = 0
    start = np.array([[0.004, 0.003, 0.025], [0.002, -0.004, -0.025]])
    free = optimize_contact_positions(cube, start)
    axis = free.positions[0] - free.positions[1]
    assert abs(axis[2]) / np.linalg.norm(axis) > 0.9
    level = optimize_contact_positions(cube, start, level=([0.0, 0.0, 1.0], 2.0))
    assert level.converged and strict_equilibrium_check(cube, level.positions, level.normals).ufe
    axis = level.positions[0] - level.positions[1]
    assert abs(axis[2]) / np.linalg.norm(axis) <= math.sin(math.radians(2.0))


def test_regrasp_candidates_outside_the_hands_reach_are_never_chosen():
    """A top-down jaw (travel 0.04 m, level within 2 degrees): targets 0.05 m apart on a level
    line are reachable; 0.09 m apart, or 0.05 m apart with one 5 mm higher (5.7 degrees),
    are not."""
    from drake_grasp.pipeline.targets import within_reach

    reach = {"max_separation": 0.08, "level": (np.array([0.0, 0.0, 1.0]), 2.0)}
    assert within_reach(reach, [[0.0, 0.025, 0.0], [0.0, -0.025, 0.0]])
    assert not within_reach(reach, [[0.0, 0.045, 0.0], [0.0, -0.045, 0.0]])
    assert not within_reach(reach, [[0.0, 0.025, 0.005], [0.0, -0.025, 0.0]])
    assert within_reach(reach, [[0.0, 0.025, 0.0015], [0.0, -0.025, 0.0]])  # 1.7 degrees
    assert within_reach({}, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])  # no limits known


def test_the_controllers_step_on_the_faces_by_default(cube):
    # the faces view: the face normal inside a face, one of the two faces' normals on an edge
    # (a generator of its cone), zero curvature; the default reports "faces", smoothing
    # (the controllers' stage on the interpolated field) is reported as "faces_smoothed"
    from drake_grasp.position.faceted import faceted_view

    view = faceted_view(cube)
    assert faceted_view(cube) is view  # built once per mesh
    np.testing.assert_allclose(view.normal([[0.025, 0.01, -0.005]]), [[1, 0, 0]], atol=1e-12)
    edge = view.normal([[0.025, 0.025, 0.004]])[0]
    assert min(np.abs(edge - [1, 0, 0]).max(), np.abs(edge - [0, 1, 0]).max()) <= 1e-12
    assert not np.any(view.curvature([[0.025, 0.01, -0.005], [0.025, 0.025, 0.004]]))
    start = np.array([[0.025, 0.004, 0.003], [0.002, 0.025, -0.005]])  # adjacent faces
    default = optimize_contact_positions(cube, start)
    smoothed = optimize_contact_positions(cube, start, smoothing=True)
    assert (default.normal_model, smoothed.normal_model) == ("faces", "faces_smoothed")
    with pytest.raises(GraspInputError, match="smoothing"):
        optimize_contact_positions(cube, start, smoothing="yes")
    for sol in (default, smoothed):
        assert strict_equilibrium_check(cube, sol.positions, sol.normals).ufe


def test_columns_above_the_contacts(cube):
    """A cup standing upright (opening up): above its inner floor the column is free, above
    its outer bottom it crosses the cup; lying on its side (up = +x) the inner floor's column
    crosses the wall. On the cube, the column above a side face's point is free."""
    from drake_grasp.position.faceted import columns_free

    profile = np.array(
        [[0, 0], [0.04, 0], [0.045, 0.05], [0.041, 0.05], [0.036, 0.004], [0, 0.004]]
    )
    mesh = trimesh.creation.revolve(profile, sections=32)
    cup = MeshShape(mesh.vertices, mesh.faces, name="cup")
    points = [[0.0, 0.0, 0.004], [0.0, 0.0, 0.0]]
    normals = [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]
    assert columns_free(cup, points, normals, [0.0, 0.0, 1.0]).tolist() == [True, False]
    assert columns_free(cup, points[:1], normals[:1], [1.0, 0.0, 0.0]).tolist() == [False]
    assert columns_free(cube, [[0.025, 0.0, 0.0]], [[1.0, 0.0, 0.0]], [0, 0, 1.0]).all()


def test_targets_on_a_mesh_carry_the_faces_normals(cube):
    from drake_grasp.geometry.normal_cones import surface_normals
    from drake_grasp.position.centring import centre_on_com

    points = np.array([[0.025, 0.01, -0.005], [-0.025, 0.01, -0.005]])
    np.testing.assert_allclose(surface_normals(cube, points), [[1, 0, 0], [-1, 0, 0]], atol=1e-15)
    from drake_grasp.geometry.box import Box

    box = Box(0.05)  # any other shape: its own normal field
    np.testing.assert_array_equal(surface_normals(box, points), box.normal(points))
    # a UFE pair off the centre of mass slides onto it; its normals are the faces'
    moved, normals, ok = centre_on_com(cube, points, [[1, 0, 0], [-1, 0, 0]])
    assert ok and np.allclose(moved[:, 1:], 0.0, atol=1e-12)
    np.testing.assert_array_equal(normals, cube.face_normals[cube.triangle_index(moved)])


def test_contact_features_by_hand(cube):
    from drake_grasp.geometry.normal_cones import contact_features

    points = [[0.025, 0.01, -0.005], [0.025, 0.0, 0.0], [0.025, 0.025, 0.004], [0.025] * 3]
    # a face's interior, its diagonal (two coplanar triangles: one face), an edge, a corner
    assert contact_features(cube, points) == ("face", "face", "edge", "vertex")
    assert contact_features(cube, [[0.03, 0.0, 0.0]]) == ("off",)


def test_clearance_excludes_a_contact_under_the_object(cube):
    # top and bottom faces: a UFE at the start, but a finger on the bottom face would sit
    # under the cube; with the columns above the contacts required free, the search moves on
    from drake_grasp.position.faceted import columns_free

    start = np.array([[0.004, 0.003, 0.025], [0.004, 0.003, -0.025]])
    assert optimize_contact_positions(cube, start).remedy == "at_start"
    up = np.array([0.0, 0.0, 1.0])
    sol = optimize_contact_positions(cube, start, clearance=up)
    assert sol.converged and sol.remedy != "at_start"
    assert strict_equilibrium_check(cube, sol.positions, sol.normals).ufe
    assert columns_free(cube, sol.positions, sol.normals, up).all()
    with pytest.raises(GraspInputError, match="clearance"):
        optimize_contact_positions(cube, start, clearance=[0.0, 0.0, 0.0])
