"""Run the benchmark scripts (``make bench``); each writes its section of RESULTS.md.

The scripts are grouped by purpose:

* ``perf/``: speed, as ratios against a baseline measured in the same run;
* ``studies/``: parameter and robustness studies (time step, collision decomposition, mesh
  normals, fuzzing, the input audit, this checkout against an older revision);
* ``end_to_end/``: the pipeline, every hand, labelling, batches, unseen meshes, YCB objects.

Usage: ``python benchmarks/run_all.py [perf] [studies] [end_to_end] [ARGS...]``: the named
groups (default all), ARGS passed to every script.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
GROUPS = ("perf", "studies", "end_to_end")


def scripts(groups: tuple[str, ...] = GROUPS) -> list[Path]:
    """The benchmark scripts of ``groups``, in order."""
    return [script for group in groups for script in sorted((HERE / group).glob("*.py"))]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    groups = tuple(a for a in argv if a in GROUPS) or GROUPS
    rest = [a for a in argv if a not in GROUPS]
    failures = 0
    for script in scripts(groups):
        print(f"== {script.relative_to(HERE)}", flush=True)
        failures += subprocess.call([sys.executable, str(script), *rest]) != 0
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
