"""The dataset user's report in summary.md: per preset, where our labels and the file's own
(``source_label``) disagree most, with the motions that say why.

For every verdict column ``held_<preset>`` of a results frame (one per preset: a run writes
its own; frames of several runs joined on ``grasp_index`` carry several) the summary shows the
confusion matrix and Cohen's kappa (:func:`drake_grasp.field.outputs.agreement`) and two
tables of the disagreements, each ranked by how firmly our simulation disagrees:

* **held by us, dropped by the source** (false positives against the source): the object
  moved least during our protocol first (``motion_protocol_linear`` when the frame has the
  graded columns, else ``object_displacement``): these are the grasps our physics holds
  surest and the source's drops;
* **dropped by us, held by the source** (false negatives): the earliest failure first
  (``failure_time`` when present), else the largest motion during the closing
  (``motion_closing_linear``), else the largest protocol motion.

A grasp whose open hand starts in the object (``failure`` "collision at start") is a verdict,
not held, with ``failure_time`` 0: it heads the second table. Each row lists the grasp's
``grasp_index``, our status, ``failure`` and ``penetration_start`` (when the frame has them)
and every motion column the frame has
(``motion_closing_linear``, ``motion_closing_angular``, ``motion_protocol_linear``,
``motion_protocol_angular``, ``failure_time``, ``load_survived``; without them
``object_displacement`` and ``object_rotation``).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

#: The graded columns read when present (the closing's motions, the protocol's, the failure).
GRADED = (
    "motion_closing_linear",
    "motion_closing_angular",
    "motion_protocol_linear",
    "motion_protocol_angular",
    "failure_time",
    "load_survived",
)

#: The motion columns of a frame without the graded ones.
PLAIN = ("object_displacement", "object_rotation")

#: Disagreements listed per table.
SHOWN = 10


def verdict_columns(frame: pd.DataFrame) -> list[str]:
    """The frame's ``held_<preset>`` columns (not the ``_refined`` ones), in order."""
    return [c for c in frame.columns if c.startswith("held_") and not c.endswith("_refined")]


def motion_columns(frame: pd.DataFrame) -> list[str]:
    """The motion columns a report lists: the graded ones present, else the plain ones."""
    graded = [c for c in GRADED if c in frame.columns]
    return graded or [c for c in PLAIN if c in frame.columns]


def _both(frame: pd.DataFrame, column: str) -> pd.DataFrame:
    """Rows with a source label and a True/False verdict in ``column``."""
    if "source_label" not in frame or column not in frame:
        return frame.iloc[0:0]
    verdict = frame[column].map(lambda v: isinstance(v, bool | np.bool_))
    return frame[frame["source_label"].notna() & verdict]


def _number(frame: pd.DataFrame, column: str) -> pd.Series:
    return pd.to_numeric(frame[column], errors="coerce") if column in frame else None


def disagreements(frame: pd.DataFrame, column: str, shown: int = SHOWN):
    """(held by us and dropped by the source, dropped by us and held by the source): the two
    DataFrames of disagreeing rows, each ranked as the module docstring says, at most
    ``shown`` rows each."""
    both = _both(frame, column)
    ours = both[column].astype(bool)
    source = both["source_label"].astype(int).astype(bool)
    held_by_us = both[ours & ~source].copy()
    dropped_by_us = both[~ours & source].copy()
    protocol_motion = "motion_protocol_linear" if "motion_protocol_linear" in both else None
    protocol_motion = protocol_motion or (
        "object_displacement" if "object_displacement" in both else None
    )
    if protocol_motion is not None and len(held_by_us):
        held_by_us["_rank"] = _number(held_by_us, protocol_motion)
        held_by_us = held_by_us.sort_values("_rank", kind="stable", na_position="last")
    if len(dropped_by_us):
        if "failure_time" in dropped_by_us and _number(dropped_by_us, "failure_time").notna().any():
            dropped_by_us["_rank"] = _number(dropped_by_us, "failure_time")
            ascending = True
        else:
            key = (
                "motion_closing_linear"
                if "motion_closing_linear" in dropped_by_us
                else protocol_motion
            )
            dropped_by_us["_rank"] = _number(dropped_by_us, key) if key else 0.0
            ascending = False
        dropped_by_us = dropped_by_us.sort_values(
            "_rank", ascending=ascending, kind="stable", na_position="last"
        )
    keep = ["grasp_index", "status", "failure", "penetration_start", *motion_columns(frame)]
    tables = []
    for table in (held_by_us, dropped_by_us):
        tables.append(table[[c for c in keep if c in table.columns]].head(shown))
    return tables[0], tables[1]


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float | np.floating):
        return f"{value:.4g}"
    return str(value).replace("|", "\\|")


def _table(rows: pd.DataFrame) -> list[str]:
    columns = list(rows.columns)
    lines = ["| " + " | ".join(f"`{c}`" for c in columns) + " |"]
    lines.append("| " + " | ".join("---" for _ in columns) + " |")
    for record in rows.to_dict("records"):
        lines.append("| " + " | ".join(_cell(record[c]) for c in columns) + " |")
    return lines


def disagreement_lines(frame: pd.DataFrame, column: str, shown: int = SHOWN) -> list[str]:
    """summary.md's lines for the disagreements of ``column`` (empty without any)."""
    held_by_us, dropped_by_us = disagreements(frame, column, shown)
    name = column.removeprefix("held_")
    lines: list[str] = []
    for title, rows, rule in (
        ("held by us, dropped by the source", held_by_us, "least protocol motion first"),
        ("dropped by us, held by the source", dropped_by_us, _drop_rule(frame)),
    ):
        if rows.empty:
            continue
        lines += ["", f"### `{name}`: {title} ({rule}; the first {len(rows)})", ""]
        lines += _table(rows)
    return lines


def _drop_rule(frame: pd.DataFrame) -> str:
    if (
        "failure_time" in frame
        and pd.to_numeric(frame["failure_time"], errors="coerce").notna().any()
    ):
        return "earliest failure first"
    if "motion_closing_linear" in frame:
        return "largest closing motion first"
    return "largest protocol motion first"


def preset_lines(frame: pd.DataFrame, column: str, figure: str | None = None) -> list[str]:
    """summary.md's section of one preset's verdicts against the source labels: the
    confusion matrix, accuracy, kappa, the figure (when given) and the disagreements; empty
    when no row has both labels."""
    from drake_grasp.field.agreement import agreement

    both = _both(frame, column)
    if both.empty:
        return []
    result = agreement(
        both["source_label"].astype(int).to_numpy(),
        both[column].astype(bool).astype(int).to_numpy(),
    )
    (tn, fp), (fn, tp) = result.matrix.tolist()
    name = column.removeprefix("held_")
    lines = [
        "",
        f"## Against the source labels: `{name}` ({result.count} grasps with both)",
        "",
        "| source \\ ours | not held | held |",
        "| --- | --- | --- |",
        f"| 0 | {tn} | {fp} |",
        f"| 1 | {fn} | {tp} |",
        "",
        f"Accuracy {result.accuracy:.3f}, Cohen's kappa {result.kappa:.3f}.",
    ]
    if figure:
        lines += ["", f"![confusion matrix]({figure})"]
    return lines + disagreement_lines(frame, column)


def _report_column(name: str) -> bool:
    """The columns a comparison reads from a results table."""
    return name in (
        "grasp_index",
        "source_label",
        "status",
        "failure",
        "penetration_start",
        *GRADED,
        *PLAIN,
    ) or (name.startswith("held_"))


def compare_markdown(paths) -> str:
    """One report over several label runs of the same file (``drake-grasp label --compare``):
    for each results table (``results.parquet`` / ``.csv``, or a folder holding
    ``results.parquet``) its presets' sections (:func:`preset_lines`), each from its own rows
    and motions; GraspInputError naming a path that is not a results table."""
    from pathlib import Path

    from drake_grasp.errors import GraspInputError
    from drake_grasp.field.tables import read_table

    lines = ["# drake-grasp label: presets against the source labels", ""]
    for raw in paths:
        path = Path(raw)
        table = path / "results.parquet" if path.is_dir() else path
        frame = read_table(table, columns=_report_column)
        columns = verdict_columns(frame)
        if "source_label" not in frame or not columns:
            raise GraspInputError(
                f"{str(table)!r} is not a label run's results (no source_label and held_<preset>)"
            )
        lines.append(f"From `{table}`: {len(frame)} grasps.")
        for column in columns:
            lines += preset_lines(frame, column) or ["", f"`{column}`: no grasp has both labels."]
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


def preset_note(preset) -> str:
    """The summary's paragraph on the run's preset: what, from where, fitted or not."""
    fitted = f"a fit: {preset.fit}" if preset.fitted else "not fitted to any dataset's labels"
    return (
        f"Preset `{preset.name}` ({preset.protocol}): {preset.description or 'no description'}. "
        f"Source: {preset.source or 'not given'}. It is {fitted}."
    )


__all__ = [
    "GRADED",
    "PLAIN",
    "SHOWN",
    "compare_markdown",
    "disagreement_lines",
    "disagreements",
    "motion_columns",
    "preset_lines",
    "preset_note",
    "verdict_columns",
]
