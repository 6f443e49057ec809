"""The second opinion's disagreements, rerun one factor at a time in each engine.

``second_opinion.py`` leaves one class of disagreement: grasps Drake drops after the object
turned more than 0.25 rad in the hand, which MuJoCo holds. This script reruns exactly those
grasps (the rows of a second-opinion run's ``second_opinion.csv`` where the two verdicts
differ, its ``<object>.h5`` files and the same generated objects) with Drake's pads, step and
MuJoCo's friction law switched one at a time, so the class is explained by measurement:

* Drake (the label's own trials, ``field.label.build_tasks`` / ``label_task.trial_for``):
  as labelled (point pads, 1.5 ms), the hydroelastic pads (``panda_hydroelastic``: a
  pressure patch with torsional friction), a 0.5 ms step (SAP's creep a third);
* MuJoCo (``benchmarks/crosscheck/mujoco_panda.py``): the harness as run (condim 4:
  torsional friction gamma f_n; a noslip pass; impratio 10), each of those three back at
  MuJoCo's default, and all three together (MuJoCo's own friction law: condim 3, no noslip,
  impratio 1).

Usage: ``python benchmarks/studies/second_opinion_pivots.py --from DIR [--no-write]``, DIR a
``second_opinion.py --coupled --out DIR`` folder (about 8 min of CPU for 23 grasps).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_md import write_section

SECTION = "## second opinion: the disagreements, one factor at a time"

DRAKE_VARIANTS = (
    ("as labelled (point pads, 1.5 ms)", {}),
    ("hydroelastic pads", {"hand": "panda_hydroelastic"}),
    ("0.5 ms step", {"time_step": 0.0005}),
)
MUJOCO_VARIANTS = (
    ("the harness (condim 4, noslip 2, impratio 10)", {}),
    ("condim 3 (no torsional friction)", {"condim": 3}),
    ("no noslip pass", {"noslip_iterations": 0}),
    ("impratio 1", {"impratio": 1.0}),
    ("MuJoCo's friction law (all three)", {"condim": 3, "noslip_iterations": 0, "impratio": 1.0}),
)


def disagreements(folder: Path) -> pd.DataFrame:
    """The rows of a second-opinion run whose two verdicts differ."""
    frame = pd.read_csv(folder / "second_opinion.csv")
    return frame[frame["drake"] != frame["mujoco"]].reset_index(drop=True)


def drake_held(folder: Path, rows: pd.DataFrame, changes: dict) -> list[tuple[bool, float]]:
    """(held, protocol angle [rad]) of each row in Drake, the label's trial with ``changes``."""
    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, build_tasks
    from drake_grasp.field.label_task import task_preset, trial_for
    from drake_grasp.trials import run_grasp_trial

    out = []
    for name, group in rows.groupby("object", sort=False):
        grasps = read_grasps(folder / f"{name}.h5", mesh_root=folder)
        options = LabelOptions(protocol="shake", hand="panda", squeeze=70.0)
        tasks = {t.grasp_index: t for t in build_tasks(grasps, options)}
        for index in group["grasp_index"]:
            task = tasks[int(index)]
            trial = dataclasses.replace(trial_for(task, task_preset(task), task.squeeze), **changes)
            result = run_grasp_trial(trial)
            out.append((bool(result.held), float(result.motion_protocol_angular)))
    return out


def mujoco_held(folder: Path, rows: pd.DataFrame, overrides: dict) -> list[tuple[bool, float]]:
    """(held, protocol angle [rad]) of each row in MuJoCo (coupled fingers, 70 N), the
    harness's settings with ``overrides``."""
    import h5py
    import second_opinion as so

    from drake_grasp.field.label import object_frame_offset
    from drake_grasp.sim.trial_types import GraspTrial
    from drake_grasp.trials import grasp_object

    mjp = so.mjp
    objects = {o["name"]: o for o in so.make_objects(Path(tempfile.mkdtemp()), len(so.OBJECTS))}
    out = []
    for name, group in rows.groupby("object", sort=False):
        obj = objects[name]
        spec = GraspTrial(
            object=str(obj["path"]), mass=obj["mass"], friction=obj["friction"], hand="panda"
        )
        settings = mjp.MujocoSettings(coupled_fingers=True, **overrides)
        scene = mjp.PandaScene(mjp.MujocoObject.from_grasp_object(grasp_object(spec)), settings)
        X_OM = object_frame_offset(str(obj["path"]))
        with h5py.File(folder / f"{name}.h5", "r") as h5:
            poses = np.asarray(h5["grasps/transforms"][()], dtype=float)
        for index in group["grasp_index"]:
            result = mjp.run_trial(scene, X_OM @ poses[int(index)], 70.0, "shake")
            out.append((bool(result.held), float(result.motion_protocol_angular)))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--from", dest="folder", required=True, help="a second_opinion --out")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    folder = Path(args.folder)
    rows = disagreements(folder)
    print(f"{len(rows)} disagreements in {folder}")
    lines = [
        SECTION,
        "",
        f"The {len(rows)} grasps `second_opinion.py --coupled --out {folder}` labels differently "
        "(Drake: "
        + ", ".join(f"{k} {v}" for k, v in rows["drake"].value_counts().items())
        + "; MuJoCo: "
        + ", ".join(f"{k} {v}" for k, v in rows["mujoco"].value_counts().items())
        + '), rerun with one factor changed (docs/simulation.md, "Second opinion: MuJoCo"). '
        "Angle: the median turn of the object in the hand over the protocol.",
        "",
        "| engine | variant | held | median protocol angle [rad] | CPU [s] |",
        "|---|---|---:|---:|---:|",
    ]
    for engine, variants, run in (
        ("Drake", DRAKE_VARIANTS, drake_held),
        ("MuJoCo", MUJOCO_VARIANTS, mujoco_held),
    ):
        for label, changes in variants:
            start = time.process_time()
            results = run(folder, rows, changes)
            cpu = time.process_time() - start
            held = sum(h for h, _ in results)
            angle = float(np.median([a for _, a in results]))
            line = f"| {engine} | {label} | {held} / {len(results)} | {angle:.3f} | {cpu:.0f} |"
            print(line, flush=True)
            lines.append(line)
    text = "\n".join(lines) + "\n"
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
