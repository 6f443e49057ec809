"""The null-space projection of Platt, Fagg & Grupen (2010): a moment step projected into the
null space of the force Jacobian J_f = J^_f K (3.17), so that it does not undo the force
equilibrium to first order."""

from __future__ import annotations

import numpy as np

from drake_grasp.position.linalg import tangent_vectors
from drake_grasp.position.steps.force import JF_RTOL, force_jacobian


def null_space_project(direction, t1, t2, curvature) -> np.ndarray:
    """Project tangent displacements (B, n, 3) onto the null space of J_f (3.17)."""
    b, n, _ = direction.shape
    frame = np.stack([t1, t2], axis=-1)  # (B, n, 3, 2)
    jac = force_jacobian(t1, t2, curvature)
    coords = np.einsum("bixk,bix->bik", frame, direction).reshape(b, 2 * n)
    if not np.any(jac):
        return direction
    # rank-truncated pseudo-inverse: at f = 0 the force Jacobian of two contacts drops to
    # rank 2 (the antipodal manifold), and near it a tiny third singular value would
    # otherwise shrink the null space to a line.
    pinv = np.linalg.pinv(jac, rtol=JF_RTOL)  # (B, 2n, 3)
    coords = coords - np.einsum("bkx,bx->bk", pinv, np.einsum("bxk,bk->bx", jac, coords))
    return tangent_vectors(coords.reshape(b, n, 2), t1, t2)
