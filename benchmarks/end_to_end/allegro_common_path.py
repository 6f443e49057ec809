"""The Allegro on the common path (issue 17): held counts and CPU per pipeline grasp, before
and after, each as a ratio to the parallel jaw measured in the same run.

For each checkout (``--before DIR``: a checkout of main with the Allegro's own scene, trial and
stages; this one: the Allegro on the common scene, trial and stage list) and each case (the
parallel jaw on the 2 kg cube, the Allegro on the 0.3 kg cube, the potted meat can and the soup
can), run the pipeline as ``benchmarks/end_to_end/every_hand.py`` does (stand-in grasps, seed 0, the
batch's short trials, ``--workers`` processes) in a subprocess whose ``PYTHONPATH`` is that
checkout; the cases run interleaved (before, after, before, after, ...) so that the shared
machine's load falls on both alike. CPU per grasp is the rows' ``cpu_time_s`` (the grasp's own
process time, the first grasp of a worker building its scene included), the Allegro's as a
ratio to the parallel jaw of the same checkout.

Usage: ``python benchmarks/end_to_end/allegro_common_path.py --before DIR [--after DIR]
[--grasps 10] [--workers 2]`` (each DIR a checkout whose ``drake_grasp.models`` resolves to its
own ``models/``);
writes the section ``## allegro on the common path`` of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE))
from results_md import write_section  # noqa: E402

SECTION = "## allegro on the common path"
CASES = (
    ("parallel_jaw", "cube", None),
    ("allegro", "cube", 0.3),
    ("allegro", "package://drake_models/ycb/010_potted_meat_can.sdf", None),
    ("allegro", "package://drake_models/ycb/005_tomato_soup_can.sdf", None),
)

#: Run in the child: one pipeline run, its summary as one JSON line.
CHILD = """
import json, sys, tempfile
from drake_grasp.pipeline.config import PipelineConfig
from drake_grasp.pipeline.run import run_pipeline
hand, name, mass, grasps, workers = json.loads(sys.argv[1])
with tempfile.TemporaryDirectory() as out:
    run = {"grasps": grasps, "object": name, "mass": mass, "hand": hand, "out": out,
           "workers": workers}
    if hasattr(PipelineConfig, "from_mapping"):  # the nested config
        config = PipelineConfig.from_mapping({"run": run, "source": {"policy": "standin"}})
    else:  # a checkout from before it
        config = PipelineConfig(**run, policy="standin")
    frame = run_pipeline(config)
ok = frame[frame["status"] == "ok"]
count = lambda column: int(ok[column].fillna(False).astype(bool).sum()) if column in ok else 0
print(json.dumps({
    "ok": len(ok), "rows": len(frame),
    "held_initial": count("held_initial"), "held_combined": count("held_combined"),
    "squeeze_before": float(frame["squeeze_initial"].mean()),
    "squeeze_after": float(ok["squeeze_combined"].mean()),
    "cpu_s": float(frame["cpu_time_s"].mean()),
    "failures": sorted(set(frame.loc[frame["status"] != "ok", "status"].str[:90])),
}))
"""


def run_case(tree: Path, case, grasps: int, workers: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    args = json.dumps([*case, grasps, workers])
    done = subprocess.run(
        [sys.executable, "-c", CHILD, args],
        cwd=tree,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--before", type=Path, required=True)
    parser.add_argument("--after", type=Path, default=HERE.parent, help="default: this checkout")
    parser.add_argument("--grasps", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    os.environ.setdefault("DRAKE_MODELS_PATH", str(HERE.parents[1] / "shared" / "drake_models"))
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    results = {}
    for case in CASES:
        for label, tree in trees.items():
            results[label, case] = run_case(tree, case, args.grasps, args.workers)
            print(label, case, results[label, case], flush=True)
    lines = [
        SECTION,
        "",
        f"`--before` a checkout of main ({started}). Before: main with the Allegro's "
        "own scene (1 ms SAP step, the scene built for every trial), trial and stages; after: "
        "the Allegro on the common scene, trial and stage list (the batch's 3 ms step, the "
        "scene reused across a worker's trials, the regrasp without a lift as every hand's). "
        "The pipeline as in `end_to_end/every_hand.py` (stand-in grasps, seed 0); `held` = "
        "the combined trial held (after position and force optimisation); CPU per grasp = "
        "the rows' `cpu_time_s`, the Allegro's as a ratio to the parallel jaw on the 2 kg "
        "cube of the same checkout, measured interleaved in this run.",
        "",
        "| hand | object | ok before / after | held initial before / after "
        "| held after optimisation before / after | squeeze after [N] before / after "
        "| CPU s/grasp before / after | CPU vs parallel jaw before / after |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    base = {label: results[label, CASES[0]]["cpu_s"] for label in trees}
    for case in CASES:
        b, a = results["before", case], results["after", case]
        obj = case[1].rsplit("/", 1)[-1] + ("" if case[2] is None else f" {case[2]:g} kg")
        lines.append(
            f"| {case[0]} | {obj} | {b['ok']}/{b['rows']} / {a['ok']}/{a['rows']} "
            f"| {b['held_initial']} / {a['held_initial']} "
            f"| {b['held_combined']} / {a['held_combined']} "
            f"| {b['squeeze_after']:.2f} / {a['squeeze_after']:.2f} "
            f"| {b['cpu_s']:.2f} / {a['cpu_s']:.2f} "
            f"| {b['cpu_s'] / base['before']:.2f} / {a['cpu_s'] / base['after']:.2f} |"
        )
    failures = {f"{label} {case[0]} {case[1].rsplit('/', 1)[-1]}": r["failures"]
                for (label, case), r in results.items() if r["failures"]}  # fmt: skip
    if failures:
        lines += ["", "Failed rows: " + "; ".join(f"{k}: {v}" for k, v in failures.items())]
    write_section(SECTION, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
