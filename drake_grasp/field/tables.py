"""Tables of grasps: a plain CSV/Parquet of 4x4 poses, and our own ``label`` results table.

**Pose table** (CSV or Parquet), one row per grasp::

    grasp_id, m00, m01, ..., m33        X_OH row-major, the ACRONYM Panda frame in the object's
                                        model frame (drake_grasp.field.grasp_set)
    label   (optional)                  a 0/1 source label
    score   (optional)                  a score carried into the results

**Results table** (``results.parquet`` / ``results.csv`` written by ``drake-grasp label``):
its ``grasp_id`` and ``pose_m00 .. pose_m33`` columns (the X_OH each grasp was simulated
with); the source label is its ``held_<protocol>`` column (``label_column`` names it when
there are several), so a labelled set can be labelled again under another protocol and the
two compared. Rows without a pose or whose ``status`` is not ``"ok"`` are skipped.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp.errors import GraspInputError
from drake_grasp.field.grasp_set import GraspSet, check_transforms, check_vector

MATRIX_COLUMNS = tuple(f"m{i}{j}" for i in range(4) for j in range(4))
#: The pose columns of a label results row.
POSE_COLUMNS = tuple(f"pose_{c}" for c in MATRIX_COLUMNS)


def read_table(path) -> pd.DataFrame:
    """A CSV or Parquet file as a DataFrame (GraspInputError naming the file otherwise)."""
    path = Path(path)
    if not path.is_file():
        raise GraspInputError(f"no such file: {str(path)!r}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            return pd.read_csv(path)
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(path)
    except (ValueError, OSError) as exc:  # pandas and pyarrow parse errors are ValueErrors
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise GraspInputError(f"{str(path)!r}: cannot read: {first}") from exc
    raise GraspInputError(f"{str(path)!r}: expected .csv or .parquet, got {suffix!r}")


def is_results_table(frame: pd.DataFrame) -> bool:
    return "grasp_id" in frame.columns and all(c in frame.columns for c in POSE_COLUMNS)


def _ids(frame: pd.DataFrame, path: Path) -> np.ndarray:
    ids = frame["grasp_id"].to_numpy()
    for i, value in enumerate(ids):
        if value is None or (isinstance(value, float) and math.isnan(value)):
            raise GraspInputError(f"{str(path)!r}: grasp_id[{i}]: missing")
    seen: set = set()
    for i, value in enumerate(ids):
        key = value.item() if hasattr(value, "item") else value
        if key in seen:
            raise GraspInputError(f"{str(path)!r}: grasp_id[{i}]: duplicate {key!r}")
        seen.add(key)
    return ids


def _matrices(frame: pd.DataFrame, columns, path: Path, key: str, ids):
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise GraspInputError(f"{str(path)!r}: missing column(s) {missing}")
    try:
        values = frame[list(columns)].to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise GraspInputError(f"{str(path)!r}: {key}: not numeric ({exc})") from exc
    return check_transforms(values.reshape(-1, 4, 4), path, key, index_names=list(ids))


def read_pose_table(path) -> GraspSet:
    """A pose table (module docstring)."""
    path = Path(path)
    frame = read_table(path)
    if frame.empty:
        raise GraspInputError(f"{str(path)!r}: no rows")
    if "grasp_id" not in frame.columns:
        raise GraspInputError(f"{str(path)!r}: missing column(s) ['grasp_id']")
    ids = _ids(frame, path)
    poses, fixed = _matrices(frame, MATRIX_COLUMNS, path, "m00..m33 of grasp_id", ids)
    n = len(poses)
    labels = None
    if "label" in frame.columns:
        labels = check_vector(frame["label"].to_numpy(), path, "label", n, labels=True)
    scores = check_vector(frame["score"].to_numpy(), path, "score", n) if "score" in frame else None
    return GraspSet(
        poses=poses,
        source_path=path,
        source_format="csv",
        grasp_ids=ids,
        source_labels=labels,
        scores=scores,
        reorthonormalised=fixed,
    )


def read_results_table(path, label_column: str | None = None) -> GraspSet:
    """Our own results table (module docstring)."""
    path = Path(path)
    frame = read_table(path)
    if not is_results_table(frame):
        raise GraspInputError(
            f"{str(path)!r}: not a drake-grasp label results table (needs grasp_id and "
            f"{POSE_COLUMNS[0]} .. {POSE_COLUMNS[-1]})"
        )
    keep = frame[list(POSE_COLUMNS)].notna().all(axis=1)
    if "status" in frame.columns:
        keep &= frame["status"] == "ok"
    frame = frame[keep].reset_index(drop=True)
    if frame.empty:
        raise GraspInputError(f"{str(path)!r}: no row with status 'ok' and a pose")
    held = [c for c in frame.columns if c.startswith("held_")]
    if label_column is None and len(held) > 1:
        raise GraspInputError(
            f"{str(path)!r}: several label columns {held}: choose one with label_column"
        )
    column = label_column or (held[0] if held else None)
    if column is not None and column not in frame.columns:
        raise GraspInputError(f"{str(path)!r}: no column {column!r}")
    ids = _ids(frame, path)
    poses, fixed = _matrices(frame, POSE_COLUMNS, path, "pose of grasp_id", ids)
    labels = None
    if column is not None:
        values = frame[column]
        known = values.notna().to_numpy()
        if not known.all():
            raise GraspInputError(
                f"{str(path)!r}: {column}[{int(np.flatnonzero(~known)[0])}]: missing label"
            )
        labels = check_vector(
            values.astype(float).to_numpy(), path, column, len(poses), labels=True
        )
    return GraspSet(
        poses=poses,
        source_path=path,
        source_format="results",
        grasp_ids=ids,
        source_labels=labels,
        reorthonormalised=fixed,
    )


__all__ = [
    "MATRIX_COLUMNS",
    "POSE_COLUMNS",
    "is_results_table",
    "read_pose_table",
    "read_results_table",
    "read_table",
]
