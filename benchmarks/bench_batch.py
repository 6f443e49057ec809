"""Benchmark of batches (issue 10): CPU per grasp against today's default trial, the journal's
cost, memory per worker over a run, and the Ray backend's rows against worker processes'.

Measures, in one run (the machine is shared: CPU times, and ratios against a baseline measured
in the same run, not wall times):

* baseline: one default simulated trial (``run_grasp_trial(GraspTrial(squeeze_force=40))``:
  1 ms step, approach and close, 2 s lift, 2 s hold), CPU time (median of 3), in this process;
* a simulated batch of N grasps on K worker processes (``run_pipeline`` as ``drake-grasp run``
  does it, journal included): CPU of the workers (``getrusage(RUSAGE_CHILDREN)``, they are
  reaped at the end) plus the main process, per grasp and per simulated trial, as a ratio to
  the baseline; each worker's resident memory at its first and its last grasp (read by the
  worker after each grasp: the rows carry it, see :func:`measured_grasp`);
* the journal: the time to append (write, flush, fsync) one row;
* Ray against worker processes: the same seed through both backends, rows compared with the
  timing columns excluded (and the Ray run's wall time, which includes starting Ray).

Usage: ``python benchmarks/bench_batch.py [--grasps 10] [--workers 2] [--ray-grasps 4]
[--no-write]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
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
    from drake_grasp.sim.trial import GraspTrial, run_grasp_trial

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


def simulated_batch(grasps: int, workers: int):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import run_pipeline

    out = Path(tempfile.mkdtemp(prefix="bench_batch_"))
    config = PipelineConfig(grasps=grasps, workers=workers, out=str(out))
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
        config = PipelineConfig(grasps=grasps, seed=7, workers=workers, out=out, simulate=simulate)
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


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grasps", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ray-grasps", type=int, default=4)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")

    base = baseline_trial_cpu()
    results, cpu, wall, out = simulated_batch(args.grasps, args.workers)
    ok = results[results["status"] == "ok"]
    trial_columns = [c for c in results.columns if c.startswith("time_trial_")]
    trials = int(results[trial_columns].notna().to_numpy().sum())
    per_grasp = cpu / len(results)
    rows = [
        ("baseline: one default trial (1 ms, 2 s lift, 2 s hold), CPU", f"{base:.2f} s", "1x"),
        (
            f"batch of {args.grasps} simulated grasps, {args.workers} workers: CPU per grasp "
            f"({trials / len(results):.0f} trials + optimisation)",
            f"{per_grasp:.2f} s",
            f"{per_grasp / base:.2f}x the default trial",
        ),
        (
            "trials per CPU-second (batch; baseline trial alone)",
            f"{trials / cpu:.2f}; {1 / base:.2f}",
            f"{(trials / cpu) * base:.2f}x",
        ),
        (
            f"wall time of the batch (load {load:.1f})",
            f"{wall:.1f} s",
            f"{wall / max(1, len(results)):.1f} s per grasp",
        ),
        (
            "journal: append one row (150 columns; write, flush, fsync)",
            f"{journal_append_us():.0f} us",
            "",
        ),
    ]
    memory = []
    for pid, group in results.dropna(subset=["bench_pid"]).groupby("bench_pid"):
        rss = group["bench_rss_mb"].to_numpy()
        memory.append(
            f"- worker {int(pid)}: {len(rss)} grasps, resident {rss[0]:.0f} MB after its first, "
            f"{rss[-1]:.0f} MB after its last (max {np.max(rss):.0f} MB)"
        )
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
            f"`benchmarks/bench_batch.py --grasps {args.grasps} --workers {args.workers} "
            f"--ray-grasps {args.ray_grasps}` ({now}; load average {load:.1f} on "
            f"{os.cpu_count()} cores at the start, shared with other jobs: CPU times and "
            "ratios against the baseline measured in the same run are the figures to read).",
            "",
            *table,
            "",
            f"Outcome of the simulated batch: {len(ok)}/{len(results)} ok, held combined "
            f"{ok['held_combined'].astype(bool).mean():.0%} (outputs in {out}).",
            "",
            "Memory per worker (resident set after each grasp, read by the worker):",
            "",
            *memory,
            "",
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
        write_section(text)
    return 0


def write_section(text: str) -> None:
    path = HERE / "RESULTS.md"
    current = path.read_text() if path.exists() else "# Benchmark results\n"
    if SECTION + "\n" in current:
        start = current.index(SECTION + "\n")
        rest = current[start + len(SECTION) :]
        nxt = rest.find("\n## ")
        current = current[:start] + (rest[nxt + 1 :] if nxt >= 0 else "")
    path.write_text(current.rstrip() + "\n\n" + text.rstrip() + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
