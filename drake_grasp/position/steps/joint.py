"""The joint Gauss-Newton step on meshes (docs/position_optimization.md, "Joint Gauss-Newton
steps"): both residuals at once, r = [f; tau / L] with 0.5 |r|^2 = eps_f + eps_tau~."""

from __future__ import annotations

import numpy as np

from drake_grasp.position.linalg import tangent_vectors
from drake_grasp.position.state import BatchState
from drake_grasp.position.steps.moment import moment_jacobian_columns

#: Relative truncation of the joint pseudo-inverse.
JOINT_RTOL = 3e-2


def joint_gauss_newton(state: BatchState, t1, t2, curvature, length: float):
    """du = -J^+ r with the exact J = [J_f; J_tau / L] (3.17, 3.24-3.25 with the centroid
    motion), rank-truncated. Returns the displacements (B, n, 3) and the slope r' J du of the
    merit eps_f + eps_tau~ along them."""
    b, n, _ = t1.shape
    dn, cols = moment_jacobian_columns(state, t1, t2, curvature)
    jac = np.concatenate(
        [dn.reshape(b, 2 * n, 3), cols.reshape(b, 2 * n, 3) / length], axis=2
    ).transpose(0, 2, 1)  # (B, 6, 2n)
    residual = np.concatenate([state.f, state.tau / length], axis=1)  # (B, 6)
    coords = -np.einsum("bkx,bx->bk", np.linalg.pinv(jac, rtol=JOINT_RTOL), residual)
    slope = np.einsum("bx,bxk,bk->b", residual, jac, coords)
    return tangent_vectors(coords.reshape(b, n, 2), t1, t2), np.minimum(slope, 0.0)
