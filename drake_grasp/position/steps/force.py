"""The force-residual step (thesis 3.19, 3.17): the gradient step with the unit-curvature
Jacobian J^_f, the Gauss-Newton step with the real J_f = J^_f K on curved patches, and the
true slope of eps_f along a step (for the line search's Armijo test)."""

from __future__ import annotations

import numpy as np

from drake_grasp.position.linalg import tangent_vectors
from drake_grasp.position.state import BatchState

#: Relative truncation of pinv(J_f): at f = 0 two contacts' J_f drops to rank 2.
JF_RTOL = 1e-2


def force_jacobian(t1, t2, curvature) -> np.ndarray:
    """J_f = J^_f K (3.17) in the tangent bases: (B, 3, 2n), columns T_i K_i."""
    b, n, _ = t1.shape
    frame = np.stack([t1, t2], axis=-1)  # (B, n, 3, 2)
    blocks = np.einsum("bixk,bikl->bixl", frame, curvature)
    return blocks.transpose(0, 2, 1, 3).reshape(b, 3, 2 * n)


def force_direction(state: BatchState, length: float) -> np.ndarray:
    """-L P_i f: (3.19) with J^_f (unit curvature) in the tangent basis."""
    n = state.normals
    f = state.f[:, None, :]
    tangential = f - np.einsum("bij,bj->bi", n, state.f)[..., None] * n
    return -length * tangential


def gauss_newton_direction(f, t1, t2, curvature) -> np.ndarray:
    """Minimum-norm Gauss-Newton step of eps_f on curved patches: J_f du = -f with the
    real J_f = J^_f K (3.17), du = -J_f^+ f (rank-truncated pseudo-inverse)."""
    b, n, _ = t1.shape
    pinv = np.linalg.pinv(force_jacobian(t1, t2, curvature), rtol=JF_RTOL)
    coords = -np.einsum("bkx,bx->bk", pinv, f).reshape(b, n, 2)
    return tangent_vectors(coords, t1, t2)


def force_slope(state: BatchState, direction, t1, t2, curvature) -> np.ndarray:
    """The true slope of eps_f along ``direction``: f . sum_i W_i d_i with
    W_i = T_i K_i T_i' (0 on flat faces)."""
    coords = np.stack(
        [
            np.einsum("bij,bij->bi", t1, direction),
            np.einsum("bij,bij->bi", t2, direction),
        ],
        axis=-1,
    )
    kd = np.einsum("bikl,bil->bik", curvature, coords)
    dn = tangent_vectors(kd, t1, t2)
    return np.einsum("bj,bj->b", state.f, dn.sum(axis=1))
