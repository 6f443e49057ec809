"""Tests of the contact-position controllers (thesis ch. 3, 6.1; issue 3 section 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.box import Box
from drake_grasp.geometry.ellipsoid import Ellipsoid, Sphere
from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.geometry.shapes import Shape
from drake_grasp.mechanics.residuals import (
    force_residual,
    force_residual_jacobian,
    moment_residual,
    moment_residual_jacobian,
)
from drake_grasp.position.controllers import (
    ContactPositionController,
    optimize_contact_positions,
    optimize_contact_positions_batch,
)
from drake_grasp.position.spherical import (
    choose_v,
    rotation,
    sphere_angles,
    sphere_gradients,
    sphere_point,
)

TOL = 1e-12
CUBE = 0.05
H = CUBE / 2


def _hexagon_contacts():
    """Example 1 of 6.1.1: P1 on the bottom-right face, P2 on the middle-left face, same y."""
    radius, a = 0.05, math.pi / 4
    s = radius * math.sin(a) / (0.5 + math.cos(a))
    c = s / (2 * math.sin(a))
    return np.array([[s / 2, 0.0, (-c - radius) / 2], [-s, 0.0, 0.0]]), s


def _assert_ufe(shape, solution, tol=TOL):
    """Check UFE with the residuals module (an independent evaluation of the result)."""
    active = list(solution.active) if solution.active else list(range(len(solution.positions)))
    p = solution.positions[active]
    assert np.allclose(shape.project(p), p, atol=1e-12)
    n = shape.normal(p)
    assert force_residual(n) <= tol
    assert moment_residual(p, n) / shape.characteristic_length**2 <= tol
    assert solution.converged


# ------------------------------------------------------------------------------------------
# thesis 6.1.1, hexagonal prism
def test_hexagon_example_force_residual_and_jacobian_at_start():
    prism = ConvexPolyhedron.hexagonal_prism()
    p, _ = _hexagon_contacts()
    n = prism.normal(p)
    r2 = math.sqrt(0.5)
    assert np.allclose(n, [[r2, 0, -r2], [-1, 0, 0]])
    f = n.sum(axis=0)
    # (6.3): f = (1/sqrt2) [1 - sqrt2, 0, -1]
    assert np.allclose(f, r2 * np.array([1 - math.sqrt(2), 0, -1]))
    assert force_residual(n) == pytest.approx(0.5 * (2 - math.sqrt(2)))
    # (6.3) J_f rows grad_phi r1, grad_theta r1, grad_phi r2, grad_theta r2 in (3.10)
    phi, theta = sphere_angles(n)
    e_phi, e_theta = sphere_gradients(phi, theta)
    assert np.allclose(e_phi[0], [0, -1, 0])
    assert np.allclose(e_phi[1], [0, 1, 0])
    assert np.allclose(e_theta[1], [0, 0, -1])
    # The thesis prints grad_theta r1 = (0.7071, 0, -0.7071), which is n1 itself (not a
    # tangent); (3.10) at phi = pi, theta = 3 pi / 4 gives (-0.7071, 0, -0.7071).
    assert np.allclose(e_theta[0], [-r2, 0, -r2])
    assert abs(e_theta[0] @ n[0]) < 1e-15
    # the pole-free unit-curvature Jacobian J^_f spans the same tangent planes
    jac = force_residual_jacobian(prism, p, curvature="unit")
    for i in range(2):
        block = jac[:, 2 * i : 2 * i + 2]
        assert np.allclose(block.T @ n[i], 0.0)
        sphere_block = np.stack([e_phi[i], e_theta[i]], axis=1)
        # same plane: projecting one basis onto the other loses nothing
        assert np.allclose(block @ (block.T @ sphere_block), sphere_block)


@pytest.mark.parametrize("parametrization", ["pole_free", "spherical"])
def test_hexagon_example_force_control_converges_p1_switches_face(parametrization):
    prism = ConvexPolyhedron.hexagonal_prism()
    p, s = _hexagon_contacts()
    sol = optimize_contact_positions(prism, p, controller="force", parametrization=parametrization)
    assert sol.converged and sol.force_residual == 0.0
    # "once contact P1 switches to the next surface, the force residual becomes zero"
    assert np.allclose(sol.normals, [[1, 0, 0], [-1, 0, 0]])
    assert sol.positions[0, 0] == pytest.approx(s)
    assert sol.positions[1, 0] == pytest.approx(-s)
    assert np.allclose(sol.positions[:, 1], 0.0, atol=1e-12)  # the motion stays in x-z


@pytest.mark.parametrize("parametrization", ["pole_free", "spherical"])
def test_hexagon_example_switching_reaches_ufe(parametrization):
    prism = ConvexPolyhedron.hexagonal_prism()
    p, _ = _hexagon_contacts()
    sol = optimize_contact_positions(prism, p, parametrization=parametrization)
    _assert_ufe(prism, sol)
    # UFE on the two vertical faces: the contacts face each other (same z)
    assert sol.positions[0, 2] == pytest.approx(sol.positions[1, 2], abs=1e-7)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_hexagonal_prism_grasps_on_different_faces_reach_ufe(seed):
    prism = ConvexPolyhedron.hexagonal_prism()
    rng = np.random.default_rng(seed)
    while True:
        start = prism.sample_surface(2, rng)
        if prism.face_index(start[0]) != prism.face_index(start[1]):
            break
    sol = optimize_contact_positions(prism, start)
    _assert_ufe(prism, sol)
    assert np.allclose(sol.normals[0], -sol.normals[1])


def test_hexagon_example_2_rule_6_5_reduces_moment_residual():
    """Example 2: lower-left face and the back face; rule (6.5) decreases eps_tau each step."""
    prism = ConvexPolyhedron.hexagonal_prism()
    p0, s = _hexagon_contacts()
    lower_left = np.array([-s / 2, 0.01, p0[0, 2]])
    back = np.array([0.0, 0.05, 0.0])
    sol = optimize_contact_positions(
        prism,
        [lower_left, back],
        controller="moment",
        parametrization="spherical",
        max_iterations=5,
    )
    tau = sol.history["moment_residual"].to_numpy()
    assert np.all(np.diff(tau) < 0.0)


# ------------------------------------------------------------------------------------------
# cube
def test_cube_adjacent_faces_cross_the_edge_and_converge():
    box = Box(CUBE)
    start = np.array([[H, 0.004, 0.003], [0.002, H, -0.005]])
    sol = optimize_contact_positions(box, start)
    _assert_ufe(box, sol)
    faces = box.face_index(sol.positions)
    assert faces[1] == box.face_index(start[1])  # contact 2 stays on +y
    assert np.allclose(sol.normals[0], [0, -1, 0])  # contact 1 crossed two edges to -y
    assert np.allclose(sol.positions[0, [0, 2]], sol.positions[1, [0, 2]], atol=1e-12)
    assert (sol.history["phase"] == "force").any() and (sol.history["phase"] == "moment").any()


@pytest.mark.parametrize("parametrization", ["pole_free", "spherical"])
def test_opposite_faces_final_grasp_is_the_midpoint_for_both_parametrizations(parametrization):
    """Both versions apply here; by symmetry each contact moves half the offset (hand-derived:
    on opposite faces tau = (p1 - p2) x n1 and both gradients are equal and opposite)."""
    box = Box(CUBE)
    start = np.array([[H, 0.004, 0.003], [-H, -0.01, -0.005]])
    sol = optimize_contact_positions(box, start, parametrization=parametrization)
    _assert_ufe(box, sol)
    expected_yz = start[:, 1:].mean(axis=0)
    assert np.allclose(sol.positions[:, 1:], expected_yz, atol=2e-6 * CUBE)
    assert np.allclose(sol.positions[:, 0], [H, -H])


def test_opposite_faces_pole_free_moment_step_is_exact_at_half():
    """On opposite flat faces the moment residual is quadratic and lambda = 1/2 is exact."""
    box = Box(CUBE)
    start = np.array([[H, 0.004, 0.003], [-H, -0.01, -0.005]])
    ctrl = ContactPositionController(box)
    step = ctrl.step(start, 0.5)
    assert step.phase == "moment" and step.step_size == 0.5
    assert step.converged and step.moment_residual < 1e-30


def test_pole_faces_spherical_version_uses_the_270_degree_rotation():
    box = Box(CUBE)
    start = np.array([[0.004, 0.003, H], [-0.01, -0.005, -H]])  # both normals +-z: poles
    sol = optimize_contact_positions(box, start, parametrization="spherical")
    _assert_ufe(box, sol)
    assert np.allclose(sol.positions[:, :2], start[:, :2].mean(axis=0), atol=2e-6 * CUBE)


def test_edge_alternation_detected_and_resolved():
    """Fig. 3.1: equal distances to the edges, so both contacts hop together; section 3.5's
    remedy moves one finger while the other waits."""
    box = Box(CUBE)
    start = np.array([[H, 0.0, 0.003], [0.0, H, 0.003]])
    sol = optimize_contact_positions(box, start)
    assert sol.history["alternation"].any()
    _assert_ufe(box, sol)
    # without the remedy, moving both contacts by the accepted step would only swap faces
    ctrl = ContactPositionController(box)
    lam = ctrl.initial_step_size()
    step = ctrl.step(start, lam)
    step = ctrl.step(step.positions, step.next_step_size)
    assert step.alternation
    moved = np.linalg.norm(step.positions - ctrl.step(start, lam).positions, axis=1) > 0
    assert moved.sum() == 1


def test_edge_alternation_spherical_version_shrinks_the_step():
    box = Box(CUBE)
    start = np.array([[H, 0.0, 0.003], [0.0, H, 0.003]])
    sol = optimize_contact_positions(box, start, parametrization="spherical")
    history = sol.history
    assert history["alternation"].any()
    force_steps = history.loc[history["phase"] == "force", "step"]
    assert force_steps.min() < 0.25  # gamma_f was reduced (3.5)
    _assert_ufe(box, sol)


@settings(max_examples=15, deadline=None)
@given(
    st.integers(0, 2),
    st.sampled_from([-1.0, 1.0]),
    st.integers(1, 2),
    st.sampled_from([-1.0, 1.0]),
    st.lists(st.floats(-0.95, 0.95), min_size=6, max_size=6),
    st.booleans(),
)
def test_residuals_decrease_in_each_descent_phase(axis, sign, shift, sign2, offsets, adjacent):
    box = Box(CUBE)
    p1 = np.array(offsets[:3]) * H
    p1[axis] = sign * H
    p2 = np.array(offsets[3:]) * H
    axis2 = (axis + shift) % 3 if adjacent else axis
    p2[axis2] = (sign2 if adjacent else -sign) * H
    sol = optimize_contact_positions(box, [p1, p2])
    _assert_ufe(box, sol)
    h = sol.history
    eps_f = h["force_residual"].to_numpy()
    merit = eps_f + h["scaled_moment_residual"].to_numpy()
    for k in range(1, len(h)):
        if h["phase"].iloc[k] == "force":
            assert eps_f[k] <= eps_f[k - 1]
        elif h["phase"].iloc[k] == "moment":
            assert merit[k] < merit[k - 1]


@pytest.mark.slow
def test_three_fingers_on_a_cube_suggest_a_lift_and_lift_auto_converges():
    """6.1.2: three axis normals can never sum to zero, two can."""
    box = Box(CUBE)
    start = np.array([[H, 0.004, 0.003], [-H, -0.006, 0.001], [0.002, H, -0.004]])
    sol = optimize_contact_positions(box, start)
    assert sol.stalled and not sol.converged
    assert sol.force_residual == pytest.approx(0.5)  # the minimum over axis-normal triples
    assert sol.lift_suggestion in (0, 1, 2)
    lifted = optimize_contact_positions(box, start, lift="auto")
    assert lifted.lifted == (lifted.lift_suggestion,)
    assert len(lifted.active) == 2
    _assert_ufe(box, lifted)
    assert np.allclose(lifted.positions[lifted.lifted[0]], sol.positions[lifted.lifted[0]])


@pytest.mark.parametrize("parametrization", ["pole_free", "spherical"])
@pytest.mark.parametrize("size", [0.01, 1.0])
def test_object_size_1cm_and_1m_converge_identically(size, parametrization):
    reference = optimize_contact_positions(
        Box(CUBE),
        np.array([[H, 0.004, 0.003], [0.002, H, -0.005]]),
        parametrization=parametrization,
    )
    scale = size / CUBE
    box = Box(size)
    start = np.array([[H, 0.004, 0.003], [0.002, H, -0.005]]) * scale
    sol = optimize_contact_positions(box, start, parametrization=parametrization)
    _assert_ufe(box, sol)
    assert sol.iterations == reference.iterations
    assert np.allclose(sol.positions, reference.positions * scale, atol=1e-9 * size)


# ------------------------------------------------------------------------------------------
# smooth shapes
@pytest.mark.parametrize("controller", ["switching", "null_space"])
def test_three_contacts_on_a_sphere(controller):
    sphere = Sphere(0.04)
    rng = np.random.default_rng(3)
    start = sphere.sample_surface(3, rng)
    sol = optimize_contact_positions(sphere, start, controller=controller)
    _assert_ufe(sphere, sol)
    # on a sphere tau = -c x f, so UFE is exactly three normals summing to zero: coplanar
    # with the centre, pairwise at 120 degrees
    n = sol.normals
    assert abs(np.linalg.det(n)) < 1e-5
    cosines = [n[0] @ n[1], n[1] @ n[2], n[0] @ n[2]]
    assert np.allclose(cosines, -0.5, atol=1e-5)


def test_ellipsoid_moment_gradient_needs_the_curvature_term():
    """The exact gradient (3.25 with r x dn kept) predicts the finite-difference slope of
    eps_tau on an ellipsoid; the thesis' J^_tau (3.27) does not."""
    shape = Ellipsoid([0.03, 0.05, 0.08])
    p = shape.project(np.array([[0.02, 0.02, 0.04], [-0.02, -0.02, -0.04]]))
    n = shape.normal(p)
    t1, t2 = shape.tangent_frame(p)
    ctrl = ContactPositionController(shape, moment_jacobian="exact")
    state = ctrl.evaluate_batch(p[None])
    frames = ctrl._frames(state)
    g_exact = ctrl._moment_gradient(state, *frames, exact=True)[0]
    g_approx = ctrl._moment_gradient(state, *frames, exact=False)[0]
    # agrees with residuals.moment_residual_jacobian (independent loop implementation)
    tau = np.cross(p - p.mean(axis=0), n).sum(axis=0)
    for exact, g in ((True, g_exact), (False, g_approx)):
        jac = moment_residual_jacobian(shape, p, exact=exact)
        coords = jac.T @ tau
        mine = np.concatenate([[t1[i] @ g[i], t2[i] @ g[i]] for i in range(2)])
        assert np.allclose(coords, mine, rtol=1e-10, atol=1e-18)
    # central finite differences of eps_tau along each tangent direction, after retraction
    step = 1e-6
    fd = []
    for i in range(2):
        for t in (t1[i], t2[i]):
            d = np.zeros((2, 3))
            d[i] = t
            q_plus, q_minus = shape.project(p + step * d), shape.project(p - step * d)
            fd.append(
                (
                    moment_residual(q_plus, shape.normal(q_plus))
                    - moment_residual(q_minus, shape.normal(q_minus))
                )
                / (2 * step)
            )
    fd = np.array(fd)
    exact_coords = np.concatenate([[t1[i] @ g_exact[i], t2[i] @ g_exact[i]] for i in range(2)])
    approx_coords = np.concatenate([[t1[i] @ g_approx[i], t2[i] @ g_approx[i]] for i in range(2)])
    scale = np.abs(fd).max()
    assert np.allclose(exact_coords, fd, atol=1e-6 * scale)
    assert np.abs(approx_coords - fd).max() > 0.05 * scale


@pytest.mark.parametrize("controller", ["switching", "null_space"])
def test_two_contacts_on_an_ellipsoid_end_on_a_principal_axis(controller):
    """Antipodal normals make tau = 2 p x n (p2 = -p1), zero only on a principal axis."""
    radii = np.array([0.03, 0.05, 0.08])
    shape = Ellipsoid(radii)
    start = shape.project(np.array([[0.02, 0.02, 0.04], [-0.01, -0.03, -0.03]]))
    sol = optimize_contact_positions(shape, start, controller=controller)
    _assert_ufe(shape, sol)
    p = sol.positions
    assert np.allclose(p[0], -p[1], atol=1e-8)
    axis = int(np.argmax(np.abs(p[0])))
    assert abs(p[0, axis]) == pytest.approx(radii[axis], rel=1e-9)
    assert np.allclose(np.delete(p[0], axis), 0.0, atol=1e-6 * radii.max())


@pytest.mark.slow
def test_three_contacts_on_an_ellipsoid_null_space_gauss_newton_vs_gradient():
    """The null-space controller reaches UFE with three contacts on an ellipsoid; its
    Gauss-Newton steps on curved patches need far fewer iterations than the gradient steps."""
    shape = Ellipsoid([0.03, 0.05, 0.08])
    start = shape.sample_surface(3, np.random.default_rng(11))
    fast = optimize_contact_positions(shape, start, controller="null_space")
    _assert_ufe(shape, fast)
    slow = optimize_contact_positions(
        shape, start, controller="null_space", force_step="gradient", max_iterations=60
    )
    assert fast.iterations < 40
    assert slow.iterations > 2 * fast.iterations
    # the switching controller's moment phase takes the same null-space Gauss-Newton step
    _assert_ufe(shape, optimize_contact_positions(shape, start, controller="switching"))


# ------------------------------------------------------------------------------------------
# step API, batch, input handling
def test_step_api_reproduces_optimize_contact_positions():
    box = Box(CUBE)
    start = np.array([[H, 0.004, 0.003], [0.002, H, -0.005]])
    sol = optimize_contact_positions(box, start)
    ctrl = ContactPositionController(box)
    positions, lam = start, ctrl.initial_step_size(start)
    eps = []
    for _ in range(sol.iterations):
        step = ctrl.step(positions, lam)
        positions, lam = step.positions, step.next_step_size
        eps.append(step.force_residual)
    assert step.converged
    assert np.array_equal(positions, sol.positions)
    assert eps == sol.history["force_residual"].iloc[1:].tolist()
    again = ctrl.step(positions, lam)
    assert again.phase == "converged" and np.array_equal(again.positions, positions)


def test_batch_matches_single_runs():
    box = Box(CUBE)
    rng = np.random.default_rng(5)
    starts = box.sample_surface(12, rng).reshape(6, 2, 3)
    batch = optimize_contact_positions_batch(box, starts)
    for k in range(6):
        single = optimize_contact_positions(box, starts[k])
        assert batch.converged[k] == single.converged
        assert batch.iterations[k] == single.iterations
        assert np.allclose(batch.positions[k], single.positions, atol=1e-15)


def test_start_points_off_the_surface_are_projected_first():
    box = Box(CUBE)
    start = np.array([[H + 0.01, 0.004, 0.003], [-0.8 * H, -0.01, -0.005]])  # outside, inside
    sol = optimize_contact_positions(box, start)
    assert np.allclose(sol.history["force_residual"].iloc[0], 0.0)  # +x and -x after projection
    _assert_ufe(box, sol)
    assert np.allclose(box.signed_distance(sol.positions), 0.0, atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"positions": [[np.nan, 0, 0], [0, 0, 1]]}, "finite"),
        ({"positions": [[H, 0, 0]]}, "at least 2"),
        ({"positions": [1.0, 2.0, 3.0]}, "shape"),
        ({"controller": "pid"}, "controller"),
        ({"parametrization": "cylindrical"}, "parametrization"),
        ({"lift": "manual"}, "lift"),
        ({"tol": -1.0}, "tol"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"controller": "null_space", "parametrization": "spherical"}, "null_space"),
    ],
)
def test_bad_input_raises_grasp_input_error(kwargs, match):
    args = {"positions": [[H, 0, 0], [-H, 0.001, 0]], **kwargs}
    with pytest.raises(GraspInputError, match=match):
        optimize_contact_positions(Box(CUBE), **args)


def test_step_rejects_bad_step_size_and_shape():
    ctrl = ContactPositionController(Box(CUBE))
    with pytest.raises(GraspInputError, match="step_size"):
        ctrl.step([[H, 0, 0], [-H, 0, 0]], 0.0)
    with pytest.raises(GraspInputError, match="shape"):
        ContactPositionController("not a shape")


# ------------------------------------------------------------------------------------------
# sphere coordinates (3.9)-(3.11), (3.31), (6.4)-(6.5)
@settings(max_examples=25, deadline=None)
@given(st.floats(0.01, 2 * math.pi - 0.01), st.floats(0.01, math.pi - 0.01))
def test_sphere_coordinates_round_trip_and_right_hand_frame(phi, theta):
    r = sphere_point(phi, theta)
    assert np.linalg.norm(r) == pytest.approx(1.0)
    phi2, theta2 = sphere_angles(r)
    assert phi2 == pytest.approx(phi) and theta2 == pytest.approx(theta)
    e_phi, e_theta = sphere_gradients(phi, theta)
    assert np.allclose(np.cross(e_phi, e_theta), r)  # (3.5) with u = phi, v = theta
    eps = 1e-7
    numeric = (sphere_point(phi, theta + eps) - sphere_point(phi, theta - eps)) / (2 * eps)
    assert np.allclose(numeric, e_theta, atol=1e-6)


def test_rotation_3_31_and_the_270_degree_pole_rotations():
    rot = rotation(1.5 * math.pi, [0, 1, 0])
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.linalg.det(rot) == pytest.approx(1.0)
    assert np.allclose(rot @ [0, 0, 1], [-1, 0, 0])  # both-poles case: +z -> -x
    assert np.allclose(rotation(1.5 * math.pi, [1, 0, 0]) @ [0, 0, 1], [0, 1, 0])


def test_parameter_choice_on_cube_opposite_faces_is_right_handed():
    normals = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    e_phi, e_theta = sphere_gradients(*sphere_angles(normals))
    assert choose_v(e_phi, e_theta) == "theta"  # (3.20) holds with v = theta: e_theta equal
    # rule (6.4)-(6.5) on the hexagon example: a = |e_phi1.e_phi2| - |e_theta1.e_theta2| = 1 - 0
    p, _ = _hexagon_contacts()
    n = ConvexPolyhedron.hexagonal_prism().normal(p)
    e_phi, e_theta = sphere_gradients(*sphere_angles(n))
    assert choose_v(e_phi, e_theta) == "phi"
    # v = phi makes (e_theta, e_phi, n) left-handed: (3.26) changes sign (module docstring)
    assert np.allclose(np.cross(e_theta[0], e_phi[0]), -n[0])


# ------------------------------------------------------------------------------------------
# escapes from stationary points that are not UFE (issue 12 item 4)
def test_same_face_start_escapes_to_the_opposite_face_by_hand():
    cube = Box(CUBE)
    start = np.array([[0.01, 0.005, H], [-0.008, -0.003, H]])
    # eps_f = 0.5 |2 e_z|^2 = 2 and no tangential direction lowers it: without escapes it stalls
    stuck = optimize_contact_positions(cube, start, max_escapes=0)
    assert stuck.stalled and not stuck.converged and stuck.force_residual == 2.0
    assert stuck.escapes == [] and not stuck.history["escape"].any()
    sol = optimize_contact_positions(cube, start)
    _assert_ufe(cube, sol)
    # "opposite": contact 0 restarts where the ray from contact 1 along -n_1 = -e_z leaves the
    # cube, (-0.008, -0.003, -H): the two contacts face each other, f = 0 and tau = 0 at once
    assert sol.escapes == [(1, 0, "opposite")]
    assert np.allclose(sol.positions, [[-0.008, -0.003, -H], [-0.008, -0.003, H]], atol=1e-15)
    assert sol.iterations == 1
    row = sol.history.iloc[1]
    assert row["escape"] and row["escape_contact"] == 0 and row["escape_kind"] == "opposite"
    assert not row["accepted"]  # no controller step was acceptable: the escape replaced it
    assert row["force_residual"] == 0.0


def test_same_face_escape_in_the_step_api_and_options():
    cube = Box(CUBE)
    start = np.array([[0.01, 0.005, H], [-0.008, -0.003, H]])
    ctrl = ContactPositionController(cube)
    step = ctrl.step(start, ctrl.initial_step_size())
    assert step.escape and step.escape_kind == "opposite" and step.escape_contact == 0
    assert step.converged and step.next_step_size == ctrl.initial_step_size()
    off = ContactPositionController(cube, escape=False).step(start, 0.25)
    assert not off.escape and not off.accepted and off.force_residual == 2.0
    # the thesis' spherical version is reproduced as printed: no escape unless asked for
    assert not ContactPositionController(cube, parametrization="spherical").escape
    with pytest.raises(GraspInputError, match="max_escapes"):
        optimize_contact_positions(cube, start, max_escapes=-1)
    with pytest.raises(GraspInputError, match="escape"):
        ContactPositionController(cube, escape="yes")


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_same_face_starts_reach_ufe_on_cube_and_prism_side_faces(seed):
    rng = np.random.default_rng(seed)
    cube = Box(CUBE)
    axis, sign = int(rng.integers(3)), float(rng.choice([-1.0, 1.0]))
    start = rng.uniform(-H, H, size=(2, 3))
    start[:, axis] = sign * H
    sol = optimize_contact_positions(cube, start)
    _assert_ufe(cube, sol)
    assert len(sol.escapes) >= 1
    prism = ConvexPolyhedron.hexagonal_prism()
    sides = np.flatnonzero(np.abs(prism.face_normals[:, 1]) < 0.5)
    face = prism.faces[int(rng.choice(sides))]
    weights = rng.dirichlet(np.ones(len(face.vertices)), size=2)
    start = weights @ face.vertices
    assert (prism.face_index(start) == prism.faces.index(face)).all()
    sol = optimize_contact_positions(prism, start)
    _assert_ufe(prism, sol)
    assert sol.history["escape"].sum() == len(sol.escapes) >= 1


def test_batch_driver_escapes_like_the_single_driver():
    cube = Box(CUBE)
    rng = np.random.default_rng(3)
    starts = rng.uniform(-H, H, size=(20, 2, 3))
    starts[:, :, 2] = H  # every grasp on the +z face
    starts[10:, 1, 2] = -H  # half of them on opposite faces (no escape needed)
    batch = optimize_contact_positions_batch(cube, starts)
    assert batch.converged.all() and not batch.stalled.any()
    assert (batch.escapes[:10] >= 1).all() and (batch.escapes[10:] == 0).all()
    for k in (0, 15):
        single = optimize_contact_positions(cube, starts[k])
        assert np.allclose(single.positions, batch.positions[k], atol=1e-12)
        assert len(single.escapes) == batch.escapes[k]
    none = optimize_contact_positions_batch(cube, starts, max_escapes=0)
    assert none.stalled[:10].all() and none.converged[10:].all()


def test_ray_exit_closed_forms_against_sphere_tracing():
    # hand values: through the cube along -e_z, and the prism from its +x face along -x
    cube = Box(CUBE)
    assert np.allclose(cube.ray_exit([0.01, 0.02, H], [0, 0, -1]), [0.01, 0.02, -H])
    exit_diag = cube.ray_exit([0.0, 0.0, 0.0], [1.0, 1.0, 0.0])
    assert np.allclose(exit_diag, [H, H, 0.0])
    prism = ConvexPolyhedron.hexagonal_prism()
    _, s = _hexagon_contacts()
    assert np.allclose(prism.ray_exit([s, 0.01, 0.0], [-1, 0, 0]), [-s, 0.01, 0.0])
    # the generic Shape.ray_exit (sphere tracing with signed_distance) is an independent
    # formulation of the closed forms
    rng = np.random.default_rng(0)
    ellipsoid = Ellipsoid([0.03, 0.05, 0.08])
    for shape in (cube, prism, ellipsoid):
        origins = shape.sample_surface(20, rng)
        directions = -np.asarray(shape.normal(origins)) + 0.3 * rng.normal(size=(20, 3))
        inward = np.einsum("ij,ij->i", directions, shape.normal(origins)) < 0
        exact = shape.ray_exit(origins[inward], directions[inward])
        traced = Shape.ray_exit(shape, origins[inward], directions[inward])
        assert np.allclose(exact, traced, atol=1e-8)
        assert np.allclose(shape.signed_distance(exact), 0.0, atol=1e-12)
