"""Retraction onto the surface after a tangent step, unfolding the overshoot past an edge of a
flat face onto the next face (docs/position_optimization.md, "Retraction")."""

from __future__ import annotations

import numpy as np

from drake_grasp.position.state import BatchState


def retract(shape, length: float, state: BatchState, displacement, flat) -> np.ndarray:
    """``project(p + dp)``; on a flat face (``flat`` (B, n): contacts on K = 0 patches) a step
    that leaves the face would be clamped onto the edge, where the normal is ambiguous, so the
    overshoot ``e`` is unfolded: the projected point moves a further ``e`` along the new face,
    away from the edge, and is projected again. Curved patches use the plain projection."""
    b, n, _ = displacement.shape
    trial = (state.positions + displacement).reshape(-1, 3)
    projected = np.asarray(shape.project(trial), dtype=float)
    if not flat.any():
        return projected.reshape(b, n, 3)
    excess = trial - projected
    if not (np.abs(excess) > 1e-12 * length).any():  # nothing left a face
        return projected.reshape(b, n, 3)
    e = np.linalg.norm(excess, axis=1)
    old = state.normals.reshape(-1, 3)
    unit = excess / np.where(e > 0.0, e, 1.0)[:, None]
    away = -(old - np.einsum("ij,ij->i", old, unit)[:, None] * unit)
    away_norm = np.linalg.norm(away, axis=1)
    tol = 1e-9 * length
    unfold = flat.reshape(-1) & (e > 1e-3 * tol) & (away_norm > 1e-6)
    if unfold.any():
        rows = np.flatnonzero(unfold)
        distance = np.maximum(e[rows], 10.0 * tol)
        target = projected[rows] + (distance / away_norm[rows])[:, None] * away[rows]
        projected[rows] = np.asarray(shape.project(target), dtype=float)
    return projected.reshape(b, n, 3)
