"""Small batched linear algebra of the position controllers' inner loop."""

from __future__ import annotations

import numpy as np

_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0


def pinv_absolute(matrix: np.ndarray, cutoff: float) -> np.ndarray:
    """Batched pseudo-inverse dropping singular values below an ABSOLUTE cutoff (for the
    dimensionless J_tau: near a configuration where the moment cannot be changed, e.g. on a
    sphere where tau = -c x f, a relative cutoff would amplify round-off)."""
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    inverse = np.where(s > cutoff, 1.0 / np.where(s > cutoff, s, 1.0), 0.0)
    return np.einsum("...ji,...j,...kj->...ik", vt, inverse, u)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (np.cross costs ~10x more on small arrays)."""
    if a.size <= 192 and b.size <= 192:  # small: one einsum call beats nine ufunc calls
        return np.einsum("ijk,...j,...k->...i", _LEVI_CIVITA, a, b)
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def tangent_vectors(coords: np.ndarray, t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """Tangent coordinates (B, n, 2) in the bases (t1, t2) (B, n, 3) as 3-vectors (B, n, 3)."""
    return coords[..., 0:1] * t1 + coords[..., 1:2] * t2
