"""The faithful Panda's bracket on the 0.5 kg cube from six directions (issue 24 acceptance).

The cube (mu = 0.33, f* = m g / (2 mu) = 7.432 N per finger) centred at ACRONYM's pad centre,
z = 0.089 m in the hand frame (its near face 1.96 mm inside the palm, within the 5 mm start
allowance), approached along +-x, +-y, +-z of O with a horizontal closing axis, squeezed with
a constant force of 1.08 f* and 0.90 f*, for both pad models. tests/test_panda_run.py runs the
six at 1.08 f* and two at 0.90 f*; this table has all of them.

Usage: ``python benchmarks/studies/panda_bracket.py [--no-write]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## panda_bracket: the Panda holds the 0.5 kg cube from six directions"
MASS, MU, G, CUBE_Z = 0.5, 0.33, 9.81, 0.089
F_STAR = MASS * G / (2 * MU)
SHORT = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0, "log_period": 0.02}
APPROACHES = {
    "+x": ((1, 0, 0), (0, 1, 0)),
    "-x": ((-1, 0, 0), (0, 1, 0)),
    "+y": ((0, 1, 0), (1, 0, 0)),
    "-y": ((0, -1, 0), (1, 0, 0)),
    "+z": ((0, 0, 1), (0, 1, 0)),
    "-z": ((0, 0, -1), (1, 0, 0)),
}


def bracket_trial(hand: str, hand_pose, factor: float, **fields):
    """One free-scene trial of the cube (MASS, MU, SHORT) in ``hand`` at ``factor`` f* (any
    other GraspTrial ``fields``, e.g. ``pose_convention``), and its CPU seconds: the trial of
    every bracket study (robotiq_bracket, description_bracket)."""
    from drake_grasp import GraspTrial, run_grasp_trial

    cpu = time.process_time()
    result = run_grasp_trial(
        GraspTrial(
            hand=hand,
            scene="free",
            mass=MASS,
            friction=MU,
            hand_pose=hand_pose,
            squeeze_force=factor * F_STAR,
            **SHORT,
            **fields,
        )
    )
    return result, time.process_time() - cpu


def main() -> None:
    from drake_grasp import GraspTrial, run_grasp_trial

    parser = argparse.ArgumentParser()
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    rows = []
    for hand in ("panda", "panda_hydroelastic"):
        for direction, (approach, closing) in APPROACHES.items():
            z, y = np.asarray(approach, float), np.asarray(closing, float)
            R = np.column_stack([np.cross(y, z), y, z])
            X = np.eye(4)
            X[:3, :3] = R
            X[:3, 3] = -R @ np.array([0.0, 0.0, CUBE_Z])
            cells = []
            for factor in (1.08, 0.90):
                cpu = time.process_time()
                r = run_grasp_trial(
                    GraspTrial(
                        hand=hand,
                        scene="free",
                        mass=MASS,
                        hand_pose=X.tolist(),
                        squeeze_force=factor * F_STAR,
                        **SHORT,
                    )
                )
                seconds = time.process_time() - cpu
                verdict = ("held" if r.held else "dropped") if r.status == "ok" else r.status
                motion = f"{r.outcome.displacement * 1e3:.2f} mm / {r.outcome.rotation:.3f} rad"
                cells.append(f"{verdict} ({motion}, {seconds:.1f} s)")
            rows.append(
                f"| {hand} | {direction} | {r.penetration_initial * 1e3:.2f} | "
                f"{cells[0]} | {cells[1]} |"
            )
            print(rows[-1], flush=True)
    lines = [
        SECTION,
        "",
        "The 0.5 kg cube (mu 0.33, f* = 7.432 N) centred at z = 0.089 m of the hand frame, free "
        "scene, constant squeeze, 2 ms steps, lift 1 s, hold 1 s. Start penetration: the palm "
        "(`hand.stl` reaches z = 0.066 m), within the 5 mm allowance: never refused. Each cell: "
        "verdict (the object's motion relative to the hand from the release to the end, CPU "
        "of the trial). From below (+z) the cube rests on the palm: held at any squeeze.",
        "",
        "| hand | approach | start penetration [mm] | 1.08 f* | 0.90 f* |",
        "|---|---|---|---|---|",
        *rows,
    ]
    print("\n".join(lines))
    if not args.no_write:
        write_section(SECTION, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
