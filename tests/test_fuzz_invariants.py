"""The audit's math reproducers (issue 20, items 9-11) and a small deterministic slice of the
cross-function invariants of tests/fuzz_invariants.py (the benchmark runs thousands).

The numbered grasps are those the seeded fuzzer found on the code before the fix
(``random_grasp(np.random.default_rng([0, i]))``), with what that code did to them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fuzz_invariants import (
    check_grasp,
    cvxpy_force_feasible,
    cvxpy_margin,
    moment_arm,
    random_grasp,
    random_wrench,
    relative_residuals,
    scaled,
)

import drake_grasp as dg
from drake_grasp.errors import InaccurateSolutionError, InfeasibleGraspError, UndecidableGraspError
from drake_grasp.mechanics.quality import force_closure_margin


def _case(i: int):
    rng = np.random.default_rng([0, i])
    grasp = random_grasp(rng)
    return grasp, random_wrench(rng, moment_arm(grasp))


# ----------------------------------------------------------------------------- item 9


@pytest.mark.parametrize(("i", "factor"), [(134, 1.0), (107, 1e6)])
def test_force_closure_never_raises_an_untyped_linprog_failure(i, factor):
    """Before: ``RuntimeError: linprog failed`` (HiGHS status 15 on five nearly coincident
    point contacts 900 m out; status 10 "unbounded" on the 3-finger grasp scaled to 7.8e8 m)."""
    grasp = scaled(_case(i)[0], factor)
    try:
        verdict = dg.is_force_closure(grasp)
    except UndecidableGraspError:
        return
    margin = cvxpy_margin(grasp)
    assert verdict == (margin > 0.0), margin


# ----------------------------------------------------------------------------- item 11


def test_five_fingers_at_five_nanometres_are_force_closure_at_every_scale():
    """Before: False at L = 5e-9 m and True scaled by 1e6, with epsilon = 0.27 (> 1e-6, which
    the docstring says implies force closure) in both; cvxpy's margin is 0.128."""
    grasp = _case(74)[0]
    assert moment_arm(grasp) < 1e-8
    assert dg.epsilon_metric(grasp) > 0.2
    for factor in (1e-3, 1.0, 1e6, 1e9):
        assert dg.is_force_closure(scaled(grasp, factor)) is True
    assert cvxpy_margin(grasp) == pytest.approx(0.12839, abs=1e-4)
    margin = force_closure_margin(grasp)
    assert margin.lower == pytest.approx(cvxpy_margin(grasp), abs=1e-6)


@pytest.mark.parametrize("length", [1e-9, 1e-6, 1e-3, 1.0, 1e3])
def test_the_margin_is_the_same_in_every_length_unit(length):
    """Three soft fingers 120 degrees apart on a circle of radius L, pushing inwards with
    mu = 0.5, gamma = 0.1 L: every length scales, so t* (a fraction of the normal force)
    must not change."""
    angles = 2 * np.pi * np.arange(3) / 3
    directions = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    contacts = [dg.Contact(length * d, d) for d in directions]
    grasp = dg.Grasp(contacts, 0.5, 0.1 * length)
    reference = dg.Grasp([dg.Contact(d, d) for d in directions], 0.5, 0.1)
    assert dg.is_force_closure(grasp) is dg.is_force_closure(reference) is True
    bounds, expected = force_closure_margin(grasp), force_closure_margin(reference)
    assert bounds.lower == pytest.approx(expected.lower, abs=1e-9)
    assert bounds.upper == pytest.approx(expected.upper, abs=1e-9)
    # The certifying internal force scales as the grasp does: torsions are lengths x forces.
    np.testing.assert_allclose(bounds.forces[3::4] / length, expected.forces[3::4], atol=1e-9)
    assert np.abs(grasp.grasp_matrix() @ bounds.forces).max() <= 1e-9 * max(1.0, length)


def test_a_nearly_singular_force_closure_grasp_is_undecidable_not_true():
    """Before: True, while the force program (Drake's and cvxpy's alike) called a random
    wrench infeasible: sigma_6 / sigma_1 of the normalised G is 1.7e-11, so a unit wrench
    needs forces of about 1e11 x the load. Now a typed 'cannot decide'."""
    grasp, wrench = _case(202)
    with pytest.raises(UndecidableGraspError, match="nearly singular") as caught:
        dg.is_force_closure(grasp)
    assert caught.value.conditioning < 1e-9
    assert caught.value.lower > 1e-7  # the margin itself is certified: the rank is the trouble
    assert cvxpy_force_feasible(grasp, wrench) is False


# ----------------------------------------------------------------------------- item 10


def test_a_feasible_qp_reported_infeasible_is_now_solved():
    """Before: InfeasibleGraspError with "seed" and "l2" (Clarabel, the forces about 240 x
    the 682 N load with the force unit left at 1 N) on a force-closure grasp whose "normal_sum"
    program and cvxpy both find forces."""
    grasp, wrench = _case(73)
    assert dg.is_force_closure(grasp) is True
    assert cvxpy_force_feasible(grasp, wrench) is True
    for objective in ("seed", "l2", "normal_sum"):
        solution = dg.optimize_grasp_forces(grasp, wrench, objective=objective)
        equality, cone = relative_residuals(grasp, solution, wrench)
        assert equality <= 1e-6 and cone <= 1e-6
        assert solution.relative_residual <= 1e-6


def test_a_solution_off_by_a_third_of_the_load_is_refused():
    """Before: kSolutionFound with G f missing -w by 0.34 of |w| (forces of 3e8 N against a
    0.06 N load; the old check was relative to the forces). cvxpy: infeasible."""
    grasp, wrench = _case(131)
    assert cvxpy_force_feasible(grasp, wrench) is False
    for objective in ("seed", "l2", "normal_sum"):
        with pytest.raises((InaccurateSolutionError, InfeasibleGraspError)):
            dg.optimize_grasp_forces(grasp, wrench, objective=objective)


def test_the_reported_relative_residual_is_the_independent_one():
    grasp, wrench = _case(74)
    optimizer = dg.GraspForceOptimizer(5, objective="normal_sum")
    solution = optimizer.solve(grasp, wrench)
    equality, cone = relative_residuals(grasp, solution, wrench)
    assert solution.relative_residual == pytest.approx(max(equality, cone), rel=1e-6, abs=1e-15)
    assert solution.relative_residual <= 1e-6


# ----------------------------------------------------------------------------- the slice


@pytest.mark.slow
@pytest.mark.parametrize("block", range(4))
def test_invariants_hold_on_a_deterministic_slice(block):
    """40 fuzzed grasps (seeds [20, 0..39]): no untyped error, no silent non-finite value,
    no contradiction between force closure, epsilon, the force program and cvxpy."""
    optimizers: dict = {}
    bad = []
    for i in range(10 * block, 10 * block + 10):
        rng = np.random.default_rng([20, i])
        grasp = random_grasp(rng)
        for outcome in check_grasp(grasp, rng, optimizers):
            if not (outcome in ("ok", "typed") or outcome.startswith("note:")):
                bad.append((i, outcome))
    assert not bad


def test_undecidable_is_typed_and_exported():
    assert issubclass(UndecidableGraspError, RuntimeError)
    error = UndecidableGraspError("x", 0.1, 0.2, 1e-12, "why")
    assert (error.lower, error.upper, error.conditioning, error.reason) == (0.1, 0.2, 1e-12, "why")
    assert math.isnan(UndecidableGraspError("x").lower)
