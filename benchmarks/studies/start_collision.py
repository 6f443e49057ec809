"""Which of ACRONYM's table grasps start in collision: a geometric pass, nothing simulated.

For every Panda grasp of ACRONYM's calibration table (../shared/acronym_calibration: read in
place, never copied; skipped when absent) the label's trial is set up exactly as ``drake-grasp
label`` sets it up (``build_tasks`` and ``trial_for``: the hand fully open at the grasp pose, no
back-off) and the open hand's overlap with the object is measured with Drake's penetration
query (the trial's own ``place``, then ``hand_object_penetration`` with the palm alone): the
depth the label compares with ``GraspTrial.max_initial_penetration`` (5 mm). A grasp deeper
than that is the label's "collision at start" failure (docs/labelling.md, "A collision at the
start"). Reported: how many, where (palm or fingers: the deepest pair with the palm alone
against the whole hand), their depths and FleX's labels for them.

Usage: ``python benchmarks/studies/start_collision.py [--grasps N] [--no-write]`` (default: all
2,000); writes the section ``## start_collision`` of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## start_collision: ACRONYM's table grasps whose open hand starts in the object"
ACRONYM = Path("/work/shared/acronym_calibration")
H5 = ACRONYM / "Table_99cf659ae2fe4b87b72437fd995483b_0.009700376721042367.h5"
#: How many of the deepest grasps the section lists.
LISTED = 15
#: The seeded sample ``label --grasps 24 --seed 0`` labels (benchmarks/RESULTS.md "acronym
#: preset against FleX"): its grasps are marked in the list.
SAMPLE = (24, 0)


def penetrations(count: int | None) -> tuple[list[dict], dict]:
    """Per grasp: its index, the whole open hand's and the palm's deepest overlap [m]."""
    import h5py

    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, build_tasks
    from drake_grasp.field.label_task import task_preset, trial_for
    from drake_grasp.hands import load_hand
    from drake_grasp.sim.grasp_pose import hand_object_penetration
    from drake_grasp.sim.scene import object_pose_transform
    from drake_grasp.sim.trial import scene_config_of
    from drake_grasp.sim.trial_runner import TrialRunner
    from drake_grasp.trials import build_scene, rest_opening

    grasps = read_grasps(H5, mesh_root=str(ACRONYM))
    tasks = build_tasks(grasps, LabelOptions(protocol="shake", hand="panda"))
    tasks = tasks[:count] if count else tasks
    with h5py.File(H5, "r") as h5:
        flex = h5["grasps/qualities/flex/object_in_gripper"][()].astype(int)
    hand, opening = load_hand("panda"), rest_opening()
    preset = task_preset(tasks[0])
    scene = None
    rows = []
    start = time.process_time()
    for task in tasks:
        trial = trial_for(task, preset, task.squeeze).validated(hand, opening)
        grasp_object = trial.grasp_object(hand, opening)
        config = scene_config_of(trial)
        if scene is None:  # one object, one hand: one scene for every grasp
            scene = build_scene(config, hand=hand)
        X_WO = object_pose_transform(config.rest_pose(hand, opening))
        closing = hand.closing(trial, grasp_object, X_WO)
        runner = TrialRunner(trial, scene)
        closing.place(runner)
        q0 = scene.plant.GetPositions(runner.plant_context, scene.gripper)
        palm = hand_object_penetration(
            scene, runner.plant_context, closing.grasp_q, q0, palm_only=True
        )
        rows.append(
            {
                "grasp_index": task.grasp_index,
                "depth": float(closing.penetration),
                "palm": float(palm),
                "flex": int(flex[task.grasp_index]),
            }
        )
    sample = grasps.sample(SAMPLE[0], SAMPLE[1])
    info = {"cpu": time.process_time() - start, "limit": trial.max_initial_penetration}
    info["sample"] = sorted(int(i) for i in sample.grasp_ids)
    return rows, info


def report(rows: list[dict], info: dict) -> str:
    limit = info["limit"]
    n = len(rows)
    deep = sorted((r for r in rows if r["depth"] > limit), key=lambda r: -r["depth"])
    touching = sum(1 for r in rows if r["depth"] > 0.0)
    palm = sum(1 for r in deep if r["palm"] >= r["depth"] - 1e-9)
    flex_held = sum(r["flex"] for r in deep)
    lines = [
        SECTION,
        "",
        f"{n} Panda grasps of ACRONYM's table, each set up as `drake-grasp label --hand panda "
        "--protocol shake` sets it up (the open hand at the grasp pose, no back-off), the "
        "overlap measured with Drake's penetration query, nothing simulated "
        f"({info['cpu']:.0f} s CPU, {1e3 * info['cpu'] / max(n, 1):.0f} ms per grasp).",
        "",
        f"**{len(deep)} of {n} start deeper than {1e3 * limit:g} mm** "
        f"({100 * len(deep) / max(n, 1):.2f} %): the label's `collision at start` failures "
        f"(a verdict, not held). Of those, the deepest overlap is the palm's in {palm} and a "
        f"finger's in {len(deep) - palm}; FleX held {flex_held} of them. {touching} grasps "
        "touch the object at all (overlap > 0). Starting in collision in the seeded sample "
        f"`--grasps {SAMPLE[0]} --seed {SAMPLE[1]}`: "
        + (
            ", ".join(str(r["grasp_index"]) for r in deep if r["grasp_index"] in info["sample"])
            or "none"
        )
        + ".",
    ]
    listed = sorted((r for r in rows if r["depth"] > 0.0), key=lambda r: -r["depth"])[:LISTED]
    if listed:
        lines += [
            "",
            f"The deepest {len(listed)} that touch (depth: the whole open hand; palm: the palm "
            "alone; FleX's `object_in_gripper`; in the sample: `--grasps "
            f"{SAMPLE[0]} --seed {SAMPLE[1]}`):",
            "",
            "| grasp_index | depth [mm] | palm [mm] | where | FleX | in the sample |",
            "|---:|---:|---:|---|---:|---|",
        ]
        for r in listed:
            where = "palm" if r["palm"] >= r["depth"] - 1e-9 else "finger"
            sampled = "yes" if r["grasp_index"] in info["sample"] else ""
            lines.append(
                f"| {r['grasp_index']} | {1e3 * r['depth']:.2f} | {1e3 * r['palm']:.2f} | "
                f"{where} | {r['flex']} | {sampled} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grasps", type=int, default=None, help="the first N (default: all)")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    if not H5.is_file():
        print(f"skipped: {H5} is absent")
        return 0
    rows, info = penetrations(args.grasps)
    text = report(rows, info)
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
