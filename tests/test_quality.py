"""Specifications for drake_grasp.mechanics.quality: Q_MSV, Q_VEW, Q_GII (2.32-2.34), centroid
distance,
force closure (2.27, 2.28) and the Ferrari-Canny epsilon metric."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.box import Box
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.mechanics.quality import (
    centroid_distance,
    ellipsoid_volume,
    epsilon_metric,
    force_closure_margin,
    is_force_closure,
    isotropy_index,
    minimum_singular_value,
    primitive_wrenches,
    singular_values,
    two_finger_force_closure_geometric,
)

A = 0.025  # half edge of the thesis cube (0.05 m)
MU, GAMMA = 0.33, 0.2
FRICTIONLESS = ContactModel.FRICTIONLESS
POINT = ContactModel.POINT_WITH_FRICTION
SOFT = ContactModel.SOFT_FINGER


def antipodal(mu=MU, gamma=GAMMA, model=SOFT, offset=0.0):
    """Two contacts on the cube's +-x faces, the second shifted by ``offset`` along y."""
    return Grasp(
        [
            Contact([-A, 0, 0], [-1, 0, 0], model, tangent=[0, 1, 0]),
            Contact([A, offset, 0], [1, 0, 0], model, tangent=[0, 1, 0]),
        ],
        mu,
        gamma,
    )


# Seven frictionless contacts on the cube (in units of A) built by hand so that
# G [1, 1, 1, 1, 2, 1, 1] = 0: forces +x, -x, +y, -y, 2 (+z), -z, -z, and torques that cancel.
SEVEN_P = A * np.array(
    [
        [-1, 0.5, 0.5],
        [1, -0.5, -0.5],
        [0.5, -1, 0.5],
        [-0.5, 1, -0.5],
        [0, 0, -1],
        [-0.8, -0.2, 1],
        [-0.2, -0.8, 1],
    ]
)
SEVEN_N = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1], [0, 0, 1]])
SEVEN_WEIGHTS = np.array([1, 1, 1, 1, 2, 1, 1], dtype=float)


def seven_frictionless(positions=SEVEN_P):
    return Grasp.from_arrays(positions, SEVEN_N, 0.0, model=FRICTIONLESS)


def rotate_tangents(grasp, angles):
    """The same grasp with each contact's t1 rotated about its normal by angles[i]."""
    contacts = []
    for contact, angle in zip(grasp.contacts, angles):
        t1, t2 = contact.rotation[:, 1], contact.rotation[:, 2]
        tangent = math.cos(angle) * t1 + math.sin(angle) * t2
        contacts.append(Contact(contact.position, contact.normal, contact.model, tangent))
    return Grasp(contacts, grasp.friction, grasp.torsional_friction, grasp.center_of_mass)


def rotate_object(grasp, rotation):
    """The same grasp expressed in a rotated object frame (positions, normals, tangents)."""
    contacts = [
        Contact(rotation @ c.position, rotation @ c.normal, c.model, rotation @ c.tangent)
        for c in grasp.contacts
    ]
    return Grasp(
        contacts, grasp.friction, grasp.torsional_friction, rotation @ grasp.center_of_mass
    )


coordinate = st.floats(-1.0, 1.0, allow_nan=False)
vector3 = st.tuples(coordinate, coordinate, coordinate).map(np.array)


@st.composite
def random_grasps(draw, min_contacts=2, max_contacts=4):
    count = draw(st.integers(min_contacts, max_contacts))
    contacts = []
    for _ in range(count):
        normal = draw(vector3)
        assume(np.linalg.norm(normal) > 0.1)
        model = draw(st.sampled_from([FRICTIONLESS, POINT, SOFT]))
        contacts.append(Contact(0.05 * draw(vector3), normal, model))
    return Grasp(contacts, draw(st.floats(0.1, 1.0)), draw(st.floats(0.001, 0.05)))


# ----------------------------------------------------------------- singular-value metrics


def test_singular_values_of_the_antipodal_grasp_by_hand():
    # G G^T = sum_i [[I, hat(p_i)^T], [hat(p_i), hat(p_i) hat(p_i)^T + n_i n_i^T]]; with
    # p = +-A x the off-diagonal blocks cancel and hat(p) hat(p)^T = A^2 diag(0, 1, 1), so
    # G G^T = diag(2, 2, 2, 2, 2 A^2, 2 A^2) (torsion gives the 2 in the x-torque entry).
    grasp = antipodal()
    G = grasp.grasp_matrix()
    np.testing.assert_allclose(G @ G.T, np.diag([2, 2, 2, 2, 2 * A**2, 2 * A**2]), atol=1e-15)
    s2 = math.sqrt(2.0)
    np.testing.assert_allclose(singular_values(grasp), [s2, s2, s2, s2, s2 * A, s2 * A])
    assert minimum_singular_value(grasp) == pytest.approx(s2 * A)
    assert ellipsoid_volume(grasp) == pytest.approx(8 * A**2)
    assert isotropy_index(grasp) == pytest.approx(A)


def test_fewer_than_six_components_pad_zero_singular_values():
    grasp = Grasp.from_arrays([[A, 0, 0], [0, A, 0], [0, 0, A]], np.eye(3), 0.5, model=FRICTIONLESS)
    sigma = singular_values(grasp)
    assert sigma.shape == (6,)
    np.testing.assert_allclose(sigma[3:], 0.0)
    assert np.all(sigma[:3] > 0.5)
    assert minimum_singular_value(grasp) == 0.0
    assert ellipsoid_volume(grasp) == 0.0
    assert isotropy_index(grasp) == 0.0


def test_rank_deficient_grasp_matrix_gives_exactly_zero():
    # Two point contacts: 6 columns but no moment about the connecting line, rank 5.
    grasp = antipodal(model=POINT)
    assert np.linalg.matrix_rank(grasp.grasp_matrix()) == 5
    assert singular_values(grasp)[-1] == 0.0
    assert ellipsoid_volume(grasp) == 0.0
    assert minimum_singular_value(grasp) == 0.0


@settings(max_examples=30, deadline=None)
@given(grasp=random_grasps(2, 5))
def test_ellipsoid_volume_is_sqrt_det_g_gt(grasp):
    G = grasp.grasp_matrix()
    expected = math.sqrt(max(np.linalg.det(G @ G.T), 0.0)) if G.shape[1] >= 6 else 0.0
    # det(G G^T) of a rank-deficient G is round-off (up to ~1e-17), hence the absolute slack.
    assert ellipsoid_volume(grasp) == pytest.approx(expected, rel=1e-8, abs=1e-8)
    sigma = singular_values(grasp)
    assert np.all(np.diff(sigma) <= 1e-15)
    assert isotropy_index(grasp) == pytest.approx(sigma[-1] / sigma[0])


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(grasp=random_grasps(2, 4), data=st.data())
def test_metrics_do_not_depend_on_the_tangent_frames(grasp, data):
    angles = data.draw(st.lists(st.floats(0, 2 * math.pi), min_size=4, max_size=4))
    turned = rotate_tangents(grasp, angles)
    for metric in (minimum_singular_value, ellipsoid_volume, isotropy_index):
        assert metric(turned) == pytest.approx(metric(grasp), rel=1e-9, abs=1e-14)
    # Force closure uses the exact cones, so its decision and (positive) margin are frame-free.
    assert is_force_closure(turned) == is_force_closure(grasp)
    before = force_closure_margin(grasp, gap=1e-6)
    if before.lower > 1e-4:  # negative margins are bracketed but not pinned down
        after = force_closure_margin(turned, gap=1e-6)
        # Both brackets contain the same frame-free t*. (They are usually within the gap; when
        # the cutting planes stall early one lower bound can stay ~1e-4 below, e.g. a
        # frictionless + soft + point grasp found by hypothesis, so test what is guaranteed.)
        assert after.lower <= before.upper + 1e-7
        assert before.lower <= after.upper + 1e-7


@pytest.mark.slow
@settings(max_examples=20, deadline=None)
@given(grasp=random_grasps(2, 4), quaternion=st.tuples(*[st.floats(-1, 1)] * 4))
def test_metrics_are_invariant_to_rotations_of_the_object_frame(grasp, quaternion):
    assume(np.linalg.norm(quaternion) > 0.1)
    rotation = Rotation.from_quat(quaternion).as_matrix()
    turned = rotate_object(grasp, rotation)
    for metric in (minimum_singular_value, ellipsoid_volume, isotropy_index, centroid_distance):
        assert metric(turned) == pytest.approx(metric(grasp), rel=1e-9, abs=1e-14)
    assert epsilon_metric(turned) == pytest.approx(epsilon_metric(grasp), rel=1e-7, abs=1e-10)


def test_moving_the_reference_point_keeps_q_vew_but_not_q_msv():
    # Moving the reference point by d left-multiplies G by [[I, 0], [-hat(d), I]] (det 1).
    # A 1 m object so that force and torque singular values are comparable: on the 5 cm cube
    # the change of Q_MSV is real but only ~1e-5 relative.
    grasp = Grasp.from_arrays(
        [[-0.5, 0.2, 0], [0.5, 0, 0.1], [0, 0.5, 0]],
        [[-1, 0, 0], [1, 0, 0], [0, 1, 0]],
        MU,
        GAMMA,
    )
    for shift in ([0.3, 0.0, 0.0], [0.1, -0.2, 0.15], [0.0, 0.4, 0.0], [0.4, 0.4, 0.4]):
        moved = Grasp(grasp.contacts, MU, GAMMA, center_of_mass=shift)
        assert ellipsoid_volume(moved) == pytest.approx(ellipsoid_volume(grasp), rel=1e-10)
        assert minimum_singular_value(moved) != pytest.approx(
            minimum_singular_value(grasp), rel=1e-2
        )
        assert isotropy_index(moved) != pytest.approx(isotropy_index(grasp), rel=1e-2)
    # Rotating O does not change them (the other half of the thesis' "basis frame").
    rotation = Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_matrix()
    turned = rotate_object(grasp, rotation)
    assert minimum_singular_value(turned) == pytest.approx(minimum_singular_value(grasp))


def test_centroid_distance_by_hand():
    grasp = Grasp.from_arrays(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3, 0.5, center_of_mass=[0, 0, 1]
    )
    assert centroid_distance(grasp) == pytest.approx(math.sqrt(1 / 9 + 1 / 9 + 1))
    assert centroid_distance(antipodal()) == pytest.approx(0.0)
    assert centroid_distance(antipodal(offset=0.01)) == pytest.approx(0.005)


# ----------------------------------------------------------------------- force closure


def test_antipodal_soft_fingers_are_force_closure_with_margin_one_half():
    grasp = antipodal()
    assert is_force_closure(grasp)
    margin = force_closure_margin(grasp)
    # Squeezing f_n = 1/2 at both contacts: t* = min f_n = 1/2, the bound 1/n_c.
    assert margin.lower == pytest.approx(0.5, abs=1e-7)
    assert margin.upper == pytest.approx(0.5, abs=1e-7)
    assert margin.rank == 6
    assert two_finger_force_closure_geometric(grasp)


@pytest.mark.parametrize("theta", [0.1, 0.25, 0.31, 0.35, 0.5])
def test_tilted_antipodal_margin_by_hand(theta):
    # Normals tilted by theta in the xy plane: the squeezing force along x has f_n = cos(theta),
    # ||f_t|| = sin(theta) per unit force, so with f_n = 1/2: t* = (1 - tan(theta) / mu) / 2.
    n1 = [-math.cos(theta), -math.sin(theta), 0.0]
    n2 = [math.cos(theta), -math.sin(theta), 0.0]
    grasp = Grasp.from_arrays([[-A, 0, 0], [A, 0, 0]], [n1, n2], MU, GAMMA)
    expected = 0.5 * (1.0 - math.tan(theta) / MU)
    margin = force_closure_margin(grasp)
    assert margin.lower == pytest.approx(expected, abs=1e-6)
    assert margin.lower <= margin.upper + 1e-9
    closure = math.tan(theta) < MU  # atan(0.33) = 0.3187
    assert is_force_closure(grasp) is closure
    assert two_finger_force_closure_geometric(grasp) is closure


def test_connecting_line_outside_the_cones_is_not_force_closure():
    grasp = antipodal(offset=0.03)  # line at atan(0.6) = 31 deg > atan(0.33) = 18 deg
    assert not is_force_closure(grasp)
    assert not two_finger_force_closure_geometric(grasp)
    assert force_closure_margin(grasp).upper < 0.0


def test_two_contacts_without_torsion_are_never_force_closure():
    assert not is_force_closure(antipodal(gamma=0.0))  # soft fingers with gamma = 0
    assert not is_force_closure(antipodal(model=POINT))
    assert force_closure_margin(antipodal(model=POINT)).rank == 5
    assert not two_finger_force_closure_geometric(antipodal(model=POINT))
    assert not two_finger_force_closure_geometric(antipodal(gamma=0.0))
    assert not is_force_closure(antipodal(mu=0.0))
    # The squeeze is still strictly inside the (effective) cones: it is the rank that fails.
    no_torsion = antipodal(gamma=0.0)
    margin = force_closure_margin(no_torsion)
    assert margin.rank == 5
    assert margin.lower == pytest.approx(0.5, abs=1e-7)
    assert margin.forces.shape == (8,)
    np.testing.assert_allclose(margin.forces[[3, 7]], 0.0)
    np.testing.assert_allclose(no_torsion.grasp_matrix() @ margin.forces, 0.0, atol=1e-12)


def test_three_frictionless_contacts_are_not_force_closure():
    grasp = Grasp.from_arrays(
        [[-A, 0, 0], [A, 0, 0], [0, A, 0]],
        [[-1, 0, 0], [1, 0, 0], [0, 1, 0]],
        0.5,
        model=FRICTIONLESS,
    )
    assert not is_force_closure(grasp)
    assert epsilon_metric(grasp) == 0.0


def test_seven_well_placed_frictionless_contacts_are_force_closure():
    # Theory: 7 frictionless wrenches positively span R^6 iff rank G = 6 and the 1-D null space
    # is spanned by a strictly positive vector; here it is [1, 1, 1, 1, 2, 1, 1] by construction.
    grasp = seven_frictionless()
    G = grasp.grasp_matrix()
    np.testing.assert_allclose(G @ SEVEN_WEIGHTS, 0.0, atol=1e-15)
    assert np.linalg.matrix_rank(G) == 6
    assert is_force_closure(grasp)
    # The only internal force is the null vector normalised to sum 1: t* = min = 1/8.
    margin = force_closure_margin(grasp)
    assert margin.lower == pytest.approx(1 / 8, abs=1e-7)
    np.testing.assert_allclose(margin.forces, SEVEN_WEIGHTS / 8, atol=1e-7)
    # Exact L1 hull of 7 affinely independent points: a simplex. Its inradius about the origin
    # from plane equations a . w = 1 through the 6 vertices opposite each vertex.
    wrenches = primitive_wrenches(grasp)
    distances = []
    for k in range(7):
        others = np.delete(wrenches, k, axis=0)
        normal = np.linalg.solve(others, np.ones(6))
        distances.append(1.0 / np.linalg.norm(normal))
    assert epsilon_metric(grasp) == pytest.approx(min(distances), rel=1e-9)


def test_seven_frictionless_with_a_mixed_sign_null_vector_are_not_force_closure():
    # Rotating C7 about the z axis gives it another moment; the null vector of G then changes
    # sign somewhere and no strictly positive internal force exists.
    positions = SEVEN_P.copy()
    positions[6] = A * np.array([0.9, 0.9, 1.0])
    grasp = seven_frictionless(positions)
    G = grasp.grasp_matrix()
    assert np.linalg.matrix_rank(G) == 6
    null = np.linalg.svd(G)[2][-1]
    assert np.min(null) < 0 < np.max(null)
    assert not is_force_closure(grasp)
    assert epsilon_metric(grasp) == 0.0


@settings(max_examples=15, deadline=None)
@given(
    count=st.integers(1, 6),
    seed=st.integers(0, 2**32 - 1),
)
def test_six_or_fewer_frictionless_contacts_are_never_force_closure(count, seed):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(count, 3))
    grasp = Grasp.from_arrays(rng.uniform(-A, A, (count, 3)), normals, 0.5, model=FRICTIONLESS)
    assert not is_force_closure(grasp)


def _random_cube_contacts(rng, count):
    faces = rng.integers(0, 6, count)
    axis, sign = faces % 3, np.where(faces < 3, 1.0, -1.0)
    positions = rng.uniform(-A, A, (count, 3))
    normals = np.zeros((count, 3))
    positions[np.arange(count), axis] = sign * A
    normals[np.arange(count), axis] = sign
    return positions, normals


@pytest.mark.slow
def test_frictionless_force_closure_agrees_with_the_exact_wrench_hull():
    # For frictionless contacts the L1 hull is exact (no pyramid), so origin strictly inside
    # the Qhull hull (epsilon > 0) must coincide with the LP decision.
    rng = np.random.default_rng(7)
    outcomes = []
    for _ in range(40):
        positions, normals = _random_cube_contacts(rng, int(rng.integers(7, 13)))
        grasp = Grasp.from_arrays(positions, normals, 0.0, model=FRICTIONLESS)
        epsilon = epsilon_metric(grasp)
        if 0.0 < epsilon < 1e-6:
            continue  # too close to the boundary to tell
        closure = is_force_closure(grasp)
        assert closure == (epsilon > 0.0)
        outcomes.append(closure)
    assert any(outcomes) and not all(outcomes)


def _coplanar_two_finger(mu, gamma, a1, a2, side1, side2, plane_seed):
    """Two soft fingers whose normals lie in a plane through the connecting line."""
    rng = np.random.default_rng(plane_seed)
    frame = Rotation.random(random_state=rng).as_matrix()
    d, e = frame[:, 0], frame[:, 1]  # the line direction and a second in-plane direction
    p1 = 0.05 * rng.uniform(-1, 1, 3)
    p2 = p1 + rng.uniform(0.01, 0.1) * d
    # -n1 at angle a1 from d, -n2 at angle a2 from -d, each to either side within the plane.
    n1 = -(math.cos(a1) * d + side1 * math.sin(a1) * e)
    n2 = -(-math.cos(a2) * d + side2 * math.sin(a2) * e)
    return Grasp.from_arrays([p1, p2], [n1, n2], mu, gamma)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(
    mu=st.floats(0.1, 1.0),
    gamma=st.sampled_from([0.001, 0.01, 0.2, 1.0]),
    u1=st.floats(0.0, 2.0),
    u2=st.floats(0.0, 2.0),
    side1=st.sampled_from([-1.0, 1.0]),
    side2=st.sampled_from([-1.0, 1.0]),
    plane_seed=st.integers(0, 2**32 - 1),
)
def test_two_coplanar_soft_fingers_agree_with_the_geometric_test(
    mu, gamma, u1, u2, side1, side2, plane_seed
):
    beta = math.atan(mu)
    a1, a2 = u1 * beta, u2 * beta
    assume(abs(a1 - beta) > 0.01 and abs(a2 - beta) > 0.01)  # avoid the measure-zero boundary
    grasp = _coplanar_two_finger(mu, gamma, a1, a2, side1, side2, plane_seed)
    geometric = two_finger_force_closure_geometric(grasp)
    assert geometric == (a1 < beta and a2 < beta)
    assert is_force_closure(grasp) == geometric


@settings(max_examples=40, deadline=None)
@given(
    mu=st.floats(0.1, 1.0),
    gamma=st.sampled_from([0.001, 0.01, 0.2]),
    seed=st.integers(0, 2**32 - 1),
)
def test_geometric_two_finger_test_is_sufficient_for_any_two_soft_fingers(mu, gamma, seed):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-0.05, 0.05, (2, 3))
    d = positions[1] - positions[0]
    d /= np.linalg.norm(d)
    beta = math.atan(mu)
    normals = []
    for axis in (-d, d):  # -n1 near d, -n2 near -d, random tilt out to 2 beta
        r = rng.normal(size=3)
        r -= (r @ axis) * axis
        r /= np.linalg.norm(r)
        angle = rng.uniform(0.0, 2 * beta)
        assume(abs(angle - beta) > 0.01)
        normals.append(math.cos(angle) * axis + math.sin(angle) * r)
    grasp = Grasp.from_arrays(positions, normals, mu, gamma)
    if two_finger_force_closure_geometric(grasp):
        assert is_force_closure(grasp)


def test_torsion_can_close_a_grasp_whose_line_leaves_a_cone():
    # With the decoupled soft-finger cone (2.4), non-coplanar normals let the torsions balance
    # the moment of an off-line squeezing force: force closure although the connecting line is
    # outside contact 1's cone. Confirmed below with an independent SOCP.
    mu, gamma = 0.3, 0.2
    beta = math.atan(mu)
    d = np.array([1.0, 0.0, 0.0])
    n1 = -np.array([math.cos(beta + 0.05), math.sin(beta + 0.05), 0.0])  # outside by 0.05 rad
    n2 = -np.array([-math.cos(0.3), 0.0, math.sin(0.3)])  # tilted out of the xy plane
    grasp = Grasp.from_arrays([[0, 0, 0], 0.03 * d], [n1, n2], mu, gamma)
    assert not two_finger_force_closure_geometric(grasp)
    margin = force_closure_margin(grasp)
    assert is_force_closure(grasp)
    # Certificate: the returned internal force is in ker G and strictly inside both cones.
    f = margin.forces
    np.testing.assert_allclose(grasp.grasp_matrix() @ f, 0.0, atol=1e-12)
    for components in grasp.split_forces(f):
        assert np.linalg.norm(components[1:3]) < mu * components[0]
        assert abs(components[3]) < gamma * components[0]
    assert _cvxpy_margin(grasp) == pytest.approx(margin.lower, abs=1e-5)


def _cvxpy_margin(grasp):
    """Independent SOCP of the same margin (cvxpy + Clarabel, exact cones)."""
    cp = pytest.importorskip("cvxpy")
    f = cp.Variable(grasp.num_components)
    t = cp.Variable()
    constraints = [grasp.grasp_matrix() @ f == 0]
    normal_sum = 0
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        fn = f[block.start]
        normal_sum = normal_sum + fn
        constraints.append(fn >= t)
        if contact.model is not FRICTIONLESS:
            constraints.append(
                cp.norm(f[block.start + 1 : block.start + 3]) <= grasp.friction * (fn - t)
            )
        if contact.model is SOFT:
            constraints.append(cp.abs(f[block.start + 3]) <= grasp.torsional_friction * (fn - t))
    constraints += [normal_sum == 1, t <= 1]
    problem = cp.Problem(cp.Maximize(t), constraints)
    problem.solve(solver="CLARABEL")
    if problem.status == "infeasible":
        return -math.inf
    assert problem.status == "optimal"
    return float(t.value)


@pytest.mark.slow
def test_margin_agrees_with_an_independent_cvxpy_socp():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(12):
        count = int(rng.integers(2, 5))
        models = rng.choice([FRICTIONLESS, POINT, SOFT], count)
        contacts = [
            Contact(0.05 * rng.uniform(-1, 1, 3), rng.normal(size=3), model) for model in models
        ]
        grasp = Grasp(contacts, rng.uniform(0.2, 1.0), rng.uniform(0.005, 0.05))
        margin = force_closure_margin(grasp)
        reference = _cvxpy_margin(grasp)
        if not math.isfinite(reference):
            assert not math.isfinite(margin.upper)
            continue
        assert margin.lower - 1e-6 <= reference <= margin.upper + 1e-6
        assert margin.lower == pytest.approx(reference, abs=1e-5)
        checked += 1
    assert checked >= 6


# ------------------------------------------------------------------------------ epsilon


def test_epsilon_positive_for_closure_and_zero_otherwise():
    assert epsilon_metric(antipodal()) > 0.0
    assert epsilon_metric(antipodal(offset=0.03)) == 0.0  # not force closure
    assert epsilon_metric(antipodal(model=POINT)) == 0.0  # flat hull: QhullError handled
    assert epsilon_metric(antipodal(gamma=0.0)) == 0.0
    single = Grasp([Contact([0, 0, A], [0, 0, 1])], MU, GAMMA)
    assert epsilon_metric(single) == 0.0


@pytest.mark.slow
def test_epsilon_increases_with_friction_and_edges():
    values = [epsilon_metric(antipodal(mu=mu)) for mu in (0.1, 0.2, 0.33, 0.5, 0.8)]
    assert all(b > a for a, b in itertools.pairwise(values))
    by_edges = [epsilon_metric(antipodal(), edges=s) for s in (4, 8, 16, 32)]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(by_edges))


@settings(max_examples=20, deadline=None)
@given(grasp=random_grasps(2, 4), s=st.sampled_from([4, 6, 8]))
def test_positive_epsilon_implies_force_closure(grasp, s):
    epsilon = epsilon_metric(grasp, edges=s)
    if epsilon > 1e-9:
        assert is_force_closure(grasp)


@settings(max_examples=15, deadline=None)
@given(data=st.data(), s=st.sampled_from([4, 8]))
def test_epsilon_invariant_to_tangent_turns_by_multiples_of_2pi_over_s(data, s):
    turns = data.draw(st.lists(st.integers(-3, 3), min_size=2, max_size=2))
    angles = [2 * math.pi * k / s for k in turns]
    grasp = antipodal(offset=0.004)
    turned = rotate_tangents(grasp, angles)
    assert epsilon_metric(turned, edges=s) == pytest.approx(epsilon_metric(grasp, edges=s))


def test_epsilon_depends_on_the_tangent_frame_for_a_pyramid():
    # A quarter-facet turn (pi/4 for s = 4) changes the pyramid and therefore epsilon; this is
    # why tangent-frame invariance is only claimed for the singular-value metrics.
    grasp = antipodal(offset=0.004)
    turned = rotate_tangents(grasp, [math.pi / 4, 0.0])
    assert abs(epsilon_metric(turned, edges=4) - epsilon_metric(grasp, edges=4)) > 1e-4


def test_epsilon_of_frictionless_contacts_ignores_the_tangents():
    grasp = seven_frictionless()
    turned = rotate_tangents(grasp, np.linspace(0.1, 2.0, 7))
    assert epsilon_metric(turned) == pytest.approx(epsilon_metric(grasp), rel=1e-12)


def test_epsilon_torque_scale_is_the_largest_contact_distance():
    grasp = antipodal(offset=0.004)
    radius = math.hypot(A, 0.004)
    assert epsilon_metric(grasp) == pytest.approx(epsilon_metric(grasp, torque_scale=radius))
    assert epsilon_metric(grasp, torque_scale=1.0) != pytest.approx(epsilon_metric(grasp))
    # Scaled torques make epsilon independent of the length unit (metres vs millimetres).
    mm = Grasp(
        [Contact(1000 * c.position, c.normal, c.model, c.tangent) for c in grasp.contacts],
        MU,
        1000 * GAMMA,
    )
    assert epsilon_metric(mm) == pytest.approx(epsilon_metric(grasp), rel=1e-9)


def test_primitive_wrenches_of_a_soft_finger():
    grasp = Grasp([Contact([0, 0, A], [0, 0, 1], tangent=[1, 0, 0])], MU, GAMMA)
    wrenches = primitive_wrenches(grasp, edges=4)
    # 4 edges x (+-gamma): force R [1, mu cos, mu sin], R = [-z, x, -z cross x = -y].
    assert wrenches.shape == (8, 6)
    np.testing.assert_allclose(wrenches[:, 2], -1.0)
    np.testing.assert_allclose(np.linalg.norm(wrenches[:, :2], axis=1), MU)
    # Torque / rho with rho = A: (A z) x f / A + (+-gamma)(-z) / A.
    for w in wrenches:
        expected = np.cross([0, 0, A], w[:3]) / A
        expected[2] = w[5]
        np.testing.assert_allclose(w[3:], expected, atol=1e-15)
    assert sorted(np.round(wrenches[:, 5], 12).tolist()) == [-GAMMA / A] * 4 + [GAMMA / A] * 4


# -------------------------------------------------------------------------------- input


@pytest.mark.parametrize(
    "function",
    [
        singular_values,
        minimum_singular_value,
        ellipsoid_volume,
        isotropy_index,
        centroid_distance,
        is_force_closure,
        force_closure_margin,
        two_finger_force_closure_geometric,
        epsilon_metric,
        primitive_wrenches,
    ],
)
def test_metrics_reject_a_non_grasp_by_value(function):
    with pytest.raises(GraspInputError, match="grasp must be"):
        function([[0, 0, 0]])


@pytest.mark.parametrize("edges", [2, 8.0, "8", True])
def test_epsilon_rejects_bad_edges(edges):
    with pytest.raises(GraspInputError, match="edges"):
        epsilon_metric(antipodal(), edges=edges)


@pytest.mark.parametrize("scale", [0.0, -1.0, np.nan, "big"])
def test_epsilon_rejects_bad_torque_scale(scale):
    with pytest.raises(GraspInputError, match="torque_scale"):
        epsilon_metric(antipodal(), torque_scale=scale)


def test_bad_force_closure_options_and_finger_count():
    with pytest.raises(GraspInputError, match="tolerance"):
        is_force_closure(antipodal(), tolerance=0.0)
    with pytest.raises(GraspInputError, match="gap"):
        force_closure_margin(antipodal(), gap=-1.0)
    with pytest.raises(GraspInputError, match="max_iterations"):
        force_closure_margin(antipodal(), max_iterations=0)
    with pytest.raises(GraspInputError, match="exactly 2 contacts"):
        two_finger_force_closure_geometric(seven_frictionless())


@pytest.mark.slow
def test_epsilon_survives_qhull_precision_failures_on_many_edges():
    """Regression (found by the rotation property): three soft fingers whose 16- and 32-edge
    primitive wrenches made Qhull's default merge fail on a full-dimensional hull, so epsilon
    read 0 for a force-closure grasp. Epsilon must be positive, non-decreasing along s = 8,
    16, 32 and invariant to the rotation that exposed it."""
    soft = ContactModel.SOFT_FINGER
    grasp = Grasp(
        [
            Contact([0, 0, -0.01875], [0, 0, -1], soft, [1, 0, 0]),
            Contact([0.0171875, 0.04375, 0], [0.16939122, -0.98554889, 0], soft, [0, 0, 1]),
            Contact([0, 0, 0.025], [0, 1, 0], soft, [1, 0, 0]),
        ],
        0.5,
        0.033203125,
    )
    turned = rotate_object(grasp, np.diag([-1.0, -1.0, 1.0]))  # quaternion (0, 0, 1, 0)
    assert is_force_closure(grasp)
    values = [epsilon_metric(grasp, edges=s) for s in (8, 16, 32)]
    assert values[0] > 0.1
    assert values[0] <= values[1] + 1e-9 <= values[2] + 2e-9
    for s, value in zip((8, 16, 32), values):
        assert epsilon_metric(turned, edges=s) == pytest.approx(value, rel=1e-7)


# ------------------------------------------------------------------ issue 9: near the boundary

# Three soft fingers on the thesis cube whose exact margin t* = 1.590e-4 is just above the
# boundary (issue 9, item 1): +y, -y and -z faces.
NEAR_BOUNDARY_P = [(0.00666, 0.025, 0.01814), (-0.0161, -0.025, -0.00038), (0.02325, -0.01962, -A)]
NEAR_BOUNDARY_N = [(0, 1, 0), (0, -1, 0), (0, 0, -1)]


def test_force_closure_just_inside_the_boundary_is_found():
    grasp = Grasp.from_arrays(NEAR_BOUNDARY_P, NEAR_BOUNDARY_N, MU, GAMMA)
    reference = _cvxpy_margin(grasp)  # independent SOCP: 1.5900e-4
    assert reference == pytest.approx(1.590e-4, abs=5e-7)
    assert is_force_closure(grasp)  # was False after 6 LPs (the stall rule saw upper only)
    margin = force_closure_margin(grasp)
    assert margin.upper - margin.lower <= 1e-6
    assert margin.lower - 1e-8 <= reference <= margin.upper + 1e-8
    # The certificate, checked with numpy alone: an internal force strictly inside every cone.
    f = margin.forces
    np.testing.assert_allclose(grasp.grasp_matrix() @ f, 0.0, atol=1e-12)
    for block in grasp.component_slices:
        fn, ft, tau = f[block.start], f[block.start + 1 : block.start + 3], f[block.start + 3]
        assert fn - np.linalg.norm(ft) / MU >= margin.lower - 1e-12
        assert fn - abs(tau) / GAMMA >= margin.lower - 1e-12
    assert margin.lower > 1.5e-4
    # A tighter gap is reached too (the inscribed polygons certify the lower bound).
    tight = force_closure_margin(grasp, gap=1e-9)
    assert tight.upper - tight.lower <= 1e-9


@pytest.mark.slow
def test_margin_brackets_the_exact_value_to_its_gap_on_random_cube_grasps():
    # Issue 9: brackets wider than 1e-5 on 29 of 600 random grasps (1.1e-3 once), many of them
    # degenerate LP faces (the binding contact fixes t, the others sit on polygon corners).
    rng = np.random.default_rng(0)
    cube = Box(2 * A)
    widths = []
    for _ in range(50):
        count = int(rng.integers(2, 5))
        points = cube.sample_surface(count, rng)
        model = rng.choice([SOFT, POINT, FRICTIONLESS])
        grasp = Grasp.from_arrays(
            points, cube.normal(points), rng.uniform(0.05, 1.0), rng.uniform(0, 0.3), model=model
        )
        margin = force_closure_margin(grasp)
        reference = _cvxpy_margin(grasp)
        if not math.isfinite(reference):
            assert margin.upper == -math.inf
            continue
        widths.append(margin.upper - margin.lower)
        assert margin.upper - margin.lower <= 1e-6
        # Clarabel's t is accurate to about 1e-8 relative (on a margin of -3.8 its own force,
        # measured exactly, is 1.7e-7 below its t): compare within that.
        slack = 1e-7 * (1.0 + abs(reference))
        assert margin.lower - slack <= reference <= margin.upper + slack
    assert len(widths) >= 25  # the rest admit no internal force at all (upper = -inf)
