"""Specifications of drake_grasp.force.optimizer (thesis chapter 4).

Expected numbers are derived by hand in the comments, or come from an independent cvxpy
formulation written here from contact positions, normals and tangents (not from the grasp
matrix code), with the pyramid in facet (H-) form instead of the edge (V-) form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pydrake.solvers import GurobiSolver, SolutionResult

from drake_grasp.errors import GraspInputError, InaccurateSolutionError, InfeasibleGraspError
from drake_grasp.force.optimizer import ForceSolution, GraspForceOptimizer, optimize_grasp_forces
from drake_grasp.force.program import lorentz_cone_matrix, pyramid_filter_matrices
from drake_grasp.mechanics.cones import cone_violation, pyramid_matrix, pyramid_violation
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp

MASS, G_ACC, MU, GAMMA, HALF = 2.0, 9.81, 0.33, 0.2, 0.025
WEIGHT = MASS * G_ACC
GRAVITY = np.array([0.0, 0.0, -WEIGHT, 0.0, 0.0, 0.0])
PER_FINGER = WEIGHT / (2 * MU)  # 29.7272... N, the centred-grasp bound m g / (2 mu)
SOFT, POINT, FRICTIONLESS = (
    ContactModel.SOFT_FINGER,
    ContactModel.POINT_WITH_FRICTION,
    ContactModel.FRICTIONLESS,
)
FAST = settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


def cube_grasp(y=0.0, z=0.0, friction=MU, gamma=GAMMA, tangents=(None, None), model=SOFT):
    """Two fingers on the +x / -x faces of the 5 cm cube at (+-0.025, y, z)."""
    contacts = [
        Contact([HALF, y, z], [1.0, 0.0, 0.0], model, tangents[0]),
        Contact([-HALF, y, z], [-1.0, 0.0, 0.0], model, tangents[1]),
    ]
    return Grasp(contacts, friction, gamma)


def world_force(contact: Contact, components) -> np.ndarray:
    return contact.wrench(components)[:3]


# ---------------------------------------------------------------------------- helpers


def test_lorentz_cone_matrix_encodes_coulomb_cone():
    a = lorentz_cone_matrix(0.5)
    z = a @ np.array([2.0, 0.6, 0.8])  # ||f_t|| = 1 = mu f_n: on the boundary
    assert z[0] == pytest.approx(np.linalg.norm(z[1:]))


def test_filter_matrices_match_4_17_to_4_24():
    models = [SOFT, POINT, FRICTIONLESS]
    s = 4
    t_matrix, w_matrix, n_matrix = pyramid_filter_matrices(models, s)
    l_total, n_alpha = 4 + 3 + 1, 2 * s
    assert t_matrix.shape == (l_total, l_total + n_alpha)
    assert w_matrix.shape == (n_alpha, l_total + n_alpha)
    assert n_matrix.shape == (6, l_total)
    x = np.arange(1.0, l_total + n_alpha + 1)
    np.testing.assert_array_equal(t_matrix @ x, x[:l_total])  # (4.19)
    np.testing.assert_array_equal(w_matrix @ x, x[l_total:])  # (4.20)
    # N picks (f_n, f_t1, f_t2) of the soft finger (drops tau_n) and of the point contact.
    f = np.array([10.0, 1.0, 2.0, 0.3, 20.0, 3.0, 4.0, 7.0])
    np.testing.assert_array_equal(n_matrix @ f, [10.0, 1.0, 2.0, 20.0, 3.0, 4.0])
    # The thesis' SFC block (4.23) literally.
    _, _, n_soft = pyramid_filter_matrices(SOFT, 8, num_contacts=1)
    np.testing.assert_array_equal(n_soft, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])


# ---------------------------------------------------------------------------- hand-derived


@pytest.mark.parametrize("objective", ["seed", "l2", "normal_sum"])
@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
def test_centred_cube_needs_mg_over_2mu(cone, objective):
    """Centred grasp: torque balance about y forces each finger to carry m g / 2 upwards,
    torque about z and force along y force f_y = 0, so f_n >= (m g / 2) / mu.

    With the default tangents the upward direction is -t2 (right) / +t2 (left), which is
    an edge of every pyramid with s divisible by 4, so the pyramid is exact here too.
    """
    grasp = cube_grasp()
    solution = optimize_grasp_forces(grasp, GRAVITY, cone=cone, objective=objective)
    np.testing.assert_allclose(solution.normal_forces, [PER_FINGER, PER_FINGER], rtol=1e-7)
    for contact, f in zip(grasp.contacts, solution.forces):
        np.testing.assert_allclose(
            world_force(contact, f)[1:], [0.0, WEIGHT / 2], atol=1e-6
        )  # y, z parts
    # Objective values by hand. Torsion: torque balance about x needs tau_R = tau_L; the
    # seed term 0.5 tau^2 + tau is minimal at tau = -1 (|tau| <= gamma f_n = 5.9 is slack).
    tangential = (WEIGHT / 2) ** 2
    expected = {
        "seed": PER_FINGER**2 + tangential + 1.0 + 2 * PER_FINGER - 2.0,
        "l2": PER_FINGER**2 + tangential,
        "normal_sum": 2 * PER_FINGER,
    }[objective]
    assert solution.objective_value == pytest.approx(expected, rel=1e-7)
    if objective == "seed":
        np.testing.assert_allclose([f[3] for f in solution.forces], [-1.0, -1.0], atol=1e-6)


def test_solution_fields():
    grasp = cube_grasp()
    solution = optimize_grasp_forces(grasp, GRAVITY, cone="pyramid", edges=8)
    assert isinstance(solution, ForceSolution)
    assert solution.solution_result == SolutionResult.kSolutionFound
    assert solution.solver_name == "Clarabel"
    assert solution.solve_time_s > 0
    assert [f.shape for f in solution.forces] == [(4,), (4,)]
    np.testing.assert_array_equal(solution.stacked_forces, solution.x[:8])
    # x = [f_c; alpha_c] satisfies N T x = F W x and W x >= 0 (4.25).
    t_matrix, w_matrix, n_matrix = pyramid_filter_matrices(grasp.models, 8)
    f_matrix = pyramid_matrix(MU, 8, 2)
    np.testing.assert_allclose(
        n_matrix @ t_matrix @ solution.x, f_matrix @ w_matrix @ solution.x, atol=1e-7
    )
    np.testing.assert_array_equal(solution.alpha, w_matrix @ solution.x)
    assert solution.alpha.min() >= -1e-9
    assert optimize_grasp_forces(grasp, GRAVITY).alpha is None


def _upward_angle(contact: Contact) -> float:
    """The angle in the (t1, t2) plane of the world +z direction (the needed friction)."""
    direction = contact.rotation.T @ np.array([0.0, 0.0, 1.0])
    return math.atan2(direction[2], direction[1])


def _pyramid_requirement(phi: float, s: int) -> float:
    """f_n needed to carry m g / 2 at angle phi inside the inscribed s-pyramid.

    The pyramid's facet with outward normal at theta_m = 2 pi (j + 1/2) / s lies at
    distance mu cos(pi / s) f_n; the ray at phi meets it at radius
    mu cos(pi/s) f_n / cos(phi - theta_m), with theta_m the facet normal nearest phi.
    """
    delta = (phi - math.pi / s) % (2 * math.pi / s)
    delta = min(delta, 2 * math.pi / s - delta)
    return (WEIGHT / 2) * math.cos(delta) / (MU * math.cos(math.pi / s))


def test_pyramid_converges_to_exact_cone_like_table_4_1():
    """Tangents rotated by 0.3 rad so the needed friction direction is on no edge."""
    angle = 0.3
    tangent = [0.0, math.cos(angle), math.sin(angle)]
    grasp = cube_grasp(tangents=(tangent, tangent))
    exact = optimize_grasp_forces(grasp, GRAVITY, objective="l2").normal_forces
    np.testing.assert_allclose(exact, PER_FINGER, rtol=1e-7)  # exact cone: frame-invariant
    previous = math.inf
    for s in (4, 8, 16, 32, 64):
        f_n = optimize_grasp_forces(
            grasp, GRAVITY, cone="pyramid", edges=s, objective="l2"
        ).normal_forces
        expected = max(_pyramid_requirement(_upward_angle(c), s) for c in grasp.contacts)
        np.testing.assert_allclose(f_n, [expected, expected], rtol=1e-7)
        assert f_n[0] >= PER_FINGER * (1 - 1e-9)  # inscribed: never better than exact
        assert f_n[0] <= PER_FINGER / math.cos(math.pi / s) * (1 + 1e-9)  # worst case
        assert f_n[0] <= previous * (1 + 1e-9)  # doubling s keeps the old edges
        previous = f_n[0]
    assert previous / PER_FINGER - 1 < 1 / math.cos(math.pi / 64) - 1 < 1.3e-3
    # s = 4 really is worse here (unlike Table 4.1, whose s = 4 and 8 rows are equal).
    s4 = optimize_grasp_forces(grasp, GRAVITY, cone="pyramid", edges=4, objective="l2")
    s8 = optimize_grasp_forces(grasp, GRAVITY, cone="pyramid", edges=8, objective="l2")
    assert s4.normal_forces[0] > s8.normal_forces[0] * 1.01


@pytest.mark.parametrize("objective", ["l2", "normal_sum"])
@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
def test_offset_grasp_torsion_binds(cone, objective):
    """Fingers at (+-0.025, d, 0): the weight's torque d m g about x is carried by the
    torsion only (-tau_R + tau_L + d m g = 0, tau along -n), split evenly
    tau_R = -tau_L = d m g / 2, so gamma f_n >= d m g / 2. With gamma = 5 mm and d = 2 cm
    that needs 39.24 N > m g / (2 mu) = 29.73 N."""
    d, gamma = 0.02, 0.005
    grasp = cube_grasp(y=d, gamma=gamma)
    solution = optimize_grasp_forces(grasp, GRAVITY, cone=cone, objective=objective)
    needed = max(PER_FINGER, d * WEIGHT / (2 * gamma))
    assert needed == pytest.approx(39.24)
    np.testing.assert_allclose(solution.normal_forces, [needed, needed], rtol=1e-7)
    np.testing.assert_allclose(
        [f[3] for f in solution.forces], [d * WEIGHT / 2, -d * WEIGHT / 2], rtol=1e-6
    )


@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
def test_mixed_models_table_support(cone):
    """Two soft fingers plus a frictionless support under the cube.

    normal_sum: fingers carrying a load L cost at least L / mu > L in normal force, so the
    support carries m g alone and the fingers are idle (value m g).
    l2: by symmetry each finger lifts t with f_n = t / mu (the cone binds), the support
    m g - 2 t; minimising t^2 (1/mu^2 + 1) + (m g - 2 t)^2 / 2 gives t = m g / (1/mu^2 + 3).
    With the default tangents the upward direction is a pyramid edge (s = 8), so both
    cones give the same numbers.
    """
    contacts = [
        Contact([HALF, 0, 0], [1, 0, 0], SOFT),
        Contact([-HALF, 0, 0], [-1, 0, 0], SOFT),
        Contact([0, 0, -HALF], [0, 0, -1], FRICTIONLESS),
    ]
    grasp = Grasp(contacts, MU, GAMMA)
    lp = optimize_grasp_forces(grasp, GRAVITY, cone=cone, objective="normal_sum", edges=8)
    np.testing.assert_allclose(lp.normal_forces, [0, 0, WEIGHT], atol=1e-6)
    assert lp.objective_value == pytest.approx(WEIGHT, rel=1e-7)
    qp = optimize_grasp_forces(grasp, GRAVITY, cone=cone, objective="l2", edges=8)
    lift = WEIGHT / (1 / MU**2 + 3)
    np.testing.assert_allclose(qp.normal_forces, [lift / MU, lift / MU, WEIGHT - 2 * lift])
    assert qp.objective_value == pytest.approx(
        lift**2 * (1 / MU**2 + 1) + 0.5 * (WEIGHT - 2 * lift) ** 2, rel=1e-7
    )
    if cone == "pyramid":
        assert qp.alpha.shape == (2 * 8,)  # no edges for the frictionless contact


# ---------------------------------------------------------------------------- infeasible


@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
@pytest.mark.parametrize(
    "grasp",
    [
        cube_grasp(friction=0.0, gamma=0.0, model=FRICTIONLESS),
        cube_grasp(friction=0.0, gamma=0.2),
        Grasp([Contact([HALF, 0, 0], [1, 0, 0])], MU, GAMMA),  # one finger
        cube_grasp(y=0.02, gamma=0.0, model=POINT),  # no torsion for the d m g torque
    ],
    ids=["frictionless", "soft_mu0", "single_contact", "point_offset_torque"],
)
def test_infeasible_raises_with_wrench(grasp, cone):
    with pytest.raises(InfeasibleGraspError, match="infeasible") as info:
        optimize_grasp_forces(grasp, GRAVITY, cone=cone)
    assert str(GRAVITY.tolist()) in str(info.value)
    np.testing.assert_array_equal(info.value.external_wrench, GRAVITY)
    assert info.value.solution_result in (
        SolutionResult.kInfeasibleConstraints,
        SolutionResult.kInfeasibleOrUnbounded,
    )


# ---------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"external_wrench": [0, 0, np.nan, 0, 0, 0]}, "external_wrench"),
        ({"external_wrench": [0, 0, -1, 0, 0]}, "shape"),
        ({"external_wrench": [0, 0, np.inf, 0, 0, 0]}, "finite"),
        ({"external_wrench": "up"}, "external_wrench"),
        ({"cone": "ice"}, "ice"),
        ({"objective": "l1"}, "l1"),
        ({"solver": "cplex"}, "cplex"),
        ({"edges": 2, "cone": "pyramid"}, "edges"),
        ({"edges": 2}, "edges"),
        ({"edges": 3.5}, "edges"),
        ({"edges": True}, "edges"),
        ({"solver": "osqp"}, "Lorentz"),
        ({"solver": "clp", "objective": "l2"}, "Lorentz"),
        ({"solver_options": {1: 2}}, "option"),
        ({"solver_options": {"max_iter": [1]}}, "max_iter"),
    ],
)
def test_bad_input_names_the_value(kwargs, match):
    arguments = {"grasp": cube_grasp(), "external_wrench": GRAVITY} | kwargs
    with pytest.raises(GraspInputError, match=match):
        optimize_grasp_forces(**arguments)


def test_bad_structure_and_unavailable_solvers():
    with pytest.raises(GraspInputError, match="Grasp"):
        optimize_grasp_forces("grasp", GRAVITY)
    for bad in (0, -1, 2.0, True):
        with pytest.raises(GraspInputError, match="num_contacts"):
            GraspForceOptimizer(bad)
    with pytest.raises(GraspInputError, match="3 contact models"):
        GraspForceOptimizer(2, model=[SOFT, SOFT, SOFT])
    with pytest.raises(GraspInputError, match="contact model"):
        GraspForceOptimizer(2, model="sticky")
    optimizer = GraspForceOptimizer(2)
    with pytest.raises(GraspInputError, match="num_contacts=2"):
        optimizer.solve(Grasp([Contact([HALF, 0, 0], [1, 0, 0])], MU), GRAVITY)
    with pytest.raises(GraspInputError, match="models"):
        optimizer.solve(cube_grasp(model=POINT), GRAVITY)
    with pytest.raises(GraspInputError, match="friction"):
        optimizer.solve_matrix(cube_grasp().grasp_matrix(), GRAVITY, -0.1)
    with pytest.raises(GraspInputError, match="grasp_matrix"):
        optimizer.solve_matrix(np.zeros((6, 7)), GRAVITY, 0.3)
    with pytest.raises(GraspInputError, match="filter matrices"):
        _ = optimizer.filter_matrices
    if not GurobiSolver().available():
        with pytest.raises(GraspInputError, match="not available"):
            GraspForceOptimizer(2, solver="gurobi")


# ---------------------------------------------------------------------------- solvers


def test_osqp_and_clp_take_the_pyramid():
    grasp = cube_grasp()
    osqp = optimize_grasp_forces(grasp, GRAVITY, cone="pyramid", objective="l2", solver="osqp")
    assert osqp.solver_name == "OSQP"
    np.testing.assert_allclose(osqp.normal_forces, PER_FINGER, rtol=1e-6)
    clp = optimize_grasp_forces(
        grasp, GRAVITY, cone="pyramid", objective="normal_sum", solver="clp"
    )
    np.testing.assert_allclose(clp.normal_forces.sum(), 2 * PER_FINGER, rtol=1e-9)


def test_scs_is_status_and_residual_checked():
    grasp = cube_grasp(y=0.004, z=-0.003)
    reference = optimize_grasp_forces(grasp, GRAVITY, objective="l2")
    # Tight SCS tolerances: accepted, and agrees with Clarabel.
    tight = optimize_grasp_forces(
        grasp,
        GRAVITY,
        objective="l2",
        solver="scs",
        solver_options={"eps_abs": 1e-10, "eps_rel": 1e-10},
    )
    assert tight.solver_name == "SCS"
    np.testing.assert_allclose(tight.normal_forces, reference.normal_forces, rtol=1e-5)
    # Three iterations: SCS says "solved inaccurate" (Drake: success) but the answer misses the
    # 1e-6 check. (On the scaled program even eps 1e-1 converges to 4e-8 of the load.)
    with pytest.raises(InaccurateSolutionError, match="violates") as info:
        optimize_grasp_forces(
            grasp, GRAVITY, objective="l2", solver="scs", solver_options={"max_iters": 3}
        )
    assert info.value.solution_result == SolutionResult.kSolutionFound
    assert info.value.equality_residual > 1e-6 or info.value.cone_residual > 1e-6
    # Default SCS: whatever it returns has passed the check.
    try:
        default = optimize_grasp_forces(grasp, GRAVITY, objective="l2", solver="scs")
    except InaccurateSolutionError:
        pass
    else:
        assert default.equality_residual <= 1e-6 * max(1, WEIGHT, default.x.max())


def test_iteration_limit_is_not_returned():
    with pytest.raises(InaccurateSolutionError, match="kIterationLimit") as info:
        optimize_grasp_forces(cube_grasp(), GRAVITY, solver_options={"max_iter": 1})
    assert isinstance(info.value, RuntimeError)
    assert info.value.solution_result == SolutionResult.kIterationLimit


# ---------------------------------------------------------------------------- properties


FACE_NORMALS = np.vstack([np.eye(3), -np.eye(3)])


#: Gamma over the whole range the cube's tests use.
ANY_GAMMA = st.floats(0.0, 0.05)


@st.composite
def random_grasps(draw, max_contacts=3, gammas=ANY_GAMMA):
    """Contacts on distinct faces of the cube (random point, tilted normal, random tangent
    frame, mixed models), random mu,
    gamma (from ``gammas``) and centre of mass, and a wrench of gravity plus a random
    disturbance."""
    n = draw(st.integers(2, max_contacts))
    faces = draw(st.permutations(range(6)))[:n]
    if n == 2:  # two fingers on opposite faces (adjacent faces are rarely feasible)
        faces = [faces[0], (faces[0] + 3) % 6]
    contacts = []
    for face in faces:
        normal = FACE_NORMALS[face]
        u, v = draw(st.floats(-0.02, 0.02)), draw(st.floats(-0.02, 0.02))
        position = HALF * normal + u * np.roll(normal, 1) + v * np.roll(normal, 2)
        tilt = draw(st.floats(-0.3, 0.3))
        model = draw(st.sampled_from([SOFT, SOFT, POINT]))
        angle = draw(st.floats(0, 2 * math.pi))
        tangent = math.cos(angle) * np.roll(normal, 1) + math.sin(angle) * np.roll(normal, 2)
        contacts.append(Contact(position, normal + tilt * np.roll(normal, 1), model, tangent))
    mu = draw(st.floats(0.2, 1.0))
    gamma = draw(gammas)
    com = [draw(st.floats(-0.005, 0.005)) for _ in range(3)]
    disturbance = [draw(st.floats(-3, 3)) for _ in range(3)] + [
        draw(st.floats(-0.05, 0.05)) for _ in range(3)
    ]
    return Grasp(contacts, mu, gamma, com), GRAVITY + np.array(disturbance)


#: Gamma either 0 or at least 1e-3 m, for comparisons to 1e-5: a soft finger whose torsional
#: friction is ~1e-7 m and must carry a moment needs forces ~1e6 x the load, where two
#: interior-point solvers agree to about 3e-4 (the optimiser's own tests check that regime).
CONDITIONED_GAMMAS = st.one_of(st.just(0.0), st.floats(1e-3, 0.05))


def cvxpy_optimum(grasp: Grasp, wrench, cone: str, objective: str, edges: int = 32):
    """The same problem written independently in cvxpy (solved by Clarabel).

    Forces are rebuilt from normals and tangents (not the grasp matrix), and the pyramid
    is the facet form <f_t, m_j> <= mu cos(pi/s) f_n instead of f = F alpha.
    Returns the optimal value or None if infeasible.
    """
    import cvxpy as cp  # imported when used: it costs a second at collection

    force, torque, cost_terms, linear, normal_sum, constraints = 0, 0, [], [], 0, []
    mid = 2 * np.pi * (np.arange(edges) + 0.5) / edges
    facets = np.column_stack([np.cos(mid), np.sin(mid)])
    for contact in grasp.contacts:
        n = contact.normal
        t1 = contact.tangent
        t2 = np.cross(-n, t1)
        r = contact.position - grasp.center_of_mass
        k = contact.num_components
        f = cp.Variable(k)
        constraints.append(f[0] >= 0)
        direction = f[0] * (-n)
        if k >= 3:
            direction = direction + f[1] * t1 + f[2] * t2
            if cone == "lorentz":
                constraints.append(cp.SOC(grasp.friction * f[0], f[1:3]))
            else:
                constraints.append(
                    facets @ f[1:3] <= grasp.friction * math.cos(math.pi / edges) * f[0]
                )
        moment = cp.hstack(
            [
                r[1] * direction[2] - r[2] * direction[1],
                r[2] * direction[0] - r[0] * direction[2],
                r[0] * direction[1] - r[1] * direction[0],
            ]
        )
        if k == 4:
            constraints.append(cp.abs(f[3]) <= grasp.torsional_friction * f[0])
            moment = moment - f[3] * n
        force, torque = force + direction, torque + moment
        cost_terms.append(cp.sum_squares(f))
        linear.append(cp.sum(f))
        normal_sum = normal_sum + f[0]
    constraints += [force == -wrench[:3], torque == -wrench[3:]]
    expression = {
        "seed": 0.5 * sum(cost_terms) + sum(linear),
        "l2": 0.5 * sum(cost_terms),
        "normal_sum": normal_sum,
    }[objective]
    problem = cp.Problem(cp.Minimize(expression), constraints)
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:  # Clarabel gave up on a degenerate program: no optimum
        return None
    if problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.USER_LIMIT):
        # infeasible, or Clarabel's iteration limit on a degenerate program (two point
        # contacts whose line misses the centre of mass under a pure weight): no optimum
        return None
    assert problem.status == cp.OPTIMAL, problem.status
    return problem.value


def _two_points_off_the_centre(second_tangent=(0.0, -1.0, 0.0), second_offset=-0.015625):
    """Two point contacts (no torsion) on opposite faces whose line misses the centre of
    mass, under a pure weight: nothing balances the weight's moment about that line, so it
    is infeasible; both Clarabel programs may stop at their iteration limit instead (the
    cases a CI run's search shrank to)."""
    point = ContactModel.POINT_WITH_FRICTION
    contacts = (
        Contact(np.array([HALF, 0.015625, 0.0]), np.array([1.0, 0, 0]), point, [0, 1.0, 0]),
        Contact(
            np.array([-HALF, 0.0, second_offset]),
            np.array([-1.0, 0, 0]),
            point,
            np.asarray(second_tangent, float),
        ),
    )
    return Grasp(contacts, 1.0, 0.0, [0.0, 0.0, 0.0]), np.array([0, 0, -19.62, 0, 0, 0.0])


@pytest.mark.slow
@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(
    case=random_grasps(4, CONDITIONED_GAMMAS),
    objective=st.sampled_from(["seed", "l2", "normal_sum"]),
)
@example(case=_two_points_off_the_centre(), objective="seed")
@example(
    case=_two_points_off_the_centre((0.0, -0.99987793, -0.01562436), 0.0), objective="normal_sum"
)
def test_agrees_with_independent_cvxpy_formulation(cone, case, objective):
    grasp, wrench = case
    expected = cvxpy_optimum(grasp, wrench, cone, objective, edges=8)
    try:
        solution = optimize_grasp_forces(grasp, wrench, cone=cone, objective=objective, edges=8)
    except (InfeasibleGraspError, InaccurateSolutionError):
        # a refusal (no forces, or none it could verify) only where the independent
        # formulation found no optimum either
        assert expected is None
        return
    if expected is None:
        # cvxpy's unscaled program gives up where the forces must be ~1e10 x the load (gamma
        # ~1e-12 carrying a moment): the scaled program solves it; check that answer by hand.
        f = solution.stacked_forces
        top = max(np.abs(wrench).max(), np.abs(f).max())
        assert np.abs(grasp.grasp_matrix() @ f + wrench).max() <= 1e-6 * top
        assert solution.cone_residual <= 1e-6 * top
        assert top > 1e6 * np.abs(wrench).max()
        return
    assert solution.objective_value == pytest.approx(expected, rel=1e-5, abs=1e-5)


@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
@FAST
@given(case=random_grasps(max_contacts=4), objective=st.sampled_from(["seed", "l2"]))
def test_solutions_satisfy_every_constraint(cone, case, objective):
    grasp, wrench = case
    try:
        solution = optimize_grasp_forces(grasp, wrench, cone=cone, objective=objective, edges=6)
    except InfeasibleGraspError:
        return
    tol = 1e-6 * max(1.0, np.abs(wrench).max(), np.abs(solution.x).max())
    # Equilibrium, checked with the generic grasp matrix and with per-contact wrenches.
    np.testing.assert_allclose(grasp.grasp_matrix() @ solution.stacked_forces, -wrench, atol=tol)
    total = sum(c.wrench(f, grasp.center_of_mass) for c, f in zip(grasp.contacts, solution.forces))
    np.testing.assert_allclose(total, -wrench, atol=tol)
    mu, gamma = grasp.friction, grasp.torsional_friction
    if cone == "lorentz":
        violations = [cone_violation(f, mu, gamma) for f in solution.forces]
    else:
        violations = [pyramid_violation(f, mu, 6, gamma) for f in solution.forces]
        # Pyramid forces are also inside the exact cone (inscribed).
        assert max(cone_violation(f, mu, gamma) for f in solution.forces) <= tol
    assert max(violations) <= tol
    assert solution.cone_residual >= max(violations) - 1e-15
    if cone == "lorentz":
        assert solution.cone_residual == pytest.approx(max(violations), abs=1e-15)


# ---------------------------------------------------------------------------- reuse


@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
def test_optimizer_resolve_equals_one_shot(cone):
    """One optimizer, many grasps with mu and gamma changing between solves."""
    optimizer = GraspForceOptimizer(2, cone=cone, edges=12, objective="seed")
    rng = np.random.default_rng(7)
    feasible = 0
    for _ in range(30):
        y, z = rng.uniform(-0.003, 0.003, 2)
        grasp = cube_grasp(
            y=y, z=z, friction=rng.choice([0.3, 0.5, 0.8]), gamma=rng.choice([0.01, 0.02])
        )
        wrench = GRAVITY + np.concatenate([rng.normal(0, 2, 3), rng.normal(0, 0.005, 3)])
        try:
            reused = optimizer.solve(grasp, wrench)
        except InfeasibleGraspError:
            with pytest.raises(InfeasibleGraspError):
                optimize_grasp_forces(grasp, wrench, cone=cone, edges=12)
            continue
        feasible += 1
        fresh = optimize_grasp_forces(grasp, wrench, cone=cone, edges=12)
        np.testing.assert_allclose(reused.x, fresh.x, rtol=1e-12, atol=1e-12)
        assert reused.objective_value == pytest.approx(fresh.objective_value, rel=1e-12)
    assert feasible >= 20


def test_solve_matrix_equals_solve():
    grasp = cube_grasp(y=0.003)
    optimizer = GraspForceOptimizer(2, objective="l2")
    a = optimizer.solve(grasp, GRAVITY)
    b = optimizer.solve_matrix(grasp.grasp_matrix(), GRAVITY, MU, GAMMA)
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)


@pytest.mark.slow
@FAST
@given(
    case=random_grasps(3),
    angles=st.lists(st.floats(0, 2 * math.pi), min_size=3, max_size=3),
    objective=st.sampled_from(["l2", "normal_sum"]),
)
def test_exact_cone_is_invariant_to_tangent_frames(case, angles, objective):
    """Rotating the tangent frames about the normals changes the components but not the
    physics: the same optimal value, normal forces and world-frame contact wrenches."""
    grasp, wrench = case
    rotated = Grasp(
        [
            Contact(
                c.position,
                c.normal,
                c.model,
                math.cos(a) * c.tangent + math.sin(a) * np.cross(-c.normal, c.tangent),
            )
            for c, a in zip(grasp.contacts, angles)
        ],
        grasp.friction,
        grasp.torsional_friction,
        grasp.center_of_mass,
    )
    try:
        a = optimize_grasp_forces(grasp, wrench, objective=objective)
    except InfeasibleGraspError:
        with pytest.raises(InfeasibleGraspError):
            optimize_grasp_forces(rotated, wrench, objective=objective)
        return
    b = optimize_grasp_forces(rotated, wrench, objective=objective)
    assert b.objective_value == pytest.approx(a.objective_value, rel=1e-6, abs=1e-6)
    if objective == "l2":  # strictly convex: unique forces
        scale = max(1.0, np.abs(a.x).max())
        np.testing.assert_allclose(b.normal_forces, a.normal_forces, atol=1e-5 * scale)
        for c1, c2, f1, f2 in zip(grasp.contacts, rotated.contacts, a.forces, b.forces):
            np.testing.assert_allclose(c2.wrench(f2), c1.wrench(f1), atol=1e-5 * scale)


@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
def test_zero_friction_degenerate_cone_still_solves(cone):
    """mu = 0: the cone degenerates to the ray f_t = 0 (no interior); a pure push along
    -x on the object (w_ext = +5 N x) is carried by the right finger's normal force alone."""
    grasp = cube_grasp(friction=0.0, gamma=0.0)
    solution = optimize_grasp_forces(grasp, [5.0, 0, 0, 0, 0, 0], cone=cone, objective="l2")
    np.testing.assert_allclose(solution.normal_forces, [5.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(solution.stacked_forces[[1, 2, 5, 6]], 0.0, atol=1e-6)


def test_program_is_built_once_and_coefficients_follow_the_grasp():
    optimizer = GraspForceOptimizer(2, cone="lorentz")
    prog = optimizer.prog
    counts = len(prog.GetAllConstraints()), len(prog.GetAllCosts()), prog.num_vars()
    for mu, gamma in [(0.33, 0.2), (0.7, 0.01), (0.5, 0.05)]:
        grasp = cube_grasp(y=0.001, friction=mu, gamma=gamma)
        optimizer.solve(grasp, GRAVITY)
        assert optimizer.prog is prog
        assert (len(prog.GetAllConstraints()), len(prog.GetAllCosts()), prog.num_vars()) == counts
        for binding in prog.lorentz_cone_constraints():
            np.testing.assert_array_equal(binding.evaluator().A().toarray(), np.diag([mu, 1, 1]))
        (torsion,) = prog.linear_constraints()
        np.testing.assert_array_equal(
            torsion.evaluator().GetDenseA(),
            [[gamma, -1, 0, 0], [gamma, 1, 0, 0], [0, 0, gamma, -1], [0, 0, gamma, 1]],
        )
        (equilibrium,) = prog.linear_equality_constraints()
        np.testing.assert_array_equal(equilibrium.evaluator().GetDenseA(), grasp.grasp_matrix())
        # Outside the load window (issue 9) the program is rescaled: 1e4 m g = 196,200 N in
        # units of F = 2^18 N (the power of two above it); the cube's lever arms (0.025 m)
        # are inside the length window, so G itself is unchanged.
        optimizer.solve(grasp, 1e4 * GRAVITY)
        (equilibrium,) = prog.linear_equality_constraints()
        np.testing.assert_array_equal(equilibrium.evaluator().GetDenseA(), grasp.grasp_matrix())
        np.testing.assert_array_equal(equilibrium.evaluator().upper_bound(), -1e4 * GRAVITY / 2**18)
        optimizer.solve(grasp, GRAVITY)
    pyramid = GraspForceOptimizer(2, cone="pyramid", edges=5)
    pyramid.solve(cube_grasp(friction=0.6), GRAVITY)
    t_matrix, w_matrix, n_matrix = pyramid.filter_matrices
    cone_rows = [
        b
        for b in pyramid.prog.linear_equality_constraints()
        if len(b.variables()) == 8 + 2 * 5  # [f_c; alpha_c], not the equilibrium (f_c)
    ]
    (cone_equality,) = cone_rows
    np.testing.assert_allclose(
        cone_equality.evaluator().GetDenseA(),
        n_matrix @ t_matrix - pyramid_matrix(0.6, 5, 2) @ w_matrix,  # N T - F W (4.25)
    )


# ------------------------------------------------------------------ issue 9: scale


@pytest.mark.parametrize("objective", ["seed", "l2", "normal_sum"])
@pytest.mark.parametrize("cone", ["lorentz", "pyramid"])
def test_feasible_and_relatively_balanced_from_1e_minus_10_to_1e4_times_the_weight(cone, objective):
    """The centred cube under s m g for s = 1e-10 ... 1e4 (issue 9: 1e4 was "infeasible" with
    the default objective, 1e-10 left 47 % of the load unbalanced under the old 1e-6 N floor).

    By hand: x-equilibrium gives f_n1 = f_n2 and the vertical load needs mu (f_n1 + f_n2) >=
    s m g, so f_n >= s m g / (2 mu) for any admissible force, with equality for "l2" and
    "normal_sum" (objective values s^2 (f_n^2 + (m g / 2)^2) and 2 s f_n at s = 1)."""
    grasp = cube_grasp()
    optimizer = GraspForceOptimizer(2, cone=cone, objective=objective)
    for s in [1e-10, 1e-7, 1e-3, 1.0, 1e2, 1e4]:
        wrench = s * GRAVITY
        solution = optimizer.solve(grasp, wrench)
        f = solution.stacked_forces
        load = s * WEIGHT
        assert np.abs(grasp.grasp_matrix() @ f + wrench).max() <= 1e-6 * load
        assert solution.equality_residual <= 1e-6 * load
        assert solution.cone_residual <= 1e-6 * load
        assert solution.normal_forces.min() >= s * PER_FINGER * (1 - 1e-6)
        if objective != "seed":
            np.testing.assert_allclose(solution.normal_forces, s * PER_FINGER, rtol=1e-6)
        if objective == "l2":
            expected = s * s * (PER_FINGER**2 + (WEIGHT / 2) ** 2)
            assert solution.objective_value == pytest.approx(expected, rel=1e-6)
        if objective == "normal_sum":
            assert solution.objective_value == pytest.approx(2 * s * PER_FINGER, rel=1e-6)
        one_shot = optimize_grasp_forces(grasp, wrench, cone=cone, objective=objective)
        np.testing.assert_allclose(one_shot.normal_forces, solution.normal_forces, rtol=1e-6)


@pytest.mark.parametrize("size", [1e-4, 1.0, 100.0])
def test_lengths_are_scaled_too(size):
    """The same grasp on a cube of edge 2 a for a = 1e-4, 1, 100 m (a torque load of m g a / 2
    about x on top of the weight). By hand, with gamma = 0.2 a (torsion is a length), the
    normal forces do not depend on a: the l2 optimum scales as the moment arm does."""
    forces = []
    for a in (size, 0.025):
        contacts = [Contact([a, 0, 0], [1, 0, 0]), Contact([-a, 0, 0], [-1, 0, 0])]
        grasp = Grasp(contacts, MU, 0.2 * a / 0.025)
        wrench = np.array([0, 0, -WEIGHT, 0.5 * WEIGHT * a, 0, 0])
        solution = optimize_grasp_forces(grasp, wrench, objective="normal_sum")
        residual = grasp.grasp_matrix() @ solution.stacked_forces + wrench
        assert np.abs(residual[:3]).max() <= 1e-6 * WEIGHT
        assert np.abs(residual[3:]).max() <= 1e-6 * WEIGHT * a
        forces.append(solution.normal_forces)
    np.testing.assert_allclose(forces[0], forces[1], rtol=1e-6)


def test_zero_wrench_gives_zero_l2_forces():
    # No load: the force unit is 1 N, so the interior-point answer is 0 to about 1e-4 N (the
    # f_n >= 0 bound is active, see the module docstring).
    solution = optimize_grasp_forces(cube_grasp(), np.zeros(6), objective="l2")
    np.testing.assert_allclose(solution.stacked_forces, 0.0, atol=1e-4)
