"""Convergence study for the batch's simulated trials (issue 10, deliverable 6): time step and
lift/hold durations against a 0.5 ms reference, cube and hexagonal prism.

For each object, the centred two-finger grasp is squeezed at 0.90 and 1.08 f*, f* = m g /
(2 mu) (thesis 4.2; the prism is grasped on its vertical faces), and for each time step and
(lift, hold) duration pair the table gives: the verdict at 0.90 f* (must drop) and at 1.08 f*
(must hold), the slip over the hold and the measured squeeze at 1.08 f* (mean per finger over
the last 0.2 s), their differences from the 0.5 ms reference with the same durations, and the
CPU time of the 1.08 f* trial as a ratio to today's default trial (1 ms, 2 s lift, 2 s hold)
measured in the same run.

Usage: ``python benchmarks/studies/timestep.py [--steps 0.0005 0.001 0.002 0.003 0.004 0.005]
[--no-write]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
SECTION = "## batch: time step and phase durations"
G = 9.81


def trial(object_name: str, squeeze: float, time_step: float, lift: float, hold: float):
    from drake_grasp import GraspTrial, run_grasp_trial

    cpu = time.process_time()
    result = run_grasp_trial(
        GraspTrial(
            object=object_name,
            squeeze_force=squeeze,
            time_step=time_step,
            lift_duration=lift,
            hold_duration=hold,
        )
    )
    return result, time.process_time() - cpu


def main() -> int:
    from drake_grasp.objects.load import load_object

    parser = argparse.ArgumentParser()
    steps = [5e-4, 1e-3, 2e-3, 3e-3, 4e-3, 5e-3]
    parser.add_argument("--steps", type=float, nargs="+", default=steps)
    parser.add_argument("--durations", type=float, nargs="+", default=[2.0, 2.0, 1.0, 1.0])
    parser.add_argument("--objects", nargs="+", default=["cube", "hexagonal_prism"])
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    pairs = list(zip(args.durations[::2], args.durations[1::2]))
    _, base_cpu = trial("cube", 40.0, 1e-3, 2.0, 2.0)
    lines = [
        "| object | step [ms] | lift / hold [s] | 0.90 f* | 1.08 f* | slip [mm] (ref) | "
        "squeeze / f* (ref) | CPU (1.08 f*) / default trial |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in args.objects:
        obj = load_object(name)
        f_star = obj.mass * G / (2 * obj.friction)
        for lift, hold in pairs:
            reference = None
            for step in sorted(args.steps):
                low, _ = trial(name, 0.90 * f_star, step, lift, hold)
                high, cpu = trial(name, 1.08 * f_star, step, lift, hold)
                slip = high.slip * 1e3
                squeeze = float(high.normal_forces.mean()) / f_star
                if reference is None:
                    reference = (slip, squeeze)
                lines.append(
                    f"| {name} | {step * 1e3:g} | {lift:g} / {hold:g} | "
                    f"{'holds' if low.held else 'drops'} | {'holds' if high.held else 'drops'} | "
                    f"{slip:.4f} ({slip - reference[0]:+.4f}) | "
                    f"{squeeze:.4f} ({squeeze - reference[1]:+.4f}) | {cpu / base_cpu:.2f} |"
                )
                print(lines[-1], flush=True)
    text = "\n".join(
        [
            SECTION,
            "",
            "CPU ratios against a default trial measured in the same run: "
            f"{base_cpu:.2f} s CPU. Centred grasp, f* = m g / (2 mu) per finger; the "
            "differences in brackets are from the 0.5 ms trial with the same durations.",
            "",
            *lines,
        ]
    )
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
