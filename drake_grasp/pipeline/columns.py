"""Result-row columns: contacts, per-finger forces and quality metrics as plain numbers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from drake_grasp.errors import UndecidableGraspError
from drake_grasp.mechanics import quality
from drake_grasp.mechanics.grasp import Grasp


def _force_closure(grasp: Grasp) -> bool | None:
    """The force-closure verdict, or None (an empty cell) where it cannot be decided."""
    try:
        return bool(quality.is_force_closure(grasp))
    except UndecidableGraspError:
        return None


def quality_columns(grasp: Grasp, suffix: str) -> dict:
    """Q_MSV, Q_VEW, Q_GII, epsilon (L1, 8 edges), centroid distance and force closure
    (None where :func:`~drake_grasp.mechanics.quality.is_force_closure` cannot decide)."""
    return {
        f"q_msv_{suffix}": quality.minimum_singular_value(grasp),
        f"q_vew_{suffix}": quality.ellipsoid_volume(grasp),
        f"q_gii_{suffix}": quality.isotropy_index(grasp),
        f"epsilon_{suffix}": quality.epsilon_metric(grasp),
        f"centroid_distance_{suffix}": quality.centroid_distance(grasp),
        f"force_closure_{suffix}": _force_closure(grasp),
    }


def contacts_columns(prefix: str, positions, normals) -> dict:
    row = {}
    for i, (p, n) in enumerate(zip(np.asarray(positions), np.asarray(normals))):
        for axis, value in zip("xyz", p):
            row[f"{prefix}_p{i}_{axis}"] = float(value)
        for axis, value in zip("xyz", n):
            row[f"{prefix}_n{i}_{axis}"] = float(value)
    return row


def per_finger(prefix: str, forces) -> dict:
    forces = np.asarray(forces, dtype=float)
    row = {prefix: float(np.mean(forces)) if forces.size else math.nan}
    row.update({f"{prefix}_finger{i}": float(f) for i, f in enumerate(forces)})
    return row


def edge_sweep_columns(sweep) -> dict:
    """The Table 4.1 sweep (:func:`~drake_grasp.force.edge_sweep.force_against_edges`) as
    ``normal_force_pyramid_s<k>`` and ``normal_force_exact`` with their ``_finger<i>`` columns,
    and ``edge_sweep_status``: ``ok``, or the rows that hold NaN and why (e.g.
    ``inaccurate: s=4, 8``)."""
    row = {}
    fingers = [c for c in sweep.columns if c.startswith("finger_")]
    missing: dict[str, list[str]] = {}
    for _, entry in sweep.iterrows():
        name = "exact" if entry["cone"] == "exact" else f"pyramid_s{int(entry['edges'])}"
        row.update(per_finger(f"normal_force_{name}", [entry[c] for c in fingers]))
        if entry["status"] != "ok":
            label = "exact" if entry["cone"] == "exact" else f"s={int(entry['edges'])}"
            missing.setdefault(entry["status"], []).append(label)
    row["edge_sweep_status"] = (
        "; ".join(f"{why}: {', '.join(labels)}" for why, labels in missing.items()) or "ok"
    )
    return row


def edge_sweep_table(row, edges) -> pd.DataFrame:
    """The Table 4.1 sweep of a results row (the columns :func:`edge_sweep_columns` wrote):
    ``cone``, ``edges`` (0 for exact), ``finger_<i>`` and ``mean`` [N]; empty when the row has
    none."""
    records = []
    for cone, s in [(str(int(s)), int(s)) for s in edges] + [("exact", 0)]:
        name = f"normal_force_{'exact' if cone == 'exact' else f'pyramid_s{s}'}"
        if f"{name}_finger0" not in row:
            return pd.DataFrame()
        record = {"cone": cone, "edges": s}
        i = 0
        while f"{name}_finger{i}" in row:
            record[f"finger_{i}"] = float(row[f"{name}_finger{i}"])
            i += 1
        record["mean"] = float(row[name])
        records.append(record)
    return pd.DataFrame(records)


def face_angle_columns(prefix: str, angles) -> dict:
    """Per contact, the angle between its normal and the nearest face normal of a mesh, 0
    inside an edge's or vertex's normal cone [deg] (:mod:`drake_grasp.geometry.normal_cones`)."""
    return {f"{prefix}_n{i}_face_angle_deg": float(a) for i, a in enumerate(angles)}
