"""Benchmark: force optimisation of random two-soft-finger cube grasps under gravity.

Runs, in ONE process and on the same grasps:

* ``GraspForceOptimizer.solve`` (program built once, coefficients updated per grasp);
* the one-shot ``optimize_grasp_forces`` (build + solve per grasp);
* the same SOCP in cvxpy + Clarabel, both built once with Parameters (DPP) and rebuilt per
  grasp (the usual way cvxpy is called);
* the floor: Clarabel's own solve time (``solve_time`` reported through Drake's solver
  details), and the clarabel Python package called directly on the same conic data
  (setup + solve per grasp).

Per-grasp times are CPU time of this process (``time.process_time``; the machine is shared,
so wall time is also printed), and every result is reported as a ratio against a baseline
measured in the same run. The section ``## force_optimization`` of RESULTS.md is replaced
(or appended) with the numbers.

Usage: ``python benchmarks/perf/force_solve.py [--n 1000] [--cvxpy-n 200]
[--no-write]``
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

from drake_grasp.errors import InfeasibleGraspError
from drake_grasp.force.optimizer import GraspForceOptimizer, optimize_grasp_forces
from drake_grasp.mechanics.contact import Contact
from drake_grasp.mechanics.grasp import Grasp

SECTION = "## force_optimization"
MASS, G_ACC, MU, GAMMA, HALF = 2.0, 9.81, 0.33, 0.2, 0.025
GRAVITY = np.array([0.0, 0.0, -MASS * G_ACC, 0.0, 0.0, 0.0])


def random_grasps(n: int, seed: int = 0) -> list[Grasp]:
    """Two soft fingers on opposite faces (+-x), contact points uniform within 4 mm of the
    face centres, random tangent frames; mu = 0.33, gamma = 0.2 (thesis chapter 5)."""
    rng = np.random.default_rng(seed)
    grasps = []
    for _ in range(n):
        contacts = []
        for side in (1.0, -1.0):
            y, z = rng.uniform(-0.004, 0.004, 2)
            angle = rng.uniform(0, 2 * math.pi)
            tangent = [0.0, math.cos(angle), math.sin(angle)]
            contacts.append(Contact([side * HALF, y, z], [side, 0.0, 0.0], tangent=tangent))
        grasps.append(Grasp(contacts, MU, GAMMA))
    return grasps


def timed(function, items, repeat: int = 1):
    """Run function on every item, ``repeat`` times; return (outputs of the last pass,
    best CPU seconds, best wall seconds) -- the best pass is the least disturbed by the
    other processes sharing the machine."""
    best_cpu = best_wall = math.inf
    for _ in range(repeat):
        outputs = []
        cpu, wall = time.process_time(), time.perf_counter()
        for item in items:
            outputs.append(function(item))
        best_cpu = min(best_cpu, time.process_time() - cpu)
        best_wall = min(best_wall, time.perf_counter() - wall)
    return outputs, best_cpu, best_wall


def drake_optimizer_run(grasps, repeat, **optimizer_options):
    """Time GraspForceOptimizer.solve (built once, warmed up) over the grasps."""
    optimizer = GraspForceOptimizer(2, **optimizer_options)
    optimizer.solve(grasps[0], GRAVITY)  # warm-up

    def solve(grasp):
        try:
            return optimizer.solve(grasp, GRAVITY)
        except InfeasibleGraspError:
            return None

    return timed(solve, grasps, repeat)


def drake_solve_only_run(grasps, repeat):
    """Only what Drake does per grasp: UpdateCoefficients + Solve on the optimizer's own
    program (private attributes, for this breakdown only); G is precomputed."""
    optimizer = GraspForceOptimizer(2)
    optimizer.solve(grasps[0], GRAVITY)
    matrices = [grasp.grasp_matrix() for grasp in grasps]
    equality, solver = optimizer._equilibrium, optimizer._solver
    prog, options, result = optimizer._prog, optimizer._options, optimizer._result
    minus_w = -GRAVITY

    def solve(g_matrix):
        equality.UpdateCoefficients(g_matrix, minus_w)
        solver.Solve(prog, None, options, result)
        return result.get_optimal_cost() if result.is_success() else None

    return timed(solve, matrices, repeat)


def drake_one_shot_run(grasps, repeat):
    def solve(grasp):
        try:
            return optimize_grasp_forces(grasp, GRAVITY)
        except InfeasibleGraspError:
            return None

    solve(grasps[0])
    return timed(solve, grasps, repeat)


def _socp(g_param_or_matrix, w):
    f = cp.Variable(8)
    constraints = [g_param_or_matrix @ f == -w]
    for i in (0, 4):
        constraints += [
            f[i] >= 0,
            cp.SOC(MU * f[i], f[i + 1 : i + 3]),
            cp.abs(f[i + 3]) <= GAMMA * f[i],
        ]
    return cp.Problem(cp.Minimize(0.5 * cp.sum_squares(f) + cp.sum(f)), constraints)


def cvxpy_parametrized_run(grasps):
    g_param = cp.Parameter((6, 8))
    problem = _socp(g_param, GRAVITY)

    def solve(grasp):
        g_param.value = grasp.grasp_matrix()
        problem.solve(solver=cp.CLARABEL)
        return problem.value if problem.status == cp.OPTIMAL else None

    solve(grasps[0])
    return timed(solve, grasps)


def cvxpy_rebuilt_run(grasps):
    def solve(grasp):
        problem = _socp(grasp.grasp_matrix(), GRAVITY)
        problem.solve(solver=cp.CLARABEL)
        return problem.value if problem.status == cp.OPTIMAL else None

    solve(grasps[0])
    return timed(solve, grasps)


def _clarabel_data():
    """The SOCP in clarabel's form A x + s = b, s in K (K = zero, nonnegative, 2 SOCs);
    the G block of A is a dense 6 x 8 pattern so data updates keep the sparsity."""
    p_matrix = sp.identity(8, format="csc")
    q = np.ones(8)
    cone_rows = np.zeros((6, 8))  # s = (mu fn, ft1, ft2) for both fingers
    nonneg_rows = np.zeros((6, 8))  # fn >= 0, gamma fn -+ tau >= 0 for both fingers
    for k, i in enumerate((0, 4)):
        cone_rows[3 * k : 3 * k + 3, i : i + 3] = -np.diag([MU, 1.0, 1.0])
        nonneg_rows[3 * k, i] = -1.0
        nonneg_rows[3 * k + 1, [i, i + 3]] = [-GAMMA, 1.0]
        nonneg_rows[3 * k + 2, [i, i + 3]] = [-GAMMA, -1.0]
    b = np.concatenate([-GRAVITY, np.zeros(12)])
    cones = [
        clarabel.ZeroConeT(6),
        clarabel.NonnegativeConeT(6),
        clarabel.SecondOrderConeT(3),
        clarabel.SecondOrderConeT(3),
    ]
    pattern = sp.csc_matrix(np.vstack([np.ones((6, 8)), nonneg_rows, cone_rows]))
    rows = pattern.indices
    cols = np.repeat(np.arange(8), np.diff(pattern.indptr))
    lower = np.vstack([nonneg_rows, cone_rows])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False  # required for data updates

    def a_values(grasp):
        return np.vstack([grasp.grasp_matrix(), lower])[rows, cols]

    return p_matrix, q, pattern, b, cones, settings, a_values


def clarabel_setup_and_solve_run(grasps, repeat):
    """The clarabel package directly, a new solver (setup + solve) per grasp."""
    p_matrix, q, pattern, b, cones, settings, a_values = _clarabel_data()

    def solve(grasp):
        a_matrix = sp.csc_matrix((a_values(grasp), pattern.indices, pattern.indptr))
        solution = clarabel.DefaultSolver(p_matrix, q, a_matrix, b, cones, settings).solve()
        return solution.obj_val if str(solution.status) == "Solved" else None

    solve(grasps[0])
    return timed(solve, grasps, repeat)


def clarabel_floor_run(grasps, repeat):
    """The floor: one clarabel solver, ``update(A=...)`` per grasp, CPU time of
    ``solve()`` alone summed (the data preparation is not counted)."""
    p_matrix, q, pattern, b, cones, settings, a_values = _clarabel_data()
    solver = clarabel.DefaultSolver(p_matrix, q, pattern, b, cones, settings)
    values = [a_values(grasp) for grasp in grasps]
    best, outputs = math.inf, []
    for _ in range(repeat):
        total, outputs = 0.0, []
        for data in values:
            solver.update(A=data)
            start = time.process_time()
            solution = solver.solve()
            total += time.process_time() - start
            outputs.append(solution.obj_val if str(solution.status) == "Solved" else None)
        best = min(best, total)
    return outputs, best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="number of grasps (default 1000)")
    parser.add_argument("--cvxpy-n", type=int, default=200, help="grasps for the cvxpy runs")
    parser.add_argument("--repeat", type=int, default=3, help="passes; the best is kept")
    parser.add_argument("--no-write", action="store_true", help="do not touch RESULTS.md")
    args, _ = parser.parse_known_args(argv)
    grasps = random_grasps(args.n)
    cvx_grasps = grasps[: min(args.n, args.cvxpy_n)]
    n, n_cvx, repeat = len(grasps), len(cvx_grasps), max(1, args.repeat)

    reused, cpu_reused, wall_reused = drake_optimizer_run(grasps, repeat)
    bare, cpu_bare, wall_bare = drake_solve_only_run(grasps, repeat)
    _, cpu_pyr, wall_pyr = drake_optimizer_run(grasps, repeat, cone="pyramid", edges=32)
    shot, cpu_shot, wall_shot = drake_one_shot_run(grasps, repeat)
    setup, cpu_setup, wall_setup = clarabel_setup_and_solve_run(grasps, repeat)
    floor_values, cpu_floor = clarabel_floor_run(grasps, repeat)
    cvx_par, cpu_par, wall_par = cvxpy_parametrized_run(cvx_grasps)
    cvx_new, cpu_new, wall_new = cvxpy_rebuilt_run(cvx_grasps)
    _, cpu_gm, _ = timed(lambda grasp: grasp.grasp_matrix(), grasps, repeat)

    # Same answers everywhere (feasibility and optimal value).
    feasible = [s is not None for s in reused]
    for other in (shot, bare, setup, floor_values):
        assert feasible == [v is not None for v in other]
    for other in (cvx_par, cvx_new):
        assert feasible[:n_cvx] == [v is not None for v in other]
    values = np.array([s.objective_value for s in reused if s is not None])
    np.testing.assert_allclose(values, [v for v in floor_values if v is not None], rtol=1e-6)
    np.testing.assert_allclose(
        values[: sum(feasible[:n_cvx])], [v for v in cvx_par if v is not None], rtol=1e-5
    )
    n_ok = int(sum(feasible))

    us = 1e6
    floor = cpu_floor / n
    entries = [
        ("GraspForceOptimizer.solve", cpu_reused / n, wall_reused / n),
        ("optimize_grasp_forces (one-shot: build + solve)", cpu_shot / n, wall_shot / n),
        ("Drake UpdateCoefficients + Solve only (no Python checks)", cpu_bare / n, wall_bare / n),
        ("GraspForceOptimizer.solve, pyramid s = 32 (QP)", cpu_pyr / n, wall_pyr / n),
        ("clarabel package, new solver per grasp (setup + solve)", cpu_setup / n, wall_setup / n),
        ("clarabel package, update(A) + solve(): solve() only = FLOOR", floor, math.nan),
        ("cvxpy + Clarabel, Parameters (DPP), re-solved", cpu_par / n_cvx, wall_par / n_cvx),
        ("cvxpy + Clarabel, problem rebuilt per grasp", cpu_new / n_cvx, wall_new / n_cvx),
    ]
    base = cpu_reused / n
    rows = [
        "| method | CPU us/grasp | wall us/grasp | / GraspForceOptimizer | / floor |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, cpu, wall in entries:
        wall_text = "" if math.isnan(wall) else f"{wall * us:.0f}"
        rows.append(
            f"| {name} | {cpu * us:.0f} | {wall_text} | {cpu / base:.2f} | {cpu / floor:.2f} |"
        )
    load = ", ".join(f"{value:.1f}" for value in os.getloadavg())
    drake_overhead = (cpu_bare / n - floor) * us
    python_overhead = (cpu_reused - cpu_bare) / n * us
    verdict = (
        "it is what stands between this and 5,000 grasps/s"
        if base > 200e-6
        else "the total stays within the 5,000 grasps/s target"
    )
    text = f"""{SECTION}

CPython {platform.python_version()}; one process, one thread; best of
{repeat} passes, CPU time of this process). {n} random two-soft-finger cube grasps under
gravity (contacts within 4 mm of the +-x face centres, random tangent frames, mu = 0.33,
gamma = 0.2, exact Lorentz cones, "seed" objective): {n_ok} feasible, {n - n_ok} infeasible,
the same verdict from every method; optimal values agree with the raw clarabel solve to
1e-6 and with cvxpy to 1e-5. cvxpy timed on the first {n_cvx} grasps, one pass.

{chr(10).join(rows)}

Against the targets (ratios within this run):

* cvxpy + Clarabel: {cpu_new / n_cvx / base:.1f}x slower than GraspForceOptimizer when
  rebuilt per grasp, {cpu_par / n_cvx / base:.1f}x with Parameters (target >= 100x).
* raw solver: GraspForceOptimizer.solve = {base / floor:.2f}x the floor (target <= 1.2x).
* throughput: {1 / base:.0f} grasps/s on one core (target >= 5,000).

Where the time goes (per grasp, CPU): the floor -- Clarabel's interior-point iterations on
this 8-variable SOCP with its setup reused -- is {floor * us:.0f} us. Drake's
`UpdateCoefficients` + `Solve` adds {drake_overhead:.0f} us: every `Solve` converts the
MathematicalProgram to Clarabel's sparse form and builds a new Clarabel solver (KKT
assembly, symbolic factorisation, equilibration), which is still cheaper than building a
clarabel solver per grasp from Python ({(cpu_setup / n - floor) * us:.0f} us over the
floor). Drake's bare `Solve` is therefore already {cpu_bare / cpu_floor:.2f}x the floor,
so <= 1.2x is not reachable through MathematicalProgram: it would need Clarabel's setup to
be kept between solves (its `update` data API), which Drake's SolverInterface does not
expose. The Python side of `GraspForceOptimizer.solve` (grasp matrix, {cpu_gm / n * us:.0f} us when
timed alone, input and structure checks, status, equilibrium and cone residual checks, the
ForceSolution) adds {python_overhead:.0f} us; {verdict}. Load
average during the run: {load}; wall time of GraspForceOptimizer.solve was
{wall_reused / cpu_reused:.2f}x its CPU time.
"""
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
