"""Every hand end to end: the pipeline on the cube and the hexagonal prism, one row per hand.

For each hand in ``--hands`` (default: every hand of :data:`drake_grasp.hands.HANDS`, every
description file ``models/*.yaml`` and the held-back gripper ``tests/held_back/urdf_jaw.yaml``,
a description file written from docs/hands.md alone) and each object, run the pipeline
(stand-in grasps, seed 0, the batch's short trials) on ``--grasps`` grasps and report: rows ok,
held initially, held after optimisation (the combined trial), the mean initial squeeze
(before) and the mean squeeze of the combined trial (after), their ratio, and CPU seconds per
grasp, with the parallel jaw's CPU per grasp measured in the same run as the baseline ratio.
A hand is a registered name or a description file's path (``--hands NAME|PATH.yaml ...``);
the columns need nothing hand-specific.

Usage: ``python benchmarks/end_to_end/every_hand.py [--grasps 4] [--workers 2] [--hands ...]``;
writes the section ``## hands`` of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE))
from results_md import write_section  # noqa: E402

SECTION = "## hands"
ROOT = HERE.parent
#: (object, mass override) per hand: the thesis objects (the 2 kg cube, f* = m g / (2 mu) =
#: 29.7 N per finger, within every two-finger hand's limit: the Panda's 70 N, the held-back
#: gripper's 120 N), and for the Allegro (0.7 N m joints) the light objects of the issue: the
#: cube at 0.3 kg and two of Drake's YCB cans.
OBJECTS = (("cube", None), ("hexagonal_prism", None))
HAND_OBJECTS = {
    "allegro": (
        ("cube", 0.3),
        ("package://drake_models/ycb/010_potted_meat_can.sdf", None),
        ("package://drake_models/ycb/005_tomato_soup_can.sdf", None),
    ),
}


def default_hands() -> list[str]:
    """Every registered hand, every shipped description file and the held-back gripper's."""
    from drake_grasp.hands import HANDS

    files = [*sorted(ROOT.glob("models/*.yaml")), ROOT / "tests" / "held_back" / "urdf_jaw.yaml"]
    return [*HANDS, *(str(f.relative_to(ROOT)) for f in files)]


def _mean(frame, column) -> float:
    """The column's mean, NaN when no row has it (e.g. no grasp reached that stage)."""
    return float(frame[column].mean()) if column in frame and len(frame) else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--hands", nargs="*", default=None)
    args = parser.parse_args()
    os.environ.setdefault("DRAKE_MODELS_PATH", str(HERE.parents[1] / "shared" / "drake_models"))

    from drake_grasp.pipeline import PipelineConfig, run_pipeline

    hands = args.hands or default_hands()
    rows = []
    for hand in hands:
        for name, mass in HAND_OBJECTS.get(hand, OBJECTS):
            with tempfile.TemporaryDirectory() as out:
                spec = str(ROOT / hand) if hand.endswith(".yaml") else hand
                run = {"grasps": args.grasps, "object": name, "mass": mass, "hand": spec}
                config = PipelineConfig.from_mapping(
                    {
                        "run": {**run, "out": out, "workers": args.workers},
                        "source": {"policy": "standin"},  # the same source for every hand
                    }
                )
                frame = run_pipeline(config)
            ok = frame[frame["status"] == "ok"]
            held = ok["held_combined"].fillna(False).astype(bool)
            rows.append(
                {
                    "hand": f"`{hand}`" if hand.endswith(".yaml") else hand,
                    "object": name.rsplit("/", 1)[-1] + ("" if mass is None else f" {mass:g} kg"),
                    "baseline": name if hand not in HAND_OBJECTS else "cube",
                    "ok": f"{len(ok)}/{len(frame)}",
                    "held_initial": int(ok["held_initial"].fillna(False).astype(bool).sum()),
                    "held_combined": int(held.sum()),
                    "force_only": "{}/{}".format(
                        int(ok["held_force_only"].fillna(False).astype(bool).sum()),
                        int(ok["held_force_only"].notna().sum()),
                    ),
                    "before": float(frame["squeeze_initial"].mean()),
                    "after": _mean(ok, "squeeze_combined"),
                    "ratio_max": float(
                        (ok["squeeze_combined"] / ok["squeeze_initial"]).max()
                        if "squeeze_combined" in ok
                        else np.nan
                    ),
                    "cpu_s": float(frame["cpu_time_s"].mean()),
                    "failures": "; ".join(
                        sorted(set(frame.loc[frame["status"] != "ok", "status"]))
                    ),
                }
            )
            print(rows[-1], flush=True)
    baseline = {r["baseline"]: r["cpu_s"] for r in rows if r["hand"] == "parallel_jaw"}
    lines = [
        SECTION,
        "",
        "The pipeline per hand and object, stand-in grasps (seed 0), the batch's "
        "short trials (3 ms step, 1 s lift, 1 s hold). A hand is a registered name or a "
        "description file (`models/*.yaml`, and `tests/held_back/urdf_jaw.yaml`, a URDF "
        "gripper written from docs/hands.md alone). `held` = the combined trial held "
        "(after position and force optimisation); `before` = mean initial squeeze (per finger "
        "for the two- and three-finger hands, the stand-in's range: the parallel jaw's and "
        "three-finger hand's 75-160 N, the Panda's 10-20 N, the Robotiq's 20-235 N, a "
        "description file's its `standin_squeeze_range` or 1/7-2/7 of its force limit; the "
        "largest fingertip force for the Allegro, its stand-in's 6-10 N), `after` = the "
        "combined trial's squeeze on the same measure (the optimum x 1.08; for the Allegro "
        "the optimum planned with mu / 1.08, docs/allegro.md); force-only trials run when the "
        "force-only optimum exists and is within the hand's limit; CPU per grasp over the "
        "whole pipeline (4 simulated trials), as a ratio to the parallel jaw on the same "
        "object in this run (the Allegro: to the parallel jaw on the 2 kg cube). A row that "
        'is not ok names why in `failures` (docs/hands.md, "Verified", discusses them).',
        "",
        "| hand | object | ok | held initial | force-only trials held/run "
        "| held after optimisation | squeeze before [N] "
        "| squeeze after [N] | after/before (max) | CPU s/grasp | CPU vs parallel jaw "
        "| failures |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        ratio = r["cpu_s"] / baseline.get(r["baseline"], float("nan"))
        lines.append(
            f"| {r['hand']} | {r['object']} | {r['ok']} | {r['held_initial']} | "
            f"{r['force_only']} | {r['held_combined']} | {r['before']:.1f} | {r['after']:.1f} | "
            f"{r['ratio_max']:.2f} | {r['cpu_s']:.2f} | {ratio:.2f} | {r['failures'] or '-'} |"
        )
    write_section(SECTION, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
