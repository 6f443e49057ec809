"""Tests for the shapes of drake_grasp.geometry (shapes, polyhedron, box, ellipsoid): hand values,
independent formulations, properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import minimize

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.box import _SMALL_BATCH, Box
from drake_grasp.geometry.ellipsoid import Ellipsoid, Sphere
from drake_grasp.geometry.polyhedron import ConvexPolyhedron, read_mesh_vertices

SQ = 1.0 / np.sqrt(2.0)
coordinate = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate, coordinate).map(np.array)
FAST = settings(max_examples=40, deadline=None)


def _check_frames(shape, points):
    n = shape.normal(points)
    t1, t2 = shape.tangent_frame(points)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(t1, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(t1 * t2, axis=-1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(t1 * n, axis=-1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(t1, t2), n, atol=1e-12)


# --------------------------------------------------------------------------------- Box
def test_box_hand_values():
    box = Box([1.0, 2.0, 3.0])
    points = np.array(
        [
            [0.1, 0.2, 0.3],  # inside, nearest face +x (slack 0.4)
            [2.0, 0.0, 0.0],  # outside beyond +x
            [1.5, 2.0, 0.0],  # outside near the +x/+y edge
            [0.0, 0.0, 0.0],  # centre: slack (0.5, 1, 1.5) -> +x (positive side on a tie)
            [0.0, 0.0, -1.4],  # inside, nearest face -z
        ]
    )
    expected = np.array(
        [[0.5, 0.2, 0.3], [0.5, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, -1.5]]
    )
    np.testing.assert_allclose(box.project(points), expected)
    np.testing.assert_allclose(
        box.signed_distance(points), [-0.4, 1.5, np.hypot(1.0, 1.0), -0.5, -0.1]
    )
    np.testing.assert_array_equal(box.face_index(points), [0, 0, 0, 0, 5])
    np.testing.assert_allclose(box.normal(points[4]), [0.0, 0.0, -1.0])
    assert box.project(points[0]).shape == (3,)
    assert box.signed_distance(points[0]).shape == ()
    assert box.characteristic_length == pytest.approx(np.sqrt(0.25 + 1 + 2.25))
    np.testing.assert_array_equal(box.curvature(points), np.zeros((5, 2, 2)))
    assert len(box.faces) == 6 and box.edges.shape == (12, 2) and len(box.vertices) == 8
    assert [face.area for face in box.faces] == pytest.approx([6, 6, 3, 3, 2, 2])


def test_box_edge_rule():
    box = Box(1.0)
    edge = np.array([0.5, 0.5, 0.1])  # on the +x/+y edge
    # exactly on the edge: tie -> lowest face index (+x is 0, +y is 2)
    assert box.face_index(edge) == 0
    # approached from outside, more along +y than +x: +y
    assert box.face_index(edge + np.array([0.01, 0.02, 0.0])) == 2
    # approached from inside, closer to the +y plane: +y; an inside point on the diagonal
    # ties between the two faces -> the lowest index
    assert box.face_index([0.45, 0.48, 0.1]) == 2
    assert box.face_index([0.45, 0.45, 0.1]) == 0
    # a hint wins when the projection lies on the hinted face, is ignored otherwise
    assert box.face_index(edge, face_hint=2) == 2
    np.testing.assert_allclose(box.normal(edge, face_hint=2), [0.0, 1.0, 0.0])
    assert box.face_index([0.5, 0.0, 0.0], face_hint=2) == 0
    np.testing.assert_array_equal(box.face_index([edge, edge], face_hint=[2, 0]), [2, 0])
    with pytest.raises(GraspInputError, match="face_hint"):
        box.normal(edge, face_hint=6)
    with pytest.raises(GraspInputError, match="face_hint"):
        box.normal([edge, edge], face_hint=[1, 2, 3])


@pytest.mark.parametrize("size", [0.0, -1.0, [1.0, 0.0, 1.0], [1.0, np.nan, 1.0], [1.0, 2.0]])
def test_box_rejects_bad_sizes(size):
    with pytest.raises(GraspInputError, match="size"):
        Box(size)


def test_points_are_validated():
    box = Box(1.0)
    with pytest.raises(GraspInputError, match="finite"):
        box.project([np.nan, 0.0, 0.0])
    with pytest.raises(GraspInputError, match="shape"):
        box.normal([[1.0, 2.0]])
    with pytest.raises(GraspInputError, match="numeric"):
        box.project(["a", "b", "c"])


def test_box_agrees_with_generic_polyhedron():
    """The closed-form Box against the generic hull code on the same cuboid."""
    box = Box([0.04, 0.1, 0.07])
    hull = ConvexPolyhedron(box.vertices)
    rng = np.random.default_rng(3)
    points = np.vstack(
        [
            rng.uniform(-0.1, 0.1, (400, 3)),
            box.sample_surface(100, rng),
            np.round(rng.uniform(-1, 1, (50, 3))) * box.half,  # corners, edge midpoints, ...
        ]
    )
    np.testing.assert_allclose(box.project(points), hull.project(points), atol=1e-15)
    np.testing.assert_allclose(box.signed_distance(points), hull.signed_distance(points))
    off_edges = (np.abs(np.abs(box.project(points)) - box.half) < 1e-12).sum(axis=1) == 1
    np.testing.assert_array_equal(box.normal(points)[off_edges], hull.normal(points)[off_edges])


@pytest.mark.slow
@FAST
@given(st.lists(point, min_size=1, max_size=_SMALL_BATCH), st.integers(0, 5))
def test_box_small_batch_path_matches_vectorised(points, hint):
    box = Box([1.0, 1.5, 2.0])
    p = np.array(points) * 0.8
    p[::2] = np.round(p[::2] * 2.0) / 2.0  # hit faces, edges and corners exactly
    q_small, index_small = box._locate_small(p, None)
    q_vec = box._project(p)
    np.testing.assert_array_equal(q_small, q_vec)
    np.testing.assert_array_equal(index_small, box._face_index(p, q_vec, None))
    hints = np.full(len(p), hint)
    np.testing.assert_array_equal(box._locate_small(p, hints)[1], box._face_index(p, q_vec, hints))


@pytest.mark.slow
@FAST
@given(point)
def test_box_projection_properties(p):
    box = Box([1.0, 1.5, 2.0])
    q = box.project(p)
    assert box.signed_distance(q) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(box.project(q), q, atol=1e-15)
    assert abs(box.signed_distance(p)) == pytest.approx(np.linalg.norm(p - q), abs=1e-12)
    # the closest point is at least as close as any sampled surface point
    samples = box.sample_surface(400, 0)
    assert np.linalg.norm(p - q) <= np.linalg.norm(samples - p, axis=1).min() + 1e-12
    _check_frames(box, p)


def test_box_samples_are_uniform_by_area():
    box = Box([1.0, 2.0, 3.0])
    samples = box.sample_surface(6000, 7)
    assert np.abs(box.signed_distance(samples)).max() < 1e-12
    counts = np.bincount(box.face_index(samples), minlength=6)
    expected = 6000 * np.array([6, 6, 3, 3, 2, 2]) / 22
    assert np.all(np.abs(counts - expected) < 4 * np.sqrt(expected))


# ------------------------------------------------------------------------ ConvexPolyhedron
def test_polyhedron_merges_facets_and_drops_redundant_points():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    extra = np.array([[0.5, 0.5, 0.5], [0.5, 0.0, 0.0], [1.0, 0.5, 0.5], [1.0, 1.0, 1.0]])
    cube = ConvexPolyhedron(np.vstack([corners, extra]))  # interior, edge, face, duplicate
    assert len(cube.faces) == 6
    assert len(cube.vertices) == 8
    assert cube.edges.shape == (12, 2) and cube.edge_faces.shape == (12, 2)
    np.testing.assert_allclose(cube.face_normals[0], [1.0, 0.0, 0.0])  # ordering rule
    np.testing.assert_allclose(cube.face_normals[-1], [-1.0, 0.0, 0.0])
    for face in cube.faces:
        assert face.area == pytest.approx(1.0)
        np.testing.assert_allclose(face.vertices @ face.normal, face.offset, atol=1e-15)
        # counter-clockwise seen from outside: (v1 - v0) x (v2 - v1) along +n
        v = face.vertices
        assert np.cross(v[1] - v[0], v[2] - v[1]) @ face.normal > 0
    assert cube.characteristic_length == pytest.approx(np.sqrt(3) / 2)


@pytest.mark.parametrize(
    "vertices",
    [
        [[0, 0, 0], [1, 0, 0], [0, 1, 0]],  # fewer than 4
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 3, 0]],  # coplanar
        [[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]],  # collinear
        [[0, 0, 0]] * 5,  # one point
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.inf]],  # non-finite
        [[0, 0], [1, 0], [0, 1], [1, 1]],  # not 3-D
    ],
)
def test_polyhedron_rejects_degenerate_vertices(vertices):
    with pytest.raises(GraspInputError, match="vertices"):
        ConvexPolyhedron(vertices)


def _closest_point_qp(shape, p):
    """Independent reference: argmin |x - p|^2 s.t. N x <= b (SLSQP), for outside points."""
    constraints = {"type": "ineq", "fun": lambda x: shape.face_offsets - shape.face_normals @ x}
    result = minimize(
        lambda x: np.sum((x - p) ** 2),
        x0=shape.vertices.mean(axis=0),
        jac=lambda x: 2 * (x - p),
        constraints=[constraints],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 200},
    )
    return result.x


@pytest.mark.slow
def test_polyhedron_projection_matches_qp_and_nearest_plane():
    rng = np.random.default_rng(11)
    shape = ConvexPolyhedron(rng.normal(size=(9, 3)))
    points = rng.normal(size=(60, 3)) * 1.5
    q = shape.project(points)
    d = points @ shape.face_normals.T - shape.face_offsets
    outside = d.max(axis=1) > 0
    assert 5 < outside.sum() < 60
    for p, qp in zip(points[outside], q[outside]):
        np.testing.assert_allclose(qp, _closest_point_qp(shape, p), atol=1e-6)
    # inside: the closest surface point is on the nearest face plane
    inside = ~outside
    np.testing.assert_allclose(shape.signed_distance(points[inside]), d[inside].max(axis=1))
    np.testing.assert_allclose(
        np.linalg.norm(q[inside] - points[inside], axis=1), -d[inside].max(axis=1), atol=1e-12
    )
    np.testing.assert_allclose(shape.signed_distance(q), 0.0, atol=1e-12)
    _check_frames(shape, points)


def test_many_faced_hull_projection_matches_qp():
    rng = np.random.default_rng(12)
    u = rng.normal(size=(80, 3))
    shape = ConvexPolyhedron(0.1 * u / np.linalg.norm(u, axis=1, keepdims=True))
    assert len(shape.faces) > 100
    points = rng.normal(size=(15, 3)) * 0.2
    points = points[shape.signed_distance(points) > 0]
    for p, q in zip(points, shape.project(points)):
        np.testing.assert_allclose(q, _closest_point_qp(shape, p), atol=1e-7)


def test_hexagonal_prism_reading_of_fig_6_1():
    prism = ConvexPolyhedron.hexagonal_prism(circumradius=0.05, height=0.1)
    assert len(prism.faces) == 8 and len(prism.vertices) == 12 and len(prism.edges) == 18
    normals = {tuple(np.round(n, 12)) for n in prism.face_normals}
    for n in [(-1, 0, 0), (1, 0, 0), (SQ, 0, -SQ), (-SQ, 0, -SQ), (SQ, 0, SQ), (-SQ, 0, SQ)]:
        assert tuple(np.round(n, 12)) in normals
    assert (0.0, 1.0, 0.0) in normals and (0.0, -1.0, 0.0) in normals
    # equal hexagon edges, apex on the bounding circle, prism length along y
    hexagon_edges = [
        np.linalg.norm(prism.vertices[a] - prism.vertices[b])
        for a, b in prism.edges
        if abs(prism.vertices[a, 1] - prism.vertices[b, 1]) < 1e-12
    ]
    np.testing.assert_allclose(hexagon_edges, hexagon_edges[0])
    assert np.abs(prism.vertices[:, [0, 2]]).max() == pytest.approx(0.05)
    np.testing.assert_allclose(np.ptp(prism.vertices[:, 1]), 0.1)
    # slant 60 degrees: the regular hexagon, every vertex on the circle of radius R
    regular = ConvexPolyhedron.hexagonal_prism(1.0, 1.0, slant_angle_deg=60.0)
    np.testing.assert_allclose(np.linalg.norm(regular.vertices[:, [0, 2]], axis=1), 1.0)
    with pytest.raises(GraspInputError, match="slant_angle_deg"):
        ConvexPolyhedron.hexagonal_prism(1.0, 1.0, slant_angle_deg=90.0)
    with pytest.raises(GraspInputError, match="circumradius"):
        ConvexPolyhedron.hexagonal_prism(-1.0, 1.0)


def test_polyhedron_normal_rule_on_prism_edge():
    prism = ConvexPolyhedron.hexagonal_prism(1.0, 1.0)
    right = int(np.flatnonzero(np.all(np.isclose(prism.face_normals, [1, 0, 0]), axis=1))[0])
    lower = int(np.flatnonzero(np.all(np.isclose(prism.face_normals, [SQ, 0, -SQ]), axis=1))[0])
    corner = prism.vertices[(prism.vertices[:, 0] > 0.1) & (prism.vertices[:, 2] < -0.1)][0]
    p = np.array([corner[0], 0.0, corner[2]])  # on the edge between the two faces
    assert prism.face_index(p) == min(right, lower)
    assert prism.face_index(p, face_hint=lower) == lower
    assert prism.face_index(p, face_hint=right) == right
    np.testing.assert_allclose(
        prism.normal(p + np.array([0.0, 0.0, -1e-3])), [SQ, 0, -SQ]
    )  # approach
    np.testing.assert_allclose(prism.normal(p + np.array([1e-3, 0.0, 0.0])), [1.0, 0.0, 0.0])


def _write_meshes(tmp_path, vertices, triangles):
    obj = tmp_path / "m.obj"
    obj.write_text(
        "# comment\n"
        + "".join(f"v {x} {y} {z}\n" for x, y, z in vertices)
        + "vn 0 0 1\n"
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in triangles)
    )
    ascii_stl = tmp_path / "a.stl"
    lines = ["solid test"]
    for tri in triangles:
        lines += ["facet normal 0 0 0", " outer loop"]
        lines += [f"  vertex {x} {y} {z}" for x, y, z in vertices[list(tri)]]
        lines += [" endloop", "endfacet"]
    ascii_stl.write_text("\n".join([*lines, "endsolid test"]) + "\n")
    binary_stl = tmp_path / "b.stl"
    record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    data = np.zeros(len(triangles), dtype=record)
    data["v"] = vertices[np.array(triangles)]
    binary_stl.write_bytes(b"solid binary header".ljust(80) + np.uint32(len(data)).tobytes())
    with binary_stl.open("ab") as handle:
        handle.write(data.tobytes())
    return obj, ascii_stl, binary_stl


def test_from_mesh_obj_and_stl(tmp_path):
    vertices = np.array([[0, 0, 0], [0.5, 0, 0], [0, 0.25, 0], [0, 0, 0.125]])  # exact in f4
    triangles = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    for path in _write_meshes(tmp_path, vertices, triangles):
        np.testing.assert_allclose(
            np.unique(read_mesh_vertices(path), axis=0), np.unique(vertices, axis=0)
        )
        shape = ConvexPolyhedron.from_mesh(path)
        assert len(shape.faces) == 4
        assert shape.signed_distance([0.05, 0.05, 0.05]) < 0
        assert shape.signed_distance([0.0, 0.0, -0.5]) == pytest.approx(0.5)
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(GraspInputError, match="no vertices"):
        ConvexPolyhedron.from_mesh(tmp_path / "empty.obj")
    with pytest.raises(GraspInputError, match="cannot read"):
        ConvexPolyhedron.from_mesh(tmp_path / "missing.obj")
    (tmp_path / "m.ply").write_text("ply\n")
    with pytest.raises(GraspInputError, match=r"\.obj or \.stl"):
        ConvexPolyhedron.from_mesh(tmp_path / "m.ply")
    (tmp_path / "bad.obj").write_text("v 1 2 x\n")
    with pytest.raises(GraspInputError, match="malformed"):
        ConvexPolyhedron.from_mesh(tmp_path / "bad.obj")


# ----------------------------------------------------------------------- Sphere, Ellipsoid
def test_sphere_hand_values():
    sphere = Sphere(0.2)
    p = np.array([[0.0, 0.3, 0.4], [0.0, 0.0, 0.0], [0.0, 0.0, 0.1]])
    np.testing.assert_allclose(
        sphere.project(p), [[0, 0.12, 0.16], [0.2, 0, 0], [0, 0, 0.2]], atol=1e-15
    )
    np.testing.assert_allclose(sphere.signed_distance(p), [0.3, -0.2, -0.1])
    np.testing.assert_allclose(sphere.normal(p[0]), [0.0, 0.6, 0.8])
    np.testing.assert_allclose(sphere.curvature(p), np.broadcast_to(np.eye(2) * 5, (3, 2, 2)))
    assert sphere.characteristic_length == 0.2
    _check_frames(sphere, sphere.sample_surface(50, 1))
    with pytest.raises(GraspInputError, match="radius"):
        Sphere(0.0)


def test_ellipsoid_axis_cases():
    e = Ellipsoid([0.3, 0.2, 0.1])
    cases = {
        (0.0, 0.0, 0.0): (0.0, 0.0, 0.1),  # centre: along the smallest axis (+ side)
        (0.5, 0.0, 0.0): (0.3, 0.0, 0.0),  # outside on the major axis
        (0.0, 0.0, -0.05): (0.0, 0.0, -0.1),  # inside on the minor axis
        (0.0, 0.05, 0.0): (0.0, 0.05 * 0.04 / 0.03, 0.1 * np.sqrt(1 - (0.2 / 3) ** 2 / 0.04)),
    }
    for p, expected in cases.items():
        np.testing.assert_allclose(e.project(p), expected, atol=1e-15)
    # no component on the smallest axis, but the closed-form branch does not apply
    # ((0.3 * 0.25 / 0.08)^2 + (0.2 * 0.1 / 0.03)^2 > 1): the root find starts at s = 0
    q = e.project([0.25, 0.1, 0.0])
    assert np.all(np.isfinite(q)) and q[2] == 0.0
    assert np.sum((q / e.radii) ** 2) == pytest.approx(1.0)
    n = e.normal(q)
    np.testing.assert_allclose(np.cross(q - [0.25, 0.1, 0.0], n), 0.0, atol=1e-15)
    # an interior point on the major axis far from the centre projects to the major tip region
    q = e.project([0.29, 0.0, 0.0])
    assert q[0] > 0.29 - 1e-12 and q[2] == 0.0
    # hand curvature at the x tip: principal curvatures a / b^2, a / c^2 (t1 = e_y, t2 = e_z)
    np.testing.assert_allclose(e.curvature([0.3, 0.0, 0.0]), np.diag([0.3 / 0.04, 0.3 / 0.01]))
    np.testing.assert_allclose(Ellipsoid(0.5).curvature([0.0, 1.0, 0.0]), np.eye(2) * 2)
    with pytest.raises(GraspInputError, match="radii"):
        Ellipsoid([0.3, -0.2, 0.1])


@pytest.mark.slow
@FAST
@given(point, st.sampled_from([(0.3, 0.2, 0.1), (0.1, 0.1, 0.3), (0.2, 0.05, 0.2), (1, 1, 1)]))
def test_ellipsoid_projection_is_the_closest_point(p, radii):
    e = Ellipsoid(radii)
    p = p * 0.25
    q = e.project(p)
    a = np.array(radii, float)
    assert np.sum((q / a) ** 2) == pytest.approx(1.0, abs=1e-12)
    n = e.normal(p)
    offset = p - q
    # stationarity: p - q is along the normal (Lagrange condition)
    np.testing.assert_allclose(np.cross(offset, n), 0.0, atol=1e-12)
    # global: no sampled surface point is closer; and the sign of the signed distance
    samples = e.sample_surface(2000, 5)
    assert np.linalg.norm(offset) <= np.linalg.norm(samples - p, axis=1).min() + 1e-12
    inside = np.sum((p / a) ** 2) < 1
    assert (e.signed_distance(p) < 0) == inside or np.linalg.norm(offset) < 1e-12
    _check_frames(e, p)


def test_ellipsoid_curvature_matches_finite_differences_of_the_normal():
    e = Ellipsoid([0.3, 0.2, 0.1])
    h = 1e-6
    for q in e.sample_surface(20, 2):
        t1, t2 = e.tangent_frame(q)
        frame = np.column_stack([t1, t2])
        dn = [
            (e.normal(e.project(q + h * t)) - e.normal(e.project(q - h * t))) / (2 * h)
            for t in (t1, t2)
        ]
        k_fd = frame.T @ np.column_stack(dn)
        np.testing.assert_allclose(e.curvature(q), k_fd, atol=1e-6 * np.abs(k_fd).max())
        np.testing.assert_allclose(e.curvature(q), e.curvature(q).T, atol=1e-12)


def test_ellipsoid_samples_are_uniform_by_area():
    """Share of samples with |z| < c/2 on a prolate spheroid against the zone area by
    quadrature of the surface of revolution dA = 2 pi rho sqrt(1 + rho'^2) dz."""
    a, c = 0.1, 0.3
    e = Ellipsoid([a, a, c])

    def band(z):
        rho = a * np.sqrt(1 - (z / c) ** 2)
        drho = -a * z / (c**2 * np.sqrt(1 - (z / c) ** 2))
        return 2 * np.pi * rho * np.sqrt(1 + drho**2)

    share = quad(band, 0, c / 2)[0] / quad(band, 0, c)[0]
    samples = e.sample_surface(20000, 9)
    assert np.abs(e.signed_distance(samples)).max() < 1e-12
    measured = np.mean(np.abs(samples[:, 2]) < c / 2)
    assert abs(measured - share) < 4 * np.sqrt(share * (1 - share) / 20000)
    # scaling uniform sphere points (no rejection) would give |u_z| < 1/2, a share of 1/2:
    assert abs(0.5 - share) > 0.05  # so the test can tell the difference


def test_sample_count_is_validated():
    with pytest.raises(GraspInputError, match="n must"):
        Box(1.0).sample_surface(-1)
    assert Sphere(1.0).sample_surface(0, 0).shape == (0, 3)


@pytest.mark.parametrize(
    "shape",
    [Box(1.0), ConvexPolyhedron.hexagonal_prism(), Sphere(1.0), Ellipsoid([1.0, 2.0, 3.0])],
    ids=repr,
)
def test_empty_batches_keep_their_shape(shape):
    empty = np.zeros((0, 3))
    assert shape.project(empty).shape == (0, 3)
    assert shape.signed_distance(empty).shape == (0,)
    assert shape.normal(empty).shape == (0, 3)
    assert shape.curvature(empty).shape == (0, 2, 2)
    assert [a.shape for a in shape.surface_frame(empty)] == [(0, 3)] * 4


@pytest.mark.parametrize("p_z", [0.0, 1.53e-15, 1e-13, 1e-10])
def test_ellipsoid_projection_a_hair_off_the_smallest_axis_plane(p_z):
    """Regression (found by hypothesis): an interior point whose component along the smallest
    axis is ~1e-15 puts Newton's root near 1e-16, and a tolerance on the scale a_min^2 stopped
    it early. By hand: p = (0, 0.125, ~0) in radii (0.3, 0.2, 0.1) has its closest points at
    y = a_y^2 p_y / (a_y^2 - a_z^2) = 0.04 * 0.125 / 0.03 = 1/6, z = 0.1 sqrt(1 - (y/0.2)^2)."""
    q = Ellipsoid((0.3, 0.2, 0.1)).project([0.0, 0.125, p_z])
    y = 0.04 * 0.125 / 0.03
    np.testing.assert_allclose(q, [0.0, y, 0.1 * np.sqrt(1.0 - (y / 0.2) ** 2)], atol=1e-9)
