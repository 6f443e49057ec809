"""benchmarks/RESULTS.md: each benchmark script owns one ``## heading`` section of it.

Every section starts with the same run line (:func:`run_line`): when it was measured, the
command that measured it and the machine's load at the start and at the end of the run, so that
a reader can rerun it and judge how much the shared machine disturbed it. Scripts import this
module at start-up (``sys.path`` holds ``benchmarks/``), which records the start.
"""

from __future__ import annotations

import datetime
import os
import shlex
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "RESULTS.md"

#: The load average (1 minute) when the benchmark started, read when this module is imported.
START_LOAD = os.getloadavg()[0]


#: ``sys.argv[0]`` of a process whose code is not a file: ``python -`` (stdin), ``python -c``.
STDIN_ARGV0 = {"-": "- (a script read from stdin)", "-c": "-c (inline code)", "": "(interactive)"}


def command_line(argv: list[str] | None = None) -> str:
    """The command that ran this process, with the script as a path from the repository root."""
    argv = list(sys.argv if argv is None else argv)
    if argv[0] in STDIN_ARGV0:  # no script file: say where the code came from
        return f"python {STDIN_ARGV0[argv[0]]}"
    script = Path(argv[0]).resolve()
    try:
        argv[0] = str(script.relative_to(HERE.parent))
    except ValueError:
        argv[0] = script.name
    return "python " + shlex.join(argv)


def run_line(
    argv: list[str] | None = None,
    now: datetime.datetime | None = None,
    load: tuple[float, float] | None = None,
) -> str:
    """The section's first line: date (UTC), the command and the load average at the start and
    at the end, on this many cores."""
    now = now or datetime.datetime.now(datetime.UTC)
    start, end = load or (START_LOAD, os.getloadavg()[0])
    return (
        f"Run {now:%Y-%m-%d %H:%M} UTC: `{command_line(argv)}`; load average {start:.1f} at the "
        f"start, {end:.1f} at the end, {os.cpu_count()} cores (shared: compare ratios, not times)."
    )


def write_section(heading: str, text: str, path: Path = RESULTS, *, run: str | None = None) -> None:
    """Replace the section that starts with the line ``heading`` (up to the next ``## ``
    line) by ``text``, which starts with that heading, with the run line (``run``, default
    :func:`run_line`) inserted after the heading (run lines the text starts with, as a
    section read back from the file does, are dropped); append it if there is none. The file is read
    right before writing, so sections other scripts wrote meanwhile are kept."""
    body = text.split("\n", 1)
    if body[0].rstrip() != heading:
        raise ValueError(f"section text must start with its heading {heading!r}")
    rest = body[1].lstrip("\n") if len(body) > 1 else ""
    while rest.startswith("Run ") and " UTC: `" in rest.split("\n", 1)[0]:
        rest = rest.split("\n", 1)[1].lstrip("\n") if "\n" in rest else ""  # one run line
    section = f"{heading}\n\n{run or run_line()}\n\n{rest}".rstrip("\n") + "\n"
    current = path.read_text() if path.exists() else "# Benchmark results\n"
    lines = current.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip() == heading), None)
    if start is None:
        path.write_text(current.rstrip("\n") + "\n\n" + section)
        return
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    tail = "".join(lines[end:])
    path.write_text("".join(lines[:start]) + section + ("\n" + tail if tail else ""))
