"""The Robotiq 2F-85 brackets the bound from six directions (issue 26 item 4).

The 0.5 kg cube (5 cm, mu = 0.33) in the free scene, the 2F-85 placed so that its pads meet
the cube's faces centred on its centre (``grasp_centre_at``: the pads rise as they close), its
closing axis horizontal; squeezed at 1.08 and 0.90 f*, f* = m g / (2 mu) = 7.43 N per pad. For
each approach the table gives both verdicts, the slip and rotation over the hold at 1.08 f*, the
pads' mean normal force against the one the linkage predicts (``RobotiqHand.normal_force``:
from above or below, the weight the pads carry along the approach does work on the linkage,
tau + sum_s t_s dz_s/dq = f_n sum_s dh_s/dq), and the CPU time per trial as a ratio to the
parallel jaw's trial of the same settings, measured in the same run.

Usage: ``python benchmarks/studies/robotiq_bracket.py [--no-write]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## Robotiq 2F-85: the bound bracketed from six directions"
# The bracket's cube, squeezes, short trial and six approaches: the Panda's study's (one
# definition for both hands).
sys.path.insert(0, str(Path(__file__).resolve().parent))
from panda_bracket import APPROACHES, F_STAR, MASS, G  # noqa: E402
from panda_bracket import bracket_trial as trial  # noqa: E402


def pose(hand, approach, closing) -> list:
    z, y = np.asarray(approach, float), np.asarray(closing, float)
    R = np.column_stack([np.cross(y, z), y, z])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_at(0.025)
    return X.tolist()


def main() -> int:
    from drake_grasp.hands import load_hand

    parser = argparse.ArgumentParser()
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    hand = load_hand("robotiq_2f_85")
    jaw = load_hand("parallel_jaw")
    # The baseline: the parallel jaw's side grasp of the same cube, same settings.
    # Its fingers hang along -H_z: approaching along +x, closing along y, needs H_z = -x.
    R = np.column_stack([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ jaw.grasp_centre_H()
    _, base_cpu = trial("parallel_jaw", X.tolist(), 1.08)
    q = hand.angle_for_half_opening(0.025)
    lines = [
        "| approach | 1.08 f* | slip [mm] | turn [deg] | normal [N] (predicted) | 0.90 f* | "
        "CPU / parallel-jaw trial |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (approach, closing) in APPROACHES.items():
        X_OH = pose(hand, approach, closing)
        held, cpu = trial("robotiq_2f_85", X_OH, 1.08)
        dropped, _ = trial("robotiq_2f_85", X_OH, 0.90)
        z_H = np.asarray(X_OH)[:3, 2]
        load = 0.5 * MASS * G * float(-z_H[2])  # the weight per pad along +H_z
        torque = hand.squeeze_torque(1.08 * F_STAR, q)
        predicted = hand.normal_force(torque, q, (load, load))
        lines.append(
            f"| {name} | {'held' if held.held else 'dropped'} | {held.slip * 1e3:.3f} | "
            f"{math.degrees(held.slip_angle):.3f} | {np.mean(held.normal_forces):.2f} "
            f"({predicted:.2f}) | {'held' if dropped.held else 'dropped'} | "
            f"{cpu / base_cpu:.2f} |"
        )
        print(lines[-1], flush=True)
    text = "\n".join(
        [
            SECTION,
            "",
            "`benchmarks/studies/robotiq_bracket.py`: the 0.5 kg cube (5 cm, mu = 0.33) centred "
            f"between the pads, f* = m g / (2 mu) = {F_STAR:.3f} N per pad, free scene, "
            "time step 2 ms, 1 s lift, 1 s hold (tests/test_robotiq.py runs +x and +y). The "
            "normal force is the pads' mean over the hold's end; its prediction is the "
            "linkage's virtual work with the cube's weight carried along the approach "
            "(docs/hands.md, Robotiq 2F-85).",
            "",
            *lines,
            "",
            "From below (+z) the cube's lower edges rest on the inner fingers' bodies under the "
            "pads (the pad is 37.5 mm long, the cube 50 mm: 6 mm of it hangs below the pad), "
            "which carry it: physics allows no drop there, as for the Panda from below. The "
            "normal force from above (-z) is 12 % above the squeeze: the weight pulls the pads "
            "along their rise and so helps the torque. At 0.90 f* from above the carried weight "
            "would give 7.65 N > f*, yet the cube fell: at the release the pads press with the "
            "squeeze alone (6.69 N < f*), so the cube starts to slide before the load that "
            "would raise the normal force has built up (our reading, not separately measured).",
            "",
        ]
    )
    if not args.no_write:
        write_section(SECTION, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
