"""Benchmark of the pipeline (issue 5 section 5): `make run` defaults and a larger batch.

Measures, in one process:

* baseline: one default simulated grasp trial (``run_grasp_trial(GraspTrial())``: approach,
  close, 2 s lift, 2 s hold), wall and CPU time;
* the batch ``run_pipeline(PipelineConfig(run=RunSection(grasps=N, workers=K)))`` exactly as
  ``drake-grasp run`` does it (spawned workers, figures, replay), wall time, and the CPU time
  the grasps took (summed ``cpu_time_s``), as ratios against the baseline;
* the outcome columns that the targets talk about (held, slip, residuals, combined force).

The machine is shared: the load average at the start is recorded, and the CPU-time based
estimate ``sum(cpu_time_s) / K + startup`` of the wall time on an idle K-core machine is given
next to the measured wall time.

Usage: ``python benchmarks/end_to_end/default_run.py [--grasps 20] [--workers 2] [--no-write]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
SECTION = "## pipeline"


def baseline_trial() -> tuple[float, float, float]:
    from drake_grasp import GraspTrial, run_grasp_trial

    wall, cpu = time.perf_counter(), time.process_time()
    result = run_grasp_trial(GraspTrial(squeeze_force=40.0))
    assert result.status == "ok" and result.held, result.status
    return time.perf_counter() - wall, time.process_time() - cpu, result.simulated_time_s


def run_batch(grasps: int, workers: int):
    from drake_grasp.pipeline import PipelineConfig, run_pipeline
    from drake_grasp.pipeline.config import RunSection

    out = Path(tempfile.mkdtemp(prefix="bench_pipeline_"))
    start = time.perf_counter()
    run = RunSection(grasps=grasps, workers=workers, out=str(out))
    results = run_pipeline(PipelineConfig(run=run))
    return time.perf_counter() - start, results, out


def outcome_lines(results) -> list[str]:
    ok = results[results["status"] == "ok"]
    lines = [f"- {len(ok)}/{len(results)} grasps ok"]
    for status, count in results.loc[results["status"] != "ok", "status"].value_counts().items():
        lines.append(f"  - {count} x `{status[:120]}`")
    if not len(ok):
        return lines
    held = ok["held_combined"].astype(bool)
    slip = ok["slip_combined"].astype(float)
    lines += [
        f"- held: initial {ok['held_initial'].astype(bool).mean():.0%}, force only "
        f"{ok['held_force_only'].dropna().astype(bool).mean():.0%} "
        f"(of {ok['held_force_only'].notna().sum()} with feasible forces), combined "
        f"{held.mean():.0%}",
        f"- slip combined (held grasps): max {slip[held].max() * 1e3:.4f} mm, "
        f"mean {slip[held].mean() * 1e3:.4f} mm",
        f"- residuals optimized: max eps_f {ok['force_residual_optimized'].max():.2e}, "
        f"max eps_tau {ok['moment_residual_optimized'].max():.2e}",
        f"- combined optimum: {ok['normal_force_combined'].mean():.3f} +- "
        f"{ok['normal_force_combined'].std():.2e} N per finger (m g / (2 mu) = 29.727 N); "
        f"force only {ok['normal_force_force_only'].mean():.2f} +- "
        f"{ok['normal_force_force_only'].std():.2f} N; initial "
        f"{ok['normal_force_initial'].mean():.2f} +- {ok['normal_force_initial'].std():.2f} N",
        "- force only above initial: "
        f"{int((ok['normal_force_force_only'] > ok['normal_force_initial']).sum())} grasps",
    ]
    return lines


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, nargs="+", default=[20])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    base_wall, base_cpu, base_sim = baseline_trial()
    rows = [
        (
            f"baseline: one default trial ({base_sim:.1f} s simulated)",
            f"{base_wall:.2f} s wall, {base_cpu:.2f} s CPU",
            "1x",
        )
    ]
    outcomes = []
    for grasps in args.grasps:
        wall, results, out = run_batch(grasps, args.workers)
        cpu = float(np.nansum(results["cpu_time_s"]))
        per_grasp_cpu = cpu / len(results)
        idle_estimate = cpu / args.workers
        rows += [
            (
                f"pipeline, {grasps} grasps, {args.workers} workers: wall (measured)",
                f"{wall:.1f} s",
                f"{wall / base_wall:.1f}x baseline wall",
            ),
            (
                f"pipeline, {grasps} grasps: CPU per grasp (4 trials + optimisation)",
                f"{per_grasp_cpu:.2f} s",
                f"{per_grasp_cpu / base_cpu:.2f}x baseline CPU",
            ),
            (
                f"pipeline, {grasps} grasps: idle-machine estimate sum(CPU) / {args.workers}",
                f"{idle_estimate:.1f} s",
                f"{idle_estimate / base_cpu:.1f}x baseline CPU",
            ),
        ]
        outcomes += [f"{grasps} grasps (outputs in {out}):", "", *outcome_lines(results), ""]
    table = ["| measurement | value | ratio |", "|---|---|---|"]
    table += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    text = "\n".join(
        [
            SECTION,
            "",
            "The machine is shared with other jobs, so measured wall times are upper bounds; the "
            "CPU times depend much less on the other users.",
            "",
            *table,
            "",
            "Outcome:",
            "",
            *outcomes,
        ]
    )
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
