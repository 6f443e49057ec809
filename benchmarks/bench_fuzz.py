"""Benchmark: fuzz the public math API (issue 9, item 8) and count the outcomes.

Runs the calls of ``tests/fuzz_public_api.py`` (shapes, contacts, grasps, quality metrics,
force optimisation, cones) ``--examples`` times (default 10,000) with hypothesis, recording
instead of failing, and prints the counts: ``ok`` (finite result), ``typed`` (a drake_grasp
error), and every defect kind (``untyped:<exception>:<call>``, ``silent:<what>:<call>``).

Usage: ``python benchmarks/bench_fuzz.py [--examples 10000] [--seed 0] [--chunk 1000]``
(``--chunk`` examples per hypothesis run, seeds ``seed, seed + 1, ...``). To count the code of
another revision, put its source first on PYTHONPATH (e.g. a ``git archive`` of it).
"""

from __future__ import annotations

import argparse
import collections
import logging
import signal
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from fuzz_public_api import calls, outcome
from hypothesis import HealthCheck, given, seed, settings


class _Hang(BaseException):
    """Raised by SIGALRM in a call that runs too long (a BaseException: not 'untyped')."""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--examples", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=int, default=10, help="seconds per call")
    parser.add_argument("--chunk", type=int, default=1000, help="examples per hypothesis run")
    args = parser.parse_args(argv)
    counts: collections.Counter = collections.Counter()

    def run_chunk(chunk_seed: int, examples: int) -> None:
        @seed(chunk_seed)
        @settings(
            max_examples=examples,
            deadline=None,
            database=None,
            derandomize=False,
            suppress_health_check=list(HealthCheck),
        )
        @given(call=calls())
        def run(call):
            name, thunk = call
            signal.alarm(args.timeout)  # a call running longer is a hang, counted as a defect
            try:
                counts[outcome(name, thunk)] += 1
            except _Hang:
                counts[f"hang:{name}"] += 1
            finally:
                signal.alarm(0)

        run()

    def on_alarm(signum, frame):
        raise _Hang

    signal.signal(signal.SIGALRM, on_alarm)
    logging.getLogger("drake").setLevel(logging.WARNING)  # Clarabel's INFO lines
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        done, index = 0, 0
        while done < args.examples:  # chunks: hypothesis slows down on one very long run
            size = min(args.chunk, args.examples - done)
            run_chunk(args.seed + index, size)
            done, index = done + size, index + 1
    elapsed = time.perf_counter() - start
    total = sum(counts.values())
    defects = {k: v for k, v in counts.items() if k not in ("ok", "typed")}
    print(f"{total} calls in {elapsed:.0f} s: ok {counts['ok']}, typed errors {counts['typed']}")
    untyped = sum(v for k, v in defects.items() if k.startswith("untyped"))
    silent = sum(v for k, v in defects.items() if k.startswith("silent"))
    hangs = sum(v for k, v in defects.items() if k.startswith("hang"))
    kinds = {k.split(":")[1] for k in defects if k.startswith("untyped")}
    print(
        f"defects: {untyped} untyped exceptions of {len(kinds)} kinds, {silent} silent "
        f"NaN/zero results, {hangs} calls over {args.timeout} s"
    )
    for key, value in sorted(defects.items(), key=lambda item: -item[1]):
        print(f"  {value:6d}  {key}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
