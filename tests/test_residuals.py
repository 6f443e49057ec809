"""Tests for drake_grasp.mechanics.residuals: hand values, eq. (6.3), finite-difference
Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.box import Box
from drake_grasp.geometry.ellipsoid import Ellipsoid, Sphere
from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.mechanics.residuals import (
    force_residual,
    force_residual_jacobian,
    force_residual_vector,
    moment_residual,
    moment_residual_jacobian,
    moment_residual_vector,
)

SQ = 1.0 / np.sqrt(2.0)
FAST = settings(max_examples=15, deadline=None)


def _finite_difference(shape, positions, residual, h=1e-6, face_hint=None):
    """d residual / d u by central differences along each contact's (t1, t2), with the
    displaced points projected back onto the surface (the retraction of the controllers)."""
    q, _, t1, t2 = shape.surface_frame(positions, face_hint)
    columns = []
    for i in range(len(q)):
        for t in (t1[i], t2[i]):
            values = []
            for sign in (1.0, -1.0):
                moved = q.copy()
                moved[i] = shape.project(q[i] + sign * h * t)
                values.append(residual(moved, shape.normal(moved, face_hint)))
            columns.append((values[0] - values[1]) / (2 * h))
    return np.column_stack(columns)


def _force(p, n):
    return force_residual_vector(n)


def test_antipodal_cube_is_in_equilibrium():
    box = Box(0.05)
    p = np.array([[0.025, 0.01, -0.005], [-0.025, 0.01, -0.005]])
    n = box.normal(p)
    np.testing.assert_array_equal(force_residual_vector(n), 0.0)
    np.testing.assert_array_equal(moment_residual_vector(p, n), 0.0)
    assert force_residual(n) == 0.0 and moment_residual(p, n) == 0.0
    # flat faces: exact J_f vanishes; at f = 0 exact and approximate J_tau coincide
    np.testing.assert_array_equal(force_residual_jacobian(box, p), np.zeros((3, 4)))
    np.testing.assert_allclose(
        moment_residual_jacobian(box, p), moment_residual_jacobian(box, p, exact=False)
    )


def test_adjacent_faces_hand_values():
    """Unit cube, contacts on +x and +y: f = (1, 1, 0); centroid c = (0.25, 0.25, 0.1),
    r1 = (0.25, -0.25, -0.1), r1 x e_x = (0, -0.1, 0.25); r2 = -r1, r2 x e_y = (-0.1, 0, -0.25)."""
    p = np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.2]])
    n = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(force_residual_vector(n), [1.0, 1.0, 0.0])
    assert force_residual(n) == pytest.approx(1.0)
    np.testing.assert_allclose(moment_residual_vector(p, n), [-0.1, -0.1, 0.0], atol=1e-15)
    assert moment_residual(p, n) == pytest.approx(0.01)
    # approximate J_tau per contact is [-t2, t1] (3.26); on +x: t1 = e_y, t2 = e_z
    box = Box(1.0)
    approx = moment_residual_jacobian(box, p, exact=False)
    np.testing.assert_allclose(approx[:, :2], [[0, 0], [0, 1], [-1, 0]])
    # exact adds the centroid motion -(1/2) t x f: for t = e_y, -(1/2) e_y x (1,1,0) = (0,0,0.5)
    exact = moment_residual_jacobian(box, p)
    np.testing.assert_allclose(exact[:, 0] - approx[:, 0], [0.0, 0.0, 0.5])


def test_moment_is_the_sum_about_the_origin_minus_the_centroid_term():
    rng = np.random.default_rng(4)
    p = rng.normal(size=(5, 3))
    n = rng.normal(size=(5, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    c = p.mean(axis=0)
    expected = np.cross(p, n).sum(axis=0) - np.cross(c, n.sum(axis=0))
    np.testing.assert_allclose(moment_residual_vector(p, n), expected, atol=1e-14)


def _thesis_start_points(prism):
    """Contact 1 at the centre of the bottom-right face, contact 2 at the centre of the
    middle-left face, both at y = 0 (example 6.1.1)."""
    centres = {}
    for face in prism.faces:
        key = tuple(np.round(face.normal, 9))
        centres[key] = face.centroid
    bottom_right = centres[tuple(np.round([SQ, 0.0, -SQ], 9))]
    middle_left = centres[(-1.0, 0.0, 0.0)]
    return np.array([bottom_right, middle_left])


def test_thesis_equation_6_3():
    prism = ConvexPolyhedron.hexagonal_prism(circumradius=0.05, height=0.1)
    p = _thesis_start_points(prism)
    n = prism.normal(p)
    np.testing.assert_allclose(n, [[SQ, 0.0, -SQ], [-1.0, 0.0, 0.0]], atol=1e-15)
    f = force_residual_vector(n)
    np.testing.assert_allclose(f, SQ * np.array([1.0 - np.sqrt(2.0), 0.0, -1.0]), atol=1e-15)
    assert force_residual(n) == pytest.approx(0.5 * (2.0 - np.sqrt(2.0)))  # 0.5 |f|^2
    # with the real (zero) curvature of flat faces, J_f = 0
    np.testing.assert_array_equal(force_residual_jacobian(prism, p), np.zeros((3, 4)))
    # the thesis' unit-curvature Jacobian J^_f: its rows for contact 2, (0, 1, 0) and
    # (0, 0, -1), span contact 2's tangent plane
    j_hat = force_residual_jacobian(prism, p, curvature="unit")
    projector = j_hat[:, 2:] @ j_hat[:, 2:].T
    thesis_rows_2 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(projector @ thesis_rows_2.T, thesis_rows_2.T, atol=1e-15)
    # contact 1: the thesis prints (0.7071, 0, -0.7071) for grad_theta r_1, which is n_1 itself
    # (not a tangent: a typo); (3.10) at phi = pi, theta = 3 pi / 4 gives (-0.7071, 0, -0.7071)
    phi, theta = np.pi, 3 * np.pi / 4
    grad_theta = np.array(
        [-np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)]
    )
    np.testing.assert_allclose(grad_theta, [-SQ, 0.0, -SQ], atol=1e-15)
    projector_1 = j_hat[:, :2] @ j_hat[:, :2].T
    np.testing.assert_allclose(projector_1 @ grad_theta, grad_theta, atol=1e-15)
    np.testing.assert_allclose(projector_1 @ n[0], 0.0, atol=1e-15)
    # descent direction -T T^T f of (3.19) in 3-D: contact 1 towards the right face (+x, +z),
    # contact 2 upwards, as Fig. 6.2 describes
    gradient = j_hat.T @ f
    np.testing.assert_allclose(-j_hat[:, :2] @ gradient[:2], [0.5, 0.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(-j_hat[:, 2:] @ gradient[2:], [0.0, 0.0, SQ], atol=1e-15)
    # "once contact P1 switches to the next surface, the force residual will become zero"
    right = prism.normal([prism.vertices[:, 0].max(), 0.0, 0.0])
    np.testing.assert_allclose(force_residual_vector([right, n[1]]), 0.0, atol=1e-15)


@pytest.mark.slow
@FAST
@given(st.integers(0, 2**31 - 1), st.integers(2, 4))
def test_jacobians_match_finite_differences_on_curved_shapes(seed, count):
    rng = np.random.default_rng(seed)
    for shape in (Sphere(0.07), Ellipsoid([0.3, 0.2, 0.1])):
        p = shape.sample_surface(count, rng)
        np.testing.assert_allclose(
            force_residual_jacobian(shape, p), _finite_difference(shape, p, _force), atol=2e-7
        )
        scale = shape.characteristic_length
        np.testing.assert_allclose(
            moment_residual_jacobian(shape, p),
            _finite_difference(shape, p, moment_residual_vector),
            atol=2e-7 * scale,
        )


def test_curvature_matters_on_the_ellipsoid():
    e = Ellipsoid([0.3, 0.2, 0.1])
    p = e.sample_surface(3, 8)
    fd = _finite_difference(e, p, moment_residual_vector)
    exact_error = np.abs(moment_residual_jacobian(e, p) - fd).max()
    approx_error = np.abs(moment_residual_jacobian(e, p, exact=False) - fd).max()
    assert exact_error < 1e-7 and approx_error > 0.1
    fd_f = _finite_difference(e, p, _force)
    assert np.abs(force_residual_jacobian(e, p) - fd_f).max() < 1e-6
    # J^_f (K = I) is not the force Jacobian off the unit sphere
    assert np.abs(force_residual_jacobian(e, p, curvature="unit") - fd_f).max() > 0.1


def test_sphere_force_jacobian_is_tangents_over_radius():
    sphere = Sphere(0.25)
    p = sphere.sample_surface(3, 1)
    t1, t2 = sphere.tangent_frame(p)
    expected = np.column_stack([t1[0], t2[0], t1[1], t2[1], t1[2], t2[2]]) / 0.25
    np.testing.assert_allclose(force_residual_jacobian(sphere, p), expected, atol=1e-14)
    np.testing.assert_allclose(
        force_residual_jacobian(sphere, p, curvature="unit"), expected * 0.25, atol=1e-15
    )


def test_box_jacobians_across_adjacent_faces():
    """Flat faces, f != 0: J_f = 0, the exact J_tau (with the centroid term) matches finite
    differences, the approximation (3.27) does not."""
    box = Box([0.04, 0.06, 0.05])
    p = np.array([[0.02, 0.01, 0.005], [0.002, 0.03, -0.01], [-0.005, -0.01, 0.025]])
    fd_f = _finite_difference(box, p, _force)
    np.testing.assert_array_equal(fd_f, 0.0)
    np.testing.assert_array_equal(force_residual_jacobian(box, p), 0.0)
    fd = _finite_difference(box, p, moment_residual_vector)
    np.testing.assert_allclose(moment_residual_jacobian(box, p), fd, atol=1e-9)
    assert np.abs(moment_residual_jacobian(box, p, exact=False) - fd).max() > 0.1


def test_face_hint_selects_the_frame_on_an_edge():
    box = Box(1.0)
    p = np.array([[0.5, 0.5, 0.0], [-0.5, 0.0, 0.1]])
    j0 = moment_residual_jacobian(box, p, exact=False)
    j2 = moment_residual_jacobian(box, p, exact=False, face_hint=[2, 1])
    np.testing.assert_allclose(j0[:, :2], [[0, 0], [0, 1], [-1, 0]])  # +x face frame
    np.testing.assert_allclose(j2[:, :2], [[-1, 0], [0, 0], [0, 1]])  # +y: t1 = e_z, t2 = e_x


def test_off_surface_positions_are_projected():
    sphere = Sphere(1.0)
    p = np.array([[2.0, 0.0, 0.0], [0.0, -0.5, 0.0]])
    np.testing.assert_allclose(
        moment_residual_jacobian(sphere, p), moment_residual_jacobian(sphere, sphere.project(p))
    )


def test_bad_input():
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    with pytest.raises(GraspInputError, match="at least 2"):
        force_residual_vector(n[:1])
    with pytest.raises(GraspInputError, match="unit"):
        force_residual([[2.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    with pytest.raises(GraspInputError, match="finite"):
        force_residual([[np.nan, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    with pytest.raises(GraspInputError, match="same shape"):
        moment_residual(np.zeros((3, 3)), n)
    with pytest.raises(GraspInputError, match="shape"):
        moment_residual_vector(np.zeros((2, 2)), n)
    with pytest.raises(GraspInputError, match="Shape"):
        force_residual_jacobian("cube", np.zeros((2, 3)))
    with pytest.raises(GraspInputError, match="curvature"):
        force_residual_jacobian(Box(1.0), np.zeros((2, 3)), curvature="approximate")
    with pytest.raises(GraspInputError, match="exact"):
        moment_residual_jacobian(Box(1.0), np.zeros((2, 3)), exact="yes")
    with pytest.raises(GraspInputError, match="at least 2"):
        moment_residual_jacobian(Box(1.0), np.zeros((1, 3)))
