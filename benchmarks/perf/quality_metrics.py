"""Benchmark drake_grasp.mechanics.quality against baselines run in the same process.

Random grasps on the thesis cube (edge 0.05 m, mu = 0.33, gamma = 0.2): two soft fingers on
random faces, and four mixed contacts. Measured per grasp (best of ``--rounds``):

* ``is_force_closure`` (exact-cone LP bracket, HiGHS) vs the same margin as an SOCP in
  cvxpy + Clarabel (the independent baseline), with the decisions compared;
* ``is_force_closure`` vs ONE linprog over an inscribed 32-edge pyramid (the conservative
  shortcut it replaces): the price of exactness;
* ``epsilon_metric`` (Qhull, 8 edges) and the three singular-value metrics vs building G.

Replaces the ``## quality`` section of RESULTS.md (unless ``--no-write``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

from drake_grasp.mechanics.cones import pyramid_edges
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.mechanics.quality import (
    ellipsoid_volume,
    epsilon_metric,
    force_closure_margin,
    is_force_closure,
    isotropy_index,
    minimum_singular_value,
)

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
A, MU, GAMMA = 0.025, 0.33, 0.2
SECTION = "## quality"


def random_face_point(rng):
    face = int(rng.integers(0, 6))
    axis, sign = face % 3, 1.0 if face < 3 else -1.0
    p = rng.uniform(-A, A, 3)
    p[axis] = sign * A
    n = np.zeros(3)
    n[axis] = sign
    return p, n


def two_finger_grasps(rng, count):
    grasps = []
    for _ in range(count):
        p1, n1 = random_face_point(rng)
        # Mostly opposite faces (the interesting case), sometimes any face.
        if rng.uniform() < 0.8:
            p2, n2 = p1.copy(), -n1
            axis = int(np.flatnonzero(n1)[0])
            p2[axis] = -p1[axis]
            p2 += rng.normal(scale=0.008, size=3) * (1 - np.abs(n1))
            p2 = np.clip(p2, -A, A)
        else:
            p2, n2 = random_face_point(rng)
        grasps.append(Grasp.from_arrays([p1, p2], [n1, n2], MU, GAMMA))
    return grasps


def mixed_grasps(rng, count):
    models = [ContactModel.FRICTIONLESS, ContactModel.POINT_WITH_FRICTION, ContactModel.SOFT_FINGER]
    grasps = []
    for _ in range(count):
        contacts = []
        for _ in range(4):
            p, n = random_face_point(rng)
            contacts.append(Contact(p, n, models[int(rng.integers(0, 3))]))
        grasps.append(Grasp(contacts, MU, GAMMA))
    return grasps


def cvxpy_decision(grasp, tolerance=1e-7):
    import cvxpy as cp

    f = cp.Variable(grasp.num_components)
    t = cp.Variable()
    G = grasp.grasp_matrix()
    if np.linalg.matrix_rank(G) < 6:  # same rank gate (no LP/SOCP needed)
        return False
    constraints = [G @ f == 0, t <= 1]
    normal_sum = 0
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        fn = f[block.start]
        normal_sum = normal_sum + fn
        constraints.append(fn >= t)
        if contact.model is not ContactModel.FRICTIONLESS:
            ft = f[block.start + 1 : block.start + 3]
            constraints.append(cp.norm(ft) <= grasp.friction * (fn - t))
        if contact.model is ContactModel.SOFT_FINGER:
            tau = f[block.start + 3]
            constraints.append(cp.abs(tau) <= grasp.torsional_friction * (fn - t))
    constraints.append(normal_sum == 1)
    problem = cp.Problem(cp.Maximize(t), constraints)
    problem.solve(solver="CLARABEL")
    return problem.status == "optimal" and float(t.value) > tolerance


def pyramid_decision(grasp, edges=32, tolerance=1e-7):
    """One LP over inscribed pyramids: x = [alpha (s per contact) | tau], t; conservative."""
    G = grasp.grasp_matrix()
    if np.linalg.matrix_rank(G) < 6:
        return False
    section = pyramid_edges(grasp.friction, edges)
    columns, normal_rows, rows = [], [], []
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        Gi = G[:, block]
        if contact.model is ContactModel.FRICTIONLESS:
            columns.append(Gi[:, :1])
            normal_rows.append(np.ones(1))
        else:
            columns.append(Gi[:, :3] @ section)
            normal_rows.append(np.ones(edges))
        if contact.model is ContactModel.SOFT_FINGER:
            columns.append(Gi[:, 3:4])
            normal_rows.append(np.zeros(1))
    M = np.hstack(columns)
    n = M.shape[1]
    normals = np.concatenate(normal_rows)
    # Margin: every alpha >= t (edges strictly used -> interior), sum of normal forces = 1.
    a_eq = np.zeros((7, n + 1))
    a_eq[:6, :n] = M
    a_eq[6, :n] = normals
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    start = 0
    for contact in grasp.contacts:
        width = 1 if contact.model is ContactModel.FRICTIONLESS else edges
        alpha = range(start, start + width)
        start += width
        for j in alpha:
            row = np.zeros(n + 1)
            row[j], row[-1] = -1.0, 1.0
            rows.append(row)
        if contact.model is ContactModel.SOFT_FINGER:
            tau = start
            start += 1
            for sign in (1.0, -1.0):
                row = np.zeros(n + 1)
                row[tau] = sign
                row[list(alpha)] = -grasp.torsional_friction
                row[-1] = grasp.torsional_friction * width
                rows.append(row)
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    result = scipy.optimize.linprog(
        cost,
        A_ub=np.array(rows),
        b_ub=np.zeros(len(rows)),
        A_eq=a_eq,
        b_eq=b_eq,
        bounds=[(None, None)] * n + [(None, 1.0)],
        method="highs",
    )
    return result.status == 0 and -result.fun > tolerance


def best_time(function, items, rounds):
    best = math.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for item in items:
            function(item)
        best = min(best, time.perf_counter() - start)
    return best / len(items)


def best_times(functions, items, rounds):
    """Best time per item of each function, rounds interleaved so that load changes on the
    shared machine hit the measurement and its baseline alike."""
    best = [math.inf] * len(functions)
    for _ in range(rounds):
        for index, function in enumerate(functions):
            best[index] = min(best[index], best_time(function, items, 1))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-write", action="store_true", help="do not append to RESULTS.md")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    two = two_finger_grasps(rng, args.grasps)
    mixed = mixed_grasps(rng, args.grasps)
    import cvxpy  # noqa: F401  (import cost outside the timing)

    lines = []
    for label, grasps in (("2 soft fingers", two), ("4 mixed contacts", mixed)):
        ours = [is_force_closure(g) for g in grasps]
        reference = [cvxpy_decision(g) for g in grasps]
        pyramid = [pyramid_decision(g) for g in grasps]
        iterations = [force_closure_margin(g).iterations for g in grasps]
        t_ours, t_cvx, t_pyr = best_times(
            [is_force_closure, cvxpy_decision, pyramid_decision], grasps, args.rounds
        )
        agree = sum(a == b for a, b in zip(ours, reference))
        lines.append(
            f"| {label}: is_force_closure vs cvxpy+Clarabel SOCP margin | {1e3 * t_ours:.2f} ms"
            f" | {1e3 * t_cvx:.2f} ms | {t_cvx / t_ours:.1f}x faster; decisions agree"
            f" {agree}/{len(grasps)}, {sum(ours)} closures |"
        )
        lines.append(
            f"| {label}: is_force_closure vs one LP on a 32-edge inscribed pyramid"
            f" | {1e3 * t_ours:.2f} ms | {1e3 * t_pyr:.2f} ms | {t_ours / t_pyr:.2f}x the time;"
            f" pyramid misses {sum(a and not b for a, b in zip(ours, pyramid))} closures;"
            f" margin LPs per grasp mean {np.mean(iterations):.1f} |"
        )
        t_g, t_sv, t_eps = best_times(
            [
                lambda g: g.grasp_matrix(),
                lambda g: (minimum_singular_value(g), ellipsoid_volume(g), isotropy_index(g)),
                epsilon_metric,
            ],
            grasps,
            args.rounds,
        )
        lines.append(
            f"| {label}: Q_MSV + Q_VEW + Q_GII vs grasp_matrix() | {1e3 * t_sv:.3f} ms"
            f" | {1e3 * t_g:.3f} ms | {t_sv / t_g:.1f}x |"
        )
        lines.append(
            f"| {label}: epsilon_metric (8 edges, Qhull) vs grasp_matrix() | {1e3 * t_eps:.3f} ms"
            f" | {1e3 * t_g:.3f} ms | {t_eps / t_g:.1f}x |"
        )
    text = "\n".join(
        [
            SECTION,
            "",
            f"{args.grasps} random cube grasps per row, best of {args.rounds} interleaved rounds;"
            " ratios against a baseline in the same process; the machine is shared, so absolute"
            " times vary by 2-3x between runs.",
            "",
            "| measurement | time per grasp | baseline | ratio |",
            "|---|---|---|---|",
            *lines,
            "",
        ]
    )
    print(text)
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
