"""What ``drake-grasp label`` writes: the results table, summary.md with the confusion matrix
against the source labels, its figure, the labelled ACRONYM copy and the --refine summary.

All functions here are pure functions of the rows (dicts, one per grasp) and write only into
the output folder. Row columns (:data:`LABEL_COLUMNS`, with ``<p>`` the protocol's name):

==========================  =============================================================
``grasp_index``             the grasp's position in the input file (array formats) or row
``grasp_id``                its identifier in the file
``source_label``            the file's 0/1 label (ACRONYM's FleX ``object_in_gripper``), or
                            empty
``held_<p>``                our label: the object held through the protocol (empty when the
                            row failed before a verdict)
``status``                  ``"ok"`` (a verdict), or why there is none (``"simulation
                            failed: ..."``, ``"worker died: ..."``)
``failure``                 why a grasp with a verdict was not held: ``"collision at
                            start"`` (the open hand intersects the object at the grasp pose
                            deeper than 5 mm: not simulated, the depth in
                            ``penetration_start``; docs/labelling.md), ``"dropped in
                            <phase>"``, ``"over the protocol's threshold"``, ``"not held at
                            the end"``; empty when held or without a verdict
``squeeze_force``           N per finger used
``object_displacement``     m, the object's motion relative to the hand at the end or at
                            the failure
``object_rotation``         rad, the same for its orientation
``motion_closing_linear``,  m, rad: the object's motion relative to the hand from the grasp
``motion_closing_angular``  pose to the end of the closing (docs/labelling.md, "Graded labels")
``motion_protocol_linear``, m, rad: the same from the end of the closing to the end of the
``motion_protocol_angular`` protocol or its failure
``failure_time``            s from the end of the closing to the failure (empty when held)
``load_survived``           N, the largest protocol load survived before the failure
``penetration_start``       m, the deepest hand-object penetration at the start pose
``q_msv``, ``epsilon``,     quality of the contacts after the closing (Q_MSV, the L1
``force_closure``           epsilon metric with 8 edges, force closure)
``pose_m00`` .. ``pose_m33``  X_OH simulated (so the table can be read back as grasps)
==========================  =============================================================

With ``--refine`` each row also has ``held_<p>_refined`` and ``squeeze_force_refined``.

Agreement with the source labels (:func:`agreement`): the confusion matrix
``[[TN, FP], [FN, TP]]`` (rows: the source's 0 / 1, columns: ours), accuracy
``(TP + TN) / n`` and Cohen's kappa ``(p_o - p_e) / (1 - p_e)`` with ``p_o`` the accuracy and
``p_e = ((TP + FN)(TP + FP) + (TN + FP)(TN + FN)) / n^2`` the agreement expected by chance
from the two label rates (p_e = 1 only when both label sets are the same constant: kappa is
then 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp import safe_io
from drake_grasp.field.agreement import Agreement, agreement, binary_labels
from drake_grasp.field.tables import POSE_COLUMNS
from drake_grasp.sim.graded import GRADED_COLUMNS


def label_columns(protocol: str) -> tuple[str, ...]:
    """The first columns of a results table, in order (module docstring)."""
    return (
        "grasp_index",
        "grasp_id",
        "source_label",
        f"held_{protocol}",
        "status",
        "failure",
        "squeeze_force",
        "object_displacement",
        "object_rotation",
        *GRADED_COLUMNS,
        "penetration_start",
        "q_msv",
        "epsilon",
        "force_closure",
    )


def results_frame(rows: list[dict], protocol: str) -> pd.DataFrame:
    """Rows -> DataFrame: :func:`label_columns` first (missing ones empty), then the refined
    columns, the pose, then anything else, sorted by ``grasp_index``."""
    frame = pd.DataFrame(rows)
    first = list(label_columns(protocol))
    for column in first:
        if column not in frame.columns:
            frame[column] = None
    refined = [c for c in (f"held_{protocol}_refined", "squeeze_force_refined") if c in frame]
    pose = [c for c in POSE_COLUMNS if c in frame.columns]
    rest = [c for c in frame.columns if c not in first + refined + pose]
    frame = frame[first + refined + pose + rest]
    if len(frame):
        frame = frame.sort_values("grasp_index", kind="stable").reset_index(drop=True)
    return frame


def write_results(frame: pd.DataFrame, out, record: Callable | None = None) -> list[Path]:
    """``results.parquet`` and ``results.csv`` (each written then renamed; the csv's formula-like
    cells neutralised: :func:`drake_grasp.pipeline.journal.write_table`)."""
    from drake_grasp.pipeline.journal import write_table

    return write_table(frame, Path(out), record)


def frame_agreement(frame: pd.DataFrame, protocol: str) -> Agreement | None:
    """:func:`agreement` over the rows with both a source label and our verdict (None when
    there are none)."""
    column = f"held_{protocol}"
    if "source_label" not in frame or column not in frame:
        return None
    both = frame[frame["source_label"].notna() & frame[column].notna()]
    if both.empty:
        return None
    return agreement(binary_labels(both["source_label"]), binary_labels(both[column]))


def confusion_figure(
    result: Agreement, path, protocol: str, record: Callable | None = None
) -> Path:
    """A PNG of the confusion matrix (counts in the cells), written by rename into its folder
    (created when absent, a link refused: :mod:`drake_grasp.safe_io`) after ``record(path)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 3.6))
    ax.imshow(result.matrix, cmap="Blues")
    for (i, j), count in np.ndenumerate(result.matrix):
        colour = "white" if count > result.matrix.max() / 2 else "black"
        ax.text(j, i, str(count), ha="center", va="center", color=colour, fontsize=14)
    ax.set_xticks([0, 1], [f"not held ({protocol})", f"held ({protocol})"])
    ax.set_yticks([0, 1], ["source 0", "source 1"])
    ax.set_title(f"accuracy {result.accuracy:.2f}, kappa {result.kappa:.2f}")
    fig.tight_layout()
    path = Path(path)
    try:
        safe_io.make_folder(path.parent, parents=True)
        if record is not None:
            record(path)
        safe_io.write_file(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    finally:
        plt.close(fig)
    return path


@dataclass(frozen=True)
class RefineSummary:
    """What ``--refine`` did (rows with both verdicts only).

    Attributes:
        failing, holding: proposals that failed / held as given.
        rescued: failing proposals that held after refinement.
        kept: holding proposals that still held after refinement.
        lost: holding proposals that did not.
        squeeze_saved: mean of (squeeze - refined squeeze) / squeeze over the grasps held
            after refinement (NaN when none).
    """

    failing: int
    holding: int
    rescued: int
    kept: int
    lost: int
    squeeze_saved: float


def refine_summary(rows, protocol: str) -> RefineSummary | None:
    """:class:`RefineSummary` of label rows with ``held_<p>_refined`` (None without any)."""
    held, refined = f"held_{protocol}", f"held_{protocol}_refined"
    pairs = [
        r
        for r in rows
        if isinstance(r.get(held), bool | np.bool_) and isinstance(r.get(refined), bool | np.bool_)
    ]
    if not pairs:
        return None
    failing = [r for r in pairs if not r[held]]
    holding = [r for r in pairs if r[held]]
    savings = [
        (r["squeeze_force"] - r["squeeze_force_refined"]) / r["squeeze_force"]
        for r in pairs
        if r[refined] and r.get("squeeze_force") and r.get("squeeze_force_refined") is not None
    ]
    return RefineSummary(
        failing=len(failing),
        holding=len(holding),
        rescued=sum(1 for r in failing if r[refined]),
        kept=sum(1 for r in holding if r[refined]),
        lost=sum(1 for r in holding if not r[refined]),
        squeeze_saved=float(np.mean(savings)) if savings else math.nan,
    )


def summary_markdown(
    frame: pd.DataFrame, protocol: str, title: str, figure: str | None, note: str | None = None
) -> str:
    """summary.md: the verdicts, the agreement with the source labels, the refine summary.
    A verdict is a row's ``held_<protocol>`` True or False: a row without one (no such column,
    a failure) is not counted as labelled. ``note``: a paragraph after the title (the
    preset's description and source: :func:`drake_grasp.field.report.preset_note`)."""
    column = f"held_{protocol}"
    n = len(frame)
    verdicts = [v for v in frame.get(column, []) if isinstance(v, bool | np.bool_)]
    lines = [f"# {title}", ""] + ([note, ""] if note else [])
    if verdicts:
        held = sum(1 for v in verdicts if v)
        lines.append(
            f"Protocol `{protocol}`: {n} grasps, {len(verdicts)} with a verdict, {held} held "
            f"({held / len(verdicts):.0%} of those)."
        )
    else:
        lines.append(f"Protocol `{protocol}`: {n} grasps, none with a verdict.")
    reasons = frame["failure"].dropna().astype(str) if n and "failure" in frame else []
    if len(reasons):  # the verdicts that are failures, by why
        lines += ["", "| not held: why | grasps |", "| --- | --- |"]
        for reason, count in (
            reasons.str.replace(r"^dropped in .*", "dropped", regex=True).value_counts().items()
        ):
            lines.append(f"| {reason} | {count} |")
    failures = frame[frame["status"] != "ok"]["status"].astype(str) if n else []
    if len(failures):  # the rows without a verdict, by why
        lines += ["", "| no verdict: status | grasps |", "| --- | --- |"]
        for status, count in failures.str.split(":").str[0].value_counts().items():
            lines.append(f"| {status} | {count} |")
    from drake_grasp.field import report

    others = [c for c in report.verdict_columns(frame) if c != column]
    for held in [column, *others]:  # per preset: the run's own first (drake_grasp.field.report)
        lines += report.preset_lines(frame, held, figure if held == column else None)
    refine = refine_summary(frame.to_dict("records"), protocol)
    if refine is not None:
        lines += [
            "",
            "## --refine",
            "",
            f"Rescued {refine.rescued} of {refine.failing} failing proposals; kept "
            f"{refine.kept} of {refine.holding} holding ones ({refine.lost} lost); squeeze "
            f"saved {refine.squeeze_saved:.0%} on average over the grasps held after refinement.",
        ]
    return "\n".join(lines) + "\n"


#: Formats whose labelled copy a label run writes: source_format -> (the module with its
#: ``grasp_count`` and ``write_labelled_copy``, the copy's name after the input's stem).
LABELLED_COPIES = {
    "acronym": ("drake_grasp.field.acronym", ".drake.h5"),
    "graspgen": ("drake_grasp.field.graspgen", ".drake.json"),
}


def labelled_copy_name(grasp_set) -> str:
    """The labelled copy's name in the output folder (an ACRONYM name for other formats, which
    write none: the name stays reserved)."""
    _, suffix = LABELLED_COPIES.get(grasp_set.source_format, LABELLED_COPIES["acronym"])
    return f"{Path(grasp_set.source_path).stem}{suffix}"


def write_labelled_copy(rows, path: Path, grasp_set, protocol: str) -> Path:
    """The input file copied to ``path`` by rename (:func:`drake_grasp.safe_io.write_file`)
    with our ``held_<protocol>`` labels beside the file's, per grasp index (1 held, 0 not,
    -1 not labelled): ACRONYM's ``grasps/qualities/drake/<protocol>``, GraspGen's
    ``grasps/drake/<protocol>``."""
    import importlib

    from drake_grasp.field.acronym import labels_column

    module = importlib.import_module(LABELLED_COPIES[grasp_set.source_format][0])
    with_index = [r for r in rows if "grasp_index" in r]
    labels = labels_column(
        module.grasp_count(grasp_set.source_path),
        [r["grasp_index"] for r in with_index],
        [r.get(f"held_{protocol}") for r in with_index],
    )
    source = grasp_set.source_path
    return safe_io.write_file(
        path, lambda tmp: module.write_labelled_copy(source, tmp, protocol, labels)
    )


__all__ = [
    "LABELLED_COPIES",
    "Agreement",
    "RefineSummary",
    "agreement",
    "confusion_figure",
    "frame_agreement",
    "label_columns",
    "labelled_copy_name",
    "refine_summary",
    "results_frame",
    "summary_markdown",
    "write_labelled_copy",
    "write_results",
]
