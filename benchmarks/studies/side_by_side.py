"""This checkout against an older revision, side by side (a refactor must keep the figures).

Three user-visible figures, each measured on this checkout and on an older commit (default:
the tag ``pre-layout``, checked out into a temporary git worktree) in alternating rounds in
one run, through the public API both versions export (``from drake_grasp import ...``):

* force optimiser: ``GraspForceOptimizer.solve`` per grasp, 300 random two-soft-finger cube
  grasps under gravity (CPU time, best of the rounds);
* position controller: median ``optimize_contact_positions`` time, 300 random cube starts;
* trial: CPU real-time rate of the default centred cube trial (close, lift 10 cm in 2 s,
  hold 2 s) at 1.08 m g / (2 mu).

Usage: ``python benchmarks/studies/side_by_side.py [--rounds 3] [--base pre-layout]
[--heading "## layout"] [--no-write]``; writes the section ``--heading`` of benchmarks/RESULTS.md
(default ``## layout``: the layout refactor, "Objects and hands as data", against ``pre-layout``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
REPO = HERE.parent
SECTION = "## layout"

CHILD = r"""
import json, time
import numpy as np
import drake_grasp
from drake_grasp import Box, Contact, Grasp, GraspForceOptimizer, GraspTrial
from drake_grasp import optimize_contact_positions, run_grasp_trial

rng = np.random.default_rng(0)
grasps = []
for _ in range(300):
    p0 = [0.025, rng.uniform(-0.004, 0.004), rng.uniform(-0.004, 0.004)]
    p1 = [-0.025, rng.uniform(-0.004, 0.004), rng.uniform(-0.004, 0.004)]
    grasps.append(Grasp([Contact(p0, [1, 0, 0]), Contact(p1, [-1, 0, 0])], 0.33, 0.2))
wrench = np.array([0, 0, -2.0 * 9.81, 0, 0, 0])
optimizer = GraspForceOptimizer(2)
optimizer.solve(grasps[0], wrench)
start = time.process_time()
for grasp in grasps:
    optimizer.solve(grasp, wrench)
solve_us = (time.process_time() - start) / len(grasps) * 1e6
# The same with the wrench given as a new list every call (checked every call, no cache).
start = time.process_time()
for grasp in grasps:
    optimizer.solve(grasp, list(wrench))
fresh_us = (time.process_time() - start) / len(grasps) * 1e6

cube = Box(0.05)
times = []
for k in range(300):
    faces = rng.choice(6, size=2, replace=False)
    starts = []
    for face in faces:
        axis, sign = divmod(int(face), 2)
        p = rng.uniform(-0.02, 0.02, size=3)
        p[axis] = 0.025 * (1 if sign else -1)
        starts.append(p)
    t0 = time.process_time()
    optimize_contact_positions(cube, np.array(starts))
    times.append(time.process_time() - t0)
position_ms = float(np.median(times) * 1e3)

result = run_grasp_trial(GraspTrial(squeeze_force=1.08 * 2.0 * 9.81 / 0.66))
print(json.dumps({"solve_us": solve_us, "fresh_us": fresh_us, "position_ms": position_ms,
                  "trial_rtr": result.cpu_real_time_rate, "held": bool(result.held),
                  "package": drake_grasp.__file__}))
"""


def measure(tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, cwd=tree, capture_output=True, text=True, check=True
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(result["package"]).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"measured {result['package']}, not the code in {tree}")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--base", default="pre-layout")
    parser.add_argument(
        "--heading", default=SECTION, help="the RESULTS.md section to write (default: %(default)s)"
    )
    parser.add_argument("--no-write", action="store_true", help="do not write RESULTS.md")
    args = parser.parse_args()
    base_commit = subprocess.run(
        ["git", "rev-parse", "--short", args.base], cwd=REPO, capture_output=True, text=True
    ).stdout.strip()
    head_commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True
    ).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(
            ["git", "worktree", "add", "-q", "--detach", str(old), args.base], cwd=REPO, check=True
        )
        try:
            runs = {"old": [], "new": []}
            for _ in range(args.rounds):
                runs["old"].append(measure(old))
                runs["new"].append(measure(REPO))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=REPO)
    best = {
        side: {
            "solve_us": min(r["solve_us"] for r in rs),
            "fresh_us": min(r["fresh_us"] for r in rs),
            "position_ms": min(r["position_ms"] for r in rs),
            "trial_rtr": max(r["trial_rtr"] for r in rs),
            "held": all(r["held"] for r in rs),
        }
        for side, rs in runs.items()
    }
    o, n = best["old"], best["new"]
    lines = [
        args.heading,
        "",
        f"This checkout ({head_commit}) against `{args.base}` ({base_commit}), alternating "
        f"rounds in one run, CPU time, best of {args.rounds}.",
        "",
        "| figure | before | after | after / before |",
        "|---|---:|---:|---:|",
        f"| GraspForceOptimizer.solve, us per grasp | {o['solve_us']:.0f} | {n['solve_us']:.0f} "
        f"| {n['solve_us'] / o['solve_us']:.2f} |",
        f"| optimize_contact_positions, median ms | {o['position_ms']:.3f} | "
        f"{n['position_ms']:.3f} | {n['position_ms'] / o['position_ms']:.2f} |",
        f"| default cube trial, CPU real-time rate (higher is better) | {o['trial_rtr']:.2f}x | "
        f"{n['trial_rtr']:.2f}x | {n['trial_rtr'] / o['trial_rtr']:.2f} |",
        "",
        f"Both versions held the cube in every round: {o['held'] and n['held']}.",
        "",
        "Speed tricks kept (issue: keep one only where a figure depends on it): the optimiser's "
        "check-once wrench (a wrench array equal bit for bit to the last one is not checked "
        f"again) saves {n['fresh_us'] - n['solve_us']:.0f} us of "
        f"{n['fresh_us']:.0f} us per solve here ({n['fresh_us'] / n['solve_us']:.2f}x), which "
        "the force optimiser's 5,000 grasps/s figure (section force_optimization) needs; the "
        "position controllers' one-grasp scalar path took the one-grasp median from 1.35 ms "
        "to 0.79 ms when it was written (commit 6eef14a), which the 1 ms figure needs.",
        "",
    ]
    print("\n".join(lines))
    if not args.no_write:
        write_section(args.heading, "\n".join(lines))


if __name__ == "__main__":
    main()
