"""Benchmark of batches (issue 10): CPU per grasp against today's default trial, the journal's
cost, memory per worker over a run, and the Ray backend's rows against worker processes'.

Measures, in one run (the machine is shared: CPU times, and ratios against a baseline measured
in the same run, not wall times):

* baseline: one default simulated trial (``run_grasp_trial(GraspTrial(squeeze_force=40))``:
  1 ms step, approach and close, 2 s lift, 2 s hold), CPU time (median of 3), in this process;
* the same N stand-in grasps twice on K worker processes (``run_pipeline`` as ``drake-grasp
  run`` does it, journal included), with the trials as they were before issue 10 (1 ms, 2 s
  lift, 2 s hold, 20 ms logs) and as the batch runs them now (``PipelineConfig.trial_*``): CPU
  per grasp (the grasps' own ``cpu_time_s``, and ``getrusage(RUSAGE_CHILDREN)`` of the workers
  with their start-up) as a ratio to the baseline, trials per CPU-second, and whether every
  grasp's verdicts agree; each worker's resident memory after its first and its last grasp
  (read by the worker after each grasp: the rows carry it, see :func:`measured_grasp`);
* optionally (``--memory-grasps M``) a long batch: CPU per grasp, the 1,000-grasp estimate,
  memory per worker after its grasp 10, M/4 and M/2;
* the journal: the time to append (write, flush, fsync) one row;
* Ray against worker processes: the same seed through both backends, rows compared with the
  timing columns excluded (and the Ray run's wall time, which includes starting Ray).

Usage: ``python benchmarks/end_to_end/batch_cost.py [--grasps 20] [--workers 2] [--ray-grasps 4]
[--memory-grasps 0] [--no-write]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
SECTION = "## batch"
PAGE = os.sysconf("SC_PAGE_SIZE")


def measured_grasp(job, config, replay_dir):
    """``process_grasp`` plus the worker's pid and resident memory after the grasp (a
    module-level function, so spawned workers and Ray actors import it from this file)."""
    from drake_grasp.pipeline.stages import process_grasp

    row = process_grasp(job, config, replay_dir)
    row["bench_pid"] = os.getpid()
    with open("/proc/self/statm") as handle:
        row["bench_rss_mb"] = int(handle.read().split()[1]) * PAGE / 2**20
    return row


def baseline_trial_cpu(repeats: int = 3) -> float:
    from drake_grasp import GraspTrial, run_grasp_trial

    times = []
    for _ in range(repeats):
        cpu = time.process_time()
        result = run_grasp_trial(GraspTrial(squeeze_force=40.0))
        times.append(time.process_time() - cpu)
        assert result.status == "ok" and result.held, result.status
    return statistics.median(times)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


#: Today's trial settings before issue 10 (GraspTrial's defaults): 1 ms, 2 s lift, 2 s hold,
#: logs every 20 ms; the batch's defaults are PipelineConfig's trial section.
TODAY = {"time_step": 1e-3, "lift_duration": 2.0, "hold_duration": 2.0, "log_period": 0.02}


def simulated_batch(grasps: int, workers: int, settings: dict | None = None):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import run_pipeline

    out = Path(tempfile.mkdtemp(prefix="bench_batch_"))
    config = PipelineConfig.from_mapping(
        {
            "run": {"grasps": grasps, "workers": workers, "out": str(out)},
            "source": {"policy": "standin"},
            "trial": settings or {},
        }
    )
    children, own, wall = _children_cpu(), time.process_time(), time.perf_counter()
    results = run_pipeline(config, work=measured_grasp)
    wall = time.perf_counter() - wall
    cpu = (_children_cpu() - children) + (time.process_time() - own)
    return results, cpu, wall, out


def journal_append_us(rows: int = 500) -> float:
    from drake_grasp.pipeline.journal import ResultsJournal

    row = {"grasp_id": 0, "status": "ok", **{f"c{i}": float(i) for i in range(150)}}
    with tempfile.TemporaryDirectory() as folder, ResultsJournal(folder) as journal:
        start = time.perf_counter()
        for i in range(rows):
            row["grasp_id"] = i
            journal.append(row)
        return (time.perf_counter() - start) / rows * 1e6


def ray_against_process(grasps: int, workers: int, simulate: bool):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import run_pipeline

    frames, walls = {}, {}
    for backend in ("process", "ray"):
        out = tempfile.mkdtemp(prefix=f"bench_batch_{backend}_")
        run = {"grasps": grasps, "seed": 7, "workers": workers, "out": out, "simulate": simulate}
        config = PipelineConfig.from_mapping({"run": run, "source": {"policy": "standin"}})
        start = time.perf_counter()
        frames[backend] = run_pipeline(config, backend=backend)
        walls[backend] = time.perf_counter() - start
    timing = [
        c
        for c in frames["process"].columns
        if c.startswith(("time_", "real_time_rate")) or c == "cpu_time_s"
    ]
    a, b = (frames[k].drop(columns=timing) for k in ("process", "ray"))
    try:
        pd.testing.assert_frame_equal(a, b)
        equal = "equal"
    except AssertionError as exc:
        equal = f"DIFFERENT: {str(exc).splitlines()[0]}"
    return equal, walls, len(a.columns), int((a["status"] == "ok").sum())


VERDICTS = ("status", "held_initial", "held_force_only", "held_combined")


def batch_rows(label: str, results, cpu: float, wall: float, base: float) -> list[tuple]:
    trial_columns = [c for c in results.columns if c.startswith("time_trial_")]
    trials = int(results[trial_columns].notna().to_numpy().sum())
    n = len(results)
    per_grasp = float(np.nansum(results["cpu_time_s"])) / n
    return [
        (
            f"{label}: CPU per grasp ({trials / n:.0f} trials + optimisation; the grasps' own "
            "process_time)",
            f"{per_grasp:.2f} s",
            f"**{per_grasp / base:.2f}x** the default trial",
        ),
        (
            f"{label}: CPU per grasp with worker start-up (getrusage of the workers / {n})",
            f"{cpu / n:.2f} s",
            f"{cpu / n / base:.2f}x",
        ),
        (
            f"{label}: trials per CPU-second",
            f"{trials / float(np.nansum(results['cpu_time_s'])):.2f}",
            f"{trials / float(np.nansum(results['cpu_time_s'])) * base:.2f}x the default trial's",
        ),
        (f"{label}: wall time", f"{wall:.1f} s", f"{wall / n:.2f} s per grasp"),
    ]


def memory_lines(results, at: tuple[int, ...]) -> list[str]:
    lines = []
    for pid, group in results.dropna(subset=["bench_pid"]).groupby("bench_pid", sort=False):
        rss = group["bench_rss_mb"].to_numpy()
        marks = ", ".join(
            f"{rss[min(k, len(rss)) - 1]:.0f} MB after its grasp {min(k, len(rss))}" for k in at
        )
        lines.append(f"- worker {int(pid)}: {len(rss)} grasps; resident {marks}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ray-grasps", type=int, default=4)
    parser.add_argument("--memory-grasps", type=int, default=0, help="a long batch (0: none)")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()

    base = baseline_trial_cpu()
    rows = [("baseline: one default trial (1 ms, 2 s lift, 2 s hold), CPU", f"{base:.2f} s", "1x")]
    today, cpu_t, wall_t, _ = simulated_batch(args.grasps, args.workers, TODAY)
    new, cpu_n, wall_n, out = simulated_batch(args.grasps, args.workers)
    label = f"{args.grasps} grasps"
    rows += batch_rows(f"{label}, trials as before issue 10", today, cpu_t, wall_t, base)
    rows += batch_rows(f"{label}, the batch's trials now", new, cpu_n, wall_n, base)
    rows.append(
        (
            "journal: append one row (150 columns; write, flush, fsync)",
            f"{journal_append_us():.0f} us",
            "",
        )
    )
    agreement = []
    for column in VERDICTS:
        before, now_ = (f[column].astype(str).to_numpy() for f in (today, new))
        same = int((before == now_).sum())
        agreement.append(f"`{column}` {same}/{len(new)}")
    forces = float(np.nanmax(np.abs(new["normal_force_combined"] - today["normal_force_combined"])))
    ok = new[new["status"] == "ok"]
    long_lines = []
    if args.memory_grasps:
        long, _, wall_l, _ = simulated_batch(args.memory_grasps, args.workers)
        n = len(long)
        per = float(np.nansum(long["cpu_time_s"])) / n
        long_lines = [
            f"Long batch, {n} simulated grasps on {args.workers} workers: wall {wall_l:.0f} s "
            f"(load {os.getloadavg()[0]:.1f} at the end), CPU per grasp {per:.2f} s "
            f"({per / base:.2f}x the default trial), "
            f"{int((long['status'] == 'ok').sum())}/{n} ok; 1,000 grasps at this CPU per grasp "
            f"on 2 idle cores: {1000 * per / 2 / 60:.1f} min.",
            "",
            *memory_lines(long, (10, n // (2 * args.workers), n // args.workers)),
            "",
        ]
    equal_nosim, walls_nosim, columns, n_ok = ray_against_process(
        max(args.ray_grasps, 2) * 2, args.workers, simulate=False
    )
    equal_sim, walls_sim, _, n_ok_sim = ray_against_process(
        args.ray_grasps, args.workers, simulate=True
    )
    table = ["| measurement | value | ratio |", "|---|---|---|"]
    table += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    text = "\n".join(
        [
            SECTION,
            "",
            "CPU times and ratios against the baseline measured in the same run are the figures "
            "to read, not wall times.",
            "",
            *table,
            "",
            f"The same {args.grasps} stand-in grasps (seed 0) with the trials as before and as "
            f"now: verdicts agree for {', '.join(agreement)}; combined optimum differs by at most "
            f"{forces:.2e} N; now {len(ok)}/{len(new)} ok, held combined "
            f"{ok['held_combined'].astype(bool).mean():.0%}, slip combined max "
            f"{ok['slip_combined'].max() * 1e3:.4f} mm over the 1 s hold (before: "
            f"{today['slip_combined'].max() * 1e3:.4f} mm over 2 s). Outputs in {out}.",
            "",
            "Memory per worker (resident set after each grasp, read by the worker), batch now:",
            "",
            *memory_lines(new, (1, len(new) // args.workers)),
            "",
            *long_lines,
            "Ray against worker processes (same seed, timing columns excluded):",
            "",
            f"- {max(args.ray_grasps, 2) * 2} grasps without simulation: rows {equal_nosim} "
            f"({columns} columns, {n_ok} ok); wall process {walls_nosim['process']:.1f} s, "
            f"Ray {walls_nosim['ray']:.1f} s (including starting a local Ray)",
            f"- {args.ray_grasps} simulated grasps: rows {equal_sim} ({n_ok_sim} ok); wall "
            f"process {walls_sim['process']:.1f} s, Ray {walls_sim['ray']:.1f} s",
        ]
    )
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
