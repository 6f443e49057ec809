"""Benchmark of ``drake-grasp label`` (issue: the field's grasps in, physics labels out).

Measured in one run, each as a ratio against one default cube trial measured in the same
run (``run_grasp_trial(GraspTrial(squeeze_force=40))``, this process, warm):

* ``lift``: ``drake-grasp label`` on an ACRONYM-layout file of N Panda grasps of the 0.5 kg
  cube (approaches drawn uniformly over the sphere, closing axis along a cube axis
  orthogonal to the approach, the pads' centre 5.6 mm short of the centre so the palm clears
  the cube), ``--workers 2``: the wall time and the CPU of the whole command (getrusage of
  the child, its workers included) per grasp;
* ``disturb6``: the same on the first M of those grasps.

Usage: ``python benchmarks/end_to_end/label_cost.py [--grasps 2000] [--disturb 40]``.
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
SECTION = "## label"


def cube_grasps(path: Path, count: int, seed: int) -> Path:
    """ACRONYM-layout Panda grasps of the cube (module docstring), labelled 1."""
    import h5py

    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(count):
        approach = rng.normal(size=3)
        approach /= np.linalg.norm(approach)
        axes = [np.eye(3)[k] for k in range(3)]
        closing = min(axes, key=lambda a: abs(a @ approach))
        closing = closing - (closing @ approach) * approach
        closing /= np.linalg.norm(closing)
        X = np.eye(4)
        X[:3, 0], X[:3, 2] = closing, approach
        X[:3, 1] = np.cross(approach, closing)
        X[:3, 3] = -(0.1034 + 0.0056) * approach
        poses.append(X)
    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = np.array(poses)
        h5["grasps/qualities/flex/object_in_gripper"] = np.ones(count, dtype=int)
        h5["object/file"] = np.bytes_("cube")
        h5["object/scale"] = 1.0
        h5["object/mass"] = 0.5
    return path


def label_run(source: Path, protocol: str, grasps: int | None) -> tuple[float, float, int]:
    """(wall s, CPU s, rows held) of one ``drake-grasp label`` command."""
    out = Path(tempfile.mkdtemp(prefix="bench_label_")) / "out"
    command = [sys.executable, "-m", "drake_grasp.cli", "label", str(source), "--object", "cube"]
    command += ["--mass", "0.5", "--protocol", protocol, "--workers", "2", "--out", str(out)]
    if grasps is not None:
        command += ["--grasps", str(grasps), "--seed", "0"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=os.environ.copy())
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    import pandas as pd

    table = pd.read_parquet(out / "results.parquet")
    return wall, cpu, int((table[f"held_{protocol}"] == True).sum())  # noqa: E712


def default_trial_cpu() -> float:
    from drake_grasp import GraspTrial, run_grasp_trial

    run_grasp_trial(GraspTrial(squeeze_force=40.0))
    cpu = time.process_time()
    run_grasp_trial(GraspTrial(squeeze_force=40.0))
    return time.process_time() - cpu


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=2000)
    parser.add_argument("--disturb", type=int, default=40)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    source = cube_grasps(Path(tempfile.mkdtemp()) / "cube.h5", args.grasps, seed=0)
    baseline = default_trial_cpu()
    lift = label_run(source, "lift", None)
    disturb = label_run(source, "disturb6", args.disturb)
    baseline_after = default_trial_cpu()
    trial = 0.5 * (baseline + baseline_after)
    lines = [
        SECTION,
        "",
        "Panda grasps of the 0.5 kg cube from directions drawn over the sphere (ACRONYM layout), "
        "`drake-grasp label --workers 2`, CPU of the whole command (workers and start-up "
        f"included). Baseline: one default cube trial, {trial:.3f} s CPU (mean of before and "
        "after).",
        "",
        "| protocol | grasps | wall [s] | CPU per grasp [s] | ratio to a default trial | held |",
        "|---|---|---|---|---|---|",
    ]
    for name, count, (wall, cpu, held) in (
        ("lift", args.grasps, lift),
        ("disturb6", args.disturb, disturb),
    ):
        per = cpu / count
        lines.append(
            f"| {name} | {count} | {wall:.1f} | {per:.3f} | {per / trial:.3f} | {held}/{count} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
