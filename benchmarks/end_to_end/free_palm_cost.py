"""Benchmark of the free 6-DoF palm (docs/hands.md): stiffness under load and what it costs.

Three measurements, each a ratio against a baseline measured in the same run:

* CPU per pipeline grasp as a user pays it: ``drake-grasp run --policy standin --workers 2``
  as a subprocess, the getrusage of the whole command (workers and start-up included),
  marginal between ``--small`` and ``--large`` grasps, for each hand and for a baseline
  checkout (``--baseline DIR``: a checkout of main before the free palm, with its own .venv);
  the ratio is against the parallel jaw of the same checkout and against the baseline's;
* a default cube trial's CPU (parallel jaw, top-down) in this process;
* the palm's deflection under load: the Panda holding the 0.5 kg cube from the side (free
  scene, 1.08 f*), the carriage's measured position against its commanded position at the end
  of the hold, translation [m] and rotation [rad], against the static estimate m g / k.

Usage: ``python benchmarks/end_to_end/free_palm_cost.py [--baseline DIR] [--small 4 --large 12]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
REPO = HERE.parent
SECTION = "## free palm"


def run_cpu(python: str, cwd: Path, hand: str, grasps: int, extra=()) -> float:
    """CPU seconds (user + sys, the command and its children) of one ``drake-grasp run``."""
    out = tempfile.mkdtemp(prefix="bench_free_palm_")
    command = [python, "-m", "drake_grasp.cli", "run", "--policy", "standin", "--hand", hand]
    command += ["--grasps", str(grasps), "--workers", "2", "--out", out, *extra]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(command, cwd=cwd, check=True, capture_output=True, env=os.environ.copy())
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def marginal_cpu(python, cwd, hand, small, large, extra=()) -> float:
    """CPU per grasp between ``small`` and ``large`` grasps (start-up cancels)."""
    low = run_cpu(python, cwd, hand, small, extra)
    high = run_cpu(python, cwd, hand, large, extra)
    return (high - low) / (large - small)


def palm_deflection() -> dict:
    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.hands import load_hand

    hand = load_hand("panda")
    mass = 0.5
    f_star = mass * 9.81 / 0.66
    R = np.column_stack([[0, 0, -1], [0, 1, 0], [1, 0, 0]])  # approach +x, closing y
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_H()
    result = run_grasp_trial(
        GraspTrial(
            hand="panda", scene="free", mass=mass, hand_pose=X.tolist(), squeeze_force=1.08 * f_star
        )
    )
    assert result.held, result.summary()
    logs = result.logs
    end = logs.iloc[-1]
    start = logs[logs["phase"] == "approach"].iloc[-1]
    commanded_lift = 0.10
    dz = float(end["palm_z"] - start["palm_z"]) - commanded_lift
    rotation = max(abs(float(end[c])) for c in ("palm_yaw", "palm_pitch", "palm_roll"))
    return {
        "sag_m": dz,
        "rotation_rad": rotation,
        "estimate_m": mass * 9.81 / 40000.0,
        "estimate_rad": mass * 9.81 * float(np.linalg.norm(hand.grasp_centre_H())) / 2000.0,
    }


def default_trial_cpu() -> float:
    from drake_grasp import GraspTrial, run_grasp_trial

    run_grasp_trial(GraspTrial(squeeze_force=40.0))  # warm
    cpu = time.process_time()
    run_grasp_trial(GraspTrial(squeeze_force=40.0))
    return time.process_time() - cpu


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--baseline", type=Path, default=None)
    parser.add_argument("--small", type=int, default=4)
    parser.add_argument("--large", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    trial_cpu = default_trial_cpu()
    deflection = palm_deflection()
    python = sys.executable
    # Interleaved repeats (this checkout, the baseline, this checkout, ...), medians: the
    # machine's load drifts over minutes.
    samples = {"parallel_jaw": [], "panda": [], "baseline": []}
    base_python = None if args.baseline is None else str(args.baseline / ".venv/bin/python")
    for _ in range(args.repeats):
        samples["parallel_jaw"].append(
            marginal_cpu(python, REPO, "parallel_jaw", args.small, args.large)
        )
        if base_python is not None:
            samples["baseline"].append(
                marginal_cpu(base_python, args.baseline, "parallel_jaw", args.small, args.large)
            )
        samples["panda"].append(
            marginal_cpu(
                python, REPO, "panda", args.small, args.large, ("--scene", "free", "--mass", "0.5")
            )
        )
    rows = {k: float(np.median(v)) for k, v in samples.items() if v}
    baseline = rows.get("baseline")
    jaw = rows["parallel_jaw"]
    lines = [
        SECTION,
        "",
        f"Marginal CPU per grasp between {args.small} and {args.large} grasps of `drake-grasp "
        "run --policy standin --workers 2`, the whole command's getrusage; medians of "
        f"{args.repeats} interleaved repeats.",
        "",
        "| what | CPU per grasp [s] | ratio |",
        "|---|---|---|",
        f"| default cube trial (this process, parallel jaw, top-down) | {trial_cpu:.3f} | 1 |",
        f"| parallel jaw, table scene, free palm | {jaw:.3f} | {jaw / trial_cpu:.2f} x trial |",
    ]
    if baseline is not None:
        lines.append(
            f"| parallel jaw, baseline checkout (four-joint palm) | {baseline:.3f} | "
            f"free palm / baseline = {jaw / baseline:.2f} |"
        )
    panda = rows["panda"]
    lines += [
        f"| Panda, free scene, 0.5 kg cube | {panda:.3f} | {panda / jaw:.2f} x parallel jaw |",
        "",
        "Palm under load (the Panda holding the 0.5 kg cube from the side, free scene, "
        "1.08 f*; carriage gains 4e4 N/m, 2e3 N m/rad):",
        f"- vertical position error after the lift: {deflection['sag_m'] * 1e3:.3f} mm "
        f"(static estimate m g / k = {deflection['estimate_m'] * 1e3:.3f} mm)",
        f"- largest carriage rotation: {deflection['rotation_rad'] * 1e3:.3f} mrad "
        f"(static estimate m g |p_HF| / k = {deflection['estimate_rad'] * 1e3:.3f} mrad)",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
