"""Benchmark: the scaled force program (issue 9) against the unscaled one, in one process.

The old ``drake_grasp/force/optimizer.py`` is loaded from a git revision (default
``18c139b``, the last commit before the scaling) as a separate module, and both
``GraspForceOptimizer.solve`` implementations run on the same random two-soft-finger cube grasps
(those of ``perf/force_solve.py``), interleaved grasp by grasp so that load changes on
the shared machine hit both alike. Reports CPU us/grasp and the ratio new / old (the issue-8 rule:
at most 1.10), and the scale range in which both are feasible and balanced to 1e-6 of the load.

Usage: ``python benchmarks/perf/force_scaling.py [--n 1000] [--rounds 7] [--rev REV] [--write]``;
``--write`` replaces the ``## force program scaling`` section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from force_solve import GRAVITY, random_grasps
from results_md import write_section

from drake_grasp.errors import InaccurateSolutionError, InfeasibleGraspError
from drake_grasp.force import optimizer as new_module

ROOT = Path(__file__).resolve().parents[2]
SECTION = "## force program scaling"


def load_old(rev: str):
    source = subprocess.run(
        ["git", "show", f"{rev}:drake_grasp/force/optimizer.py"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    path = Path(tempfile.mkdtemp()) / "optimizer_old.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("optimizer_old", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["optimizer_old"] = module
    spec.loader.exec_module(module)
    return module


def time_block(optimizer, grasps) -> float:
    start = time.process_time()
    for grasp in grasps:
        optimizer.solve(grasp, GRAVITY)
    return (time.process_time() - start) / len(grasps)


def time_interleaved(old, new, grasps) -> tuple[float, float]:
    """CPU s/grasp of both, solving each grasp with old then new (then swapped order on the
    next grasp), so that a load change on the shared machine hits both alike."""
    clock = time.process_time
    spent = {id(old): 0.0, id(new): 0.0}
    for index, grasp in enumerate(grasps):
        pair = (old, new) if index % 2 == 0 else (new, old)
        for optimizer in pair:
            start = clock()
            optimizer.solve(grasp, GRAVITY)
            spent[id(optimizer)] += clock() - start
    return spent[id(old)] / len(grasps), spent[id(new)] / len(grasps)


def scale_range(module, objective: str) -> list[float]:
    """The load factors s in 1e-12 ... 1e6 at which the centred cube solves to 1e-6 of s m g."""
    grasp = random_grasps(1, seed=5)[0]
    ok = []
    for exponent in range(-12, 7):
        s = 10.0**exponent
        try:
            solution = module.optimize_grasp_forces(grasp, s * GRAVITY, objective=objective)
        except (InfeasibleGraspError, InaccurateSolutionError):
            continue
        residual = np.abs(grasp.grasp_matrix() @ solution.stacked_forces + s * GRAVITY).max()
        if residual <= 1e-6 * s * abs(GRAVITY[2]):
            ok.append(s)
    return ok


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--rev", default="18c139b")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    old_module = load_old(args.rev)
    grasps = random_grasps(args.n)
    rows = []
    for objective in ("seed", "l2"):
        for cone in ("lorentz", "pyramid"):
            new = new_module.GraspForceOptimizer(2, cone=cone, objective=objective)
            old = old_module.GraspForceOptimizer(2, cone=cone, objective=objective)
            time_block(new, grasps[:50])
            time_block(old, grasps[:50])
            new_times, old_times = [], []
            for _ in range(args.rounds):
                t_old, t_new = time_interleaved(old, new, grasps)
                old_times.append(t_old)
                new_times.append(t_new)
            t_new, t_old = statistics.median(new_times), statistics.median(old_times)
            rows.append((cone, objective, 1e6 * t_old, 1e6 * t_new, t_new / t_old))
    lines = [
        SECTION,
        "",
        f"{args.n} random two-soft-finger cube grasps x {args.rounds} alternating rounds, old "
        f"(`{args.rev}`, unscaled) and new (scaled) `GraspForceOptimizer.solve` interleaved "
        "grasp by grasp in one process; median CPU us/grasp.",
        "",
        "| cone | objective | old (unscaled) | new (scaled) | new / old |",
        "|---|---|---|---|---|",
    ]
    for cone, objective, t_old, t_new, ratio in rows:
        lines.append(f"| {cone} | {objective} | {t_old:.1f} | {t_new:.1f} | {ratio:.3f} |")
    lines.append("")
    for objective in ("seed", "l2", "normal_sum"):
        for name, module in (("old", old_module), ("new", new_module)):
            ok = scale_range(module, objective)
            span = f"{min(ok):.0e} .. {max(ok):.0e} ({len(ok)} of 19)" if ok else "none"
            lines.append(f"* scale range (feasible, balanced to 1e-6) {objective} {name}: {span}")
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
