"""The moment-residual step (thesis 3.23-3.28): the exact gradient of eps_tau (3.25 with the
curvature term and the centroid's motion) or the thesis' J^_tau (3.27), and the Gauss-Newton
moment step on curved patches, optionally in the null space of J_f."""

from __future__ import annotations

import numpy as np

from drake_grasp.position.linalg import cross, pinv_absolute, tangent_vectors
from drake_grasp.position.state import BatchState
from drake_grasp.position.steps.force import JF_RTOL

#: Absolute truncation of pinv(J_tau N), dimensionless (on a sphere tau = -c x f, so
#: J_tau N ~ 0 near UFE and a relative cutoff would amplify round-off).
JTAU_CUTOFF = 1e-3


def moment_jacobian_columns(state: BatchState, t1, t2, curvature):
    """dn_i/du_a (B, n, 2, 3) and the columns of the exact J_tau (B, n, 2, 3) (3.24-3.25 plus
    the centroid motion), per contact i and tangent coordinate a."""
    n = t1.shape[1]
    frame = np.stack([t1, t2], axis=2)  # (B, n, 2, 3): rows t1, t2
    dn = np.einsum("bikl,bikx->bilx", curvature, frame)  # (B, n, 2, 3): dn_i/du_a
    shifted = state.normals - state.f[:, None, :] / n
    r = state.positions - state.positions.mean(axis=1, keepdims=True)
    cols = cross(frame, shifted[:, :, None, :]) + cross(r[:, :, None, :], dn)
    return dn, cols


def moment_gradient(state: BatchState, t1, t2, curvature, exact: bool) -> np.ndarray:
    """Gradient of eps_tau [m^2] w.r.t. each contact's tangent displacement (3.23-3.25),
    as a 3-vector in the tangent plane:
    ``g_i = P_i [(n_i - f / n_c) x tau] + W_i' (tau x (p_i - c))``, W_i = T_i K_i T_i'
    (W_i' = W_i on smooth surfaces; a mesh's interpolated normals give a non-symmetric K).
    ``exact=False``: the thesis' J^_tau' tau of (3.27), ``g_i = n_i x tau``."""
    n = state.normals
    tau = np.repeat(state.tau[:, None, :], n.shape[1], axis=1)  # one copy per contact
    if not exact:
        return cross(n, tau)  # J^_tau' tau of (3.27): [-t2.tau, t1.tau] in (t1, t2)
    count = n.shape[1]
    shifted = n - state.f[:, None, :] / count
    g = cross(shifted, tau)
    g -= np.einsum("bij,bij->bi", g, n)[..., None] * n
    if curvature is not None and np.any(curvature):
        r = state.positions - state.positions.mean(axis=1, keepdims=True)
        w = cross(tau, r)
        a = np.stack([np.einsum("bij,bij->bi", t1, w), np.einsum("bij,bij->bi", t2, w)], -1)
        # K' a: the chain rule through dn = T K du (K is not symmetric on meshes)
        ka = np.einsum("bilk,bil->bik", curvature, a)
        g += ka[..., 0:1] * t1 + ka[..., 1:2] * t2
    return g


def moment_gauss_newton(state: BatchState, t1, t2, curvature, null_space: bool):
    """Gauss-Newton moment step on curved patches: du = -J_tau^+ tau with the exact J_tau
    (3.24-3.25 plus the centroid motion), restricted to the null space of J_f for the
    null-space controller (du = -N (J_tau N)^+ tau)."""
    b, n, _ = t1.shape
    dn, cols = moment_jacobian_columns(state, t1, t2, curvature)
    jac_tau = cols.reshape(b, 2 * n, 3).transpose(0, 2, 1)  # (B, 3, 2n)
    rhs = -state.tau
    if null_space:
        jac_f = dn.reshape(b, 2 * n, 3).transpose(0, 2, 1)
        proj = np.eye(2 * n) - np.linalg.pinv(jac_f, rtol=JF_RTOL) @ jac_f
        coords = (
            proj
            @ np.einsum("bkx,bx->bk", pinv_absolute(jac_tau @ proj, JTAU_CUTOFF), rhs)[..., None]
        )
        coords = coords[..., 0]
    else:
        coords = np.einsum("bkx,bx->bk", pinv_absolute(jac_tau, JTAU_CUTOFF), rhs)
    return tangent_vectors(coords.reshape(b, n, 2), t1, t2)
