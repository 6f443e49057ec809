"""A gripper held back from the package, from its description file alone, brackets the bound
from six directions (issue 26 acceptance).

The held-back gripper is ``tests/held_back/urdf_jaw.yaml`` (its model ``urdf_jaw.urdf``, both
written from docs/hands.md alone: a URDF model, the second finger coupled to the first by a
``<mimic>``, the fingers' joint frames turned +-90 degrees about z, 2 x 3 pad spheres of
1.5 mm, 0.035 m travel and 120 N per finger). The 0.5 kg cube (5 cm, mu = 0.33) in the free
scene, given as the grasp frame's pose X_OG (``pose_convention="grasp_centre"``: G at the cube's
centre, G_z the approach, G_x the closing axis), squeezed at 1.08 and 0.90 f*,
f* = m g / (2 mu) = 7.43 N per pad. The cube, the squeezes, the short trial and the six
approaches are the Panda's study's (``panda_bracket.py``). Each row: both verdicts, the slip and
rotation over the hold at 1.08 f*, the pads' mean normal force at 1.08 f*, the start
penetration, and the CPU time of the 1.08 f* trial as a ratio to the shipped parallel jaw's
description file (``models/parallel_jaw.yaml``) on the same cube from +x, measured in this run.
By default the table also has the same gripper with one compliant hydroelastic box pad per
finger in place of its sphere grid (``tests/held_back_hands.py``, ``write_box_pad_jaw``).

Usage: ``python benchmarks/studies/description_bracket.py [--hand PATH.yaml ...] [--no-write]``.
"""

from __future__ import annotations

import argparse
import atexit
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE.parent))  # benchmarks/: results_md
sys.path.insert(0, str(HERE))
from panda_bracket import APPROACHES, F_STAR, bracket_trial  # noqa: E402
from results_md import write_section  # noqa: E402

SECTION = "## description_bracket: a held-back gripper from its description file alone"
HELD_BACK = ROOT / "tests" / "held_back" / "urdf_jaw.yaml"
BASELINE = ROOT / "models" / "parallel_jaw.yaml"


def grasp_frame(approach, closing) -> list:
    """X_OG: G at the cube's centre, G_z along ``approach``, G_x along ``closing``."""
    z, x = np.asarray(approach, float), np.asarray(closing, float)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return X.tolist()


def trial(hand: str, X_OG, factor: float):
    """One trial of the cube in ``hand`` at ``factor`` f*, G given: its result, CPU seconds."""
    return bracket_trial(hand, X_OG, factor, pose_convention="grasp_centre")


def verdict(result) -> str:
    return ("held" if result.held else "dropped") if result.status == "ok" else result.status


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--hand", nargs="*", default=None)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    names = {}
    if args.hand is None:
        # The held-back gripper, and the same with one compliant hydroelastic box pad per
        # finger in place of its sphere grid (tests/held_back_hands.py, docs/hands.md).
        sys.path.insert(0, str(ROOT))
        from tests.held_back_hands import write_box_pad_jaw

        folder = Path(tempfile.mkdtemp(prefix="description_bracket_"))
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        box_pads = write_box_pad_jaw(folder)
        names[box_pads] = "the same, one hydroelastic box pad per finger"
        args.hand = [str(HELD_BACK), box_pads]
    side = grasp_frame(*APPROACHES["+x"])
    for hand in (str(BASELINE), *args.hand):  # warm up: the first trial parses the models
        trial(hand, side, 1.08)
    _, base_cpu = trial(str(BASELINE), side, 1.08)
    lines = [
        "| hand | approach | start penetration [mm] | 1.08 f* | slip [mm] | turn [deg] | "
        "normal [N] | 0.90 f* | CPU / parallel-jaw trial |",
        "|---|---|---:|---|---:|---:|---:|---|---:|",
    ]
    for hand in args.hand:
        name = Path(hand).relative_to(ROOT) if Path(hand).is_relative_to(ROOT) else hand
        name = names.get(hand, f"`{name}`")
        for direction, (approach, closing) in APPROACHES.items():
            X_OG = grasp_frame(approach, closing)
            held, cpu = trial(hand, X_OG, 1.08)
            dropped, _ = trial(hand, X_OG, 0.90)
            lines.append(
                f"| {name} | {direction} | {held.penetration_initial * 1e3:.2f} | "
                f"{verdict(held)} | {held.slip * 1e3:.3f} | "
                f"{math.degrees(held.slip_angle):.3f} | {np.mean(held.normal_forces):.2f} | "
                f"{verdict(dropped)} | {cpu / base_cpu:.2f} |"
            )
            print(lines[-1], flush=True)
    text = "\n".join(
        [
            SECTION,
            "",
            "`benchmarks/studies/description_bracket.py`: the 0.5 kg cube (5 cm, mu = 0.33) "
            f"with the grasp frame G at its centre, f* = m g / (2 mu) = {F_STAR:.3f} N per pad, "
            "free scene, time step 2 ms, 1 s lift, 1 s hold; the held-back gripper "
            "`tests/held_back/urdf_jaw.yaml` (a URDF written from docs/hands.md alone, its "
            "second finger a `<mimic>` of the first) and the same gripper with one 3 x 22 x "
            "38 mm compliant hydroelastic box pad per finger in place of its six pad spheres "
            "(modulus 3e6 Pa, `tests/held_back_hands.py` `write_box_pad_jaw`; with point "
            "contact such a pad drops the cube at 1.08 f*, docs/hands.md). The normal force "
            "is the pads' mean over "
            "the hold's end at 1.08 f*; the CPU ratio is to the shipped parallel jaw's "
            "description file on the same cube from +x in this run. tests/test_held_back.py "
            "runs +x and -z, and +x with the box pads.",
            "",
            *lines,
            "",
            "From below (+z) nothing under the cube carries it (the palm ends at z = 0.04 m of "
            "H, the cube's lower face is at 0.099 m; its finger boxes stand behind the pads): "
            "unlike the Panda's palm and the Robotiq's inner fingers, the drop at 0.90 f* from "
            "below is the pads' friction's verdict, as from every other direction.",
            "",
        ]
    )
    if not args.no_write:
        write_section(SECTION, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
