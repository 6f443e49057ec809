"""Result-row columns: contacts, per-finger forces and quality metrics as plain numbers."""

from __future__ import annotations

import math

import numpy as np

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


def face_angle_columns(prefix: str, angles) -> dict:
    """Per contact, the angle between its normal and the nearest face normal of a mesh, 0
    inside an edge's or vertex's normal cone [deg] (:mod:`drake_grasp.geometry.normal_cones`)."""
    return {f"{prefix}_n{i}_face_angle_deg": float(a) for i, a in enumerate(angles)}
