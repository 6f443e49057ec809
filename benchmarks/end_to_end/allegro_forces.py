"""The Allegro hand (issue 12, deliverables 2 and 5): per object, the initial squeeze and the
optimised forces through close / lift / hold, and a bracket below the optimum.

Objects: the thesis cube at 0.3 kg (mu 0.33) and the YCB tomato soup can (0.349 kg, mu 0.5,
lying on its side), both pinched by thumb + index + middle at the stand-in contacts of
:func:`drake_grasp.sim.fingertip_plan.pinch_targets`. For each: the initial squeeze
(normal forces only, largest ``--squeeze`` N), the optimised forces (point contact with
friction, planned with mu / (1 + 0.15), re-planned from the contacts measured at the end of
the closing), and the optimised forces scaled down (the
bracket: scaled so that the thumb's force is 0.92 of f* = m g / (2 mu), the least with which
its friction carries the half of the weight a thumb opposed to two fingers at the same height
carries), and a squeeze of ``--strong`` N (20 N: beyond what the 0.7 N m joints give, so the
torque limits bind and the fingers apply less than commanded). Columns: held, the sum of the
commanded normal forces (before = squeeze, after = optimised) and their ratio, the measured
normal forces, CPU seconds per grasp (IK + simulation, building the scene included) as a ratio
to the parallel-jaw default trial measured in the same run, the simulation's real-time rate,
and whether a joint torque limit (0.7 N m) bound.

Usage: ``python benchmarks/end_to_end/allegro_forces.py [--no-write]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## allegro"
SOUP_CAN = "package://drake_models/ycb/005_tomato_soup_can.sdf"
OBJECTS = [("cube", 0.3), (SOUP_CAN, None)]
MARGIN = 0.15
G = 9.81


def timed(fields):
    from drake_grasp import GraspTrial, run_grasp_trial

    cpu = time.process_time()
    trial = GraspTrial(hand="allegro", lift_duration=1.5, hold_duration=1.0, **fields)
    result = run_grasp_trial(trial)
    return result, time.process_time() - cpu


def main() -> int:
    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.sim.fingertip_plan import pinch_targets
    from drake_grasp.trials import grasp_object as object_of

    parser = argparse.ArgumentParser()
    parser.add_argument("--squeeze", type=float, default=8.0)
    parser.add_argument("--strong", type=float, default=20.0)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    cpu = time.process_time()
    run_grasp_trial(GraspTrial())
    base = time.process_time() - cpu

    rows = []
    for name, mass in OBJECTS:
        # at the rest pose the trial uses (the hand's stable one: the soup can standing)
        grasp_object = object_of(GraspTrial(object=name, mass=mass, hand="allegro"))
        bound = grasp_object.mass * G / (2 * grasp_object.friction)
        positions = pinch_targets(grasp_object).tolist()
        common = dict(object=name, mass=mass, contact_targets=positions, safety_margin=MARGIN)
        squeeze = dict(force_mode="squeeze", squeeze_force=args.squeeze)
        results = [
            ("initial squeeze", *timed({**common, **squeeze})),
            ("optimised", *timed({**common, "force_mode": "optimized"})),
        ]
        scale = 0.92 * bound / results[1][1].commanded_forces[0]
        results.append(
            (
                f"optimised x {scale:.2f} (thumb 0.92 f*)",
                *timed({**common, "force_mode": "optimized", "force_scale": scale}),
            )
        )
        strong = dict(force_mode="squeeze", squeeze_force=args.strong)
        results.append((f"squeeze {args.strong:g} N", *timed({**common, **strong})))
        squeeze_sum = results[0][1].commanded_forces.sum()
        for label, result, seconds in results:
            total = result.commanded_forces.sum()
            rows.append(
                f"| {grasp_object.name} | {label} | {'yes' if result.held else 'no'} | "
                f"{total:.2f} | {total / squeeze_sum:.2f} | "
                f"{' / '.join(f'{f:.2f}' for f in result.commanded_forces)} | "
                f"{' / '.join(f'{f:.2f}' for f in result.normal_forces)} | "
                f"{result.lift * 1e3:.1f} | {seconds:.2f} | {seconds / base:.2f} | "
                f"{result.real_time_rate:.2f} | {'yes' if result.torque_limit_binding else 'no'} |"
            )
            print(rows[-1], flush=True)
    text = "\n".join(
        [
            SECTION,
            "",
            "Thumb + index + middle pinch at the stand-in contacts, palm "
            "down; close 0.4 s, squeeze 0.4 s, lift 0.1 m in 1.5 s, hold 1.0 s, SAP at 1 ms. "
            "Forces are the commanded normal components [N] (thumb / index / middle); "
            "'ratio' is the sum over the initial squeeze's sum; measured is the sensor's "
            "mean over the last 0.2 s. CPU per grasp includes building the scene and both IK "
            f"solves; the baseline is the parallel-jaw default trial, {base:.2f} s CPU in this "
            "run. Planning margin 0.15 (mu / 1.15), forces re-planned from the measured "
            "contacts at the end of the closing. f* = m g / (2 mu) is the thumb's least "
            "normal force (cube 4.46 N, soup can 3.42 N).",
            "",
            "| object | forces | held | sum f_n [N] | ratio | commanded [N] | measured [N] | "
            "lift [mm] | CPU [s] | CPU / parallel jaw | real-time rate | torque limit binds |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    if not args.no_write:
        write_section(SECTION, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
