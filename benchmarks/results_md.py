"""benchmarks/RESULTS.md: each benchmark script owns one ``## heading`` section of it."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"


def write_section(heading: str, text: str, path: Path = RESULTS) -> None:
    """Replace the section that starts with the line ``heading`` (up to the next ``## ``
    line) by ``text``, which starts with that heading; append it if there is none. The file is
    read right before writing, so sections other scripts wrote meanwhile are kept."""
    current = path.read_text() if path.exists() else "# Benchmark results\n"
    lines = current.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip() == heading), None)
    section = text.rstrip("\n") + "\n"
    if start is None:
        path.write_text(current.rstrip("\n") + "\n\n" + section)
        return
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    tail = "".join(lines[end:])
    path.write_text("".join(lines[:start]) + section + ("\n" + tail if tail else ""))
