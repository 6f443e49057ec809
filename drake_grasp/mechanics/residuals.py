"""Unit frictionless force and moment residuals and their Jacobians (thesis 3.1-3.27).

For n_c >= 2 contacts at surface points p_i with outward unit normals n_i:

* force residual (3.2) ``f = sum_i n_i`` and (3.1) ``eps_f = 0.5 f^T f``;
* moment residual (3.4) ``tau = sum_i r_i x n_i`` with ``r_i = p_i - c`` about the contacts'
  centroid ``c = (1/n_c) sum_i p_i``, and (3.3) ``eps_tau = 0.5 tau^T tau``.

Unit frictionless equilibrium (UFE) is ``f = 0`` and ``tau = 0``; at ``f = 0`` the moment does
not depend on the reference point, so the centroid only matters away from force equilibrium.

Jacobians are taken with respect to each contact's surface coordinates ``u_i = (du, dv)``
along its tangent frame ``(t1, t2)`` (``t1 x t2 = n``, :meth:`Shape.tangent_frame`):
``p_i(u) = p_i + du t1 + dv t2 + O(|u|^2)`` on the surface, so ``dp_i/du_i = T_i = [t1 t2]``
and ``dn_i/du_i = T_i K_i`` with ``K_i`` the Weingarten map (3.16). Columns ``2i, 2i+1`` of
each Jacobian belong to contact i; a descent step ``du_i`` moves the contact by
``T_i du_i`` (then project back onto the surface).

* (3.17) ``J_f = [T_1 K_1 ... T_n K_n] = J^_f K`` (3 x 2 n_c), exact with the real curvature:
  it is ZERO on flat faces, where moving a contact does not change its normal. The thesis'
  controller (3.19) instead uses ``J^_f = [T_1 ... T_n]`` (``K = I``, unit-sphere
  curvature): ``curvature="unit"``.
* ``J_tau`` exact (``exact=True``): with ``tau = sum_j (p_j - c) x n_j``,
  ``dtau/du_i = T_i x n_i - (1/n_c) T_i x f + r_i x (T_i K_i)`` (column-wise cross products):
  the first term is (3.26), the second is the motion of the centroid (``dc/du_i = T_i / n_c``
  enters every term, ``-sum_j dc x n_j = -dc x f``), which vanishes at force equilibrium, the
  third is the curvature term of (3.25).
* ``J_tau`` approximate (``exact=False``, the thesis' (3.26)-(3.27)): curvature and centroid
  motion dropped, ``dtau/du_i = [t1 x n, t2 x n] = [-t2, t1]``.
"""

from __future__ import annotations

import numpy as np

from drake_grasp._validation import as_finite_array, choose
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.shapes import Shape, cross, row_norm

__all__ = [
    "force_residual",
    "force_residual_jacobian",
    "force_residual_vector",
    "moment_residual",
    "moment_residual_jacobian",
    "moment_residual_vector",
]

_UNIT_TOLERANCE = 1e-6


def _as_contacts(value, name: str) -> np.ndarray:
    array = as_finite_array(value, name, shape=(None, 3))
    if array.shape[0] < 2:
        raise GraspInputError(f"{name} must hold at least 2 contacts, got {array.shape[0]}")
    return array


def _as_normals(normals) -> np.ndarray:
    n = _as_contacts(normals, "normals")
    length = row_norm(n)
    bad = np.flatnonzero(np.abs(length - 1.0) > _UNIT_TOLERANCE)
    if len(bad):
        raise GraspInputError(
            f"normals must be unit vectors; normal {int(bad[0])} has length {length[bad[0]]!r}"
        )
    return n


def force_residual_vector(normals) -> np.ndarray:
    """f = sum_i n_i (3.2), the unit frictionless force residual vector, (3,)."""
    return _as_normals(normals).sum(axis=0)


def force_residual(normals) -> float:
    """eps_f = 0.5 f^T f (3.1)."""
    f = force_residual_vector(normals)
    return 0.5 * float(f @ f)


def _positions_and_normals(positions, normals) -> tuple[np.ndarray, np.ndarray]:
    p = _as_contacts(positions, "positions")
    n = _as_normals(normals)
    if p.shape != n.shape:
        raise GraspInputError(
            f"positions and normals must have the same shape, got {p.shape} and {n.shape}"
        )
    return p, n


def moment_residual_vector(positions, normals) -> np.ndarray:
    """tau = sum_i (p_i - c) x n_i (3.4) about the centroid c = mean_i p_i, (3,)."""
    p, n = _positions_and_normals(positions, normals)
    return cross(p - p.mean(axis=0), n).sum(axis=0)


def moment_residual(positions, normals) -> float:
    """eps_tau = 0.5 tau^T tau (3.3)."""
    tau = moment_residual_vector(positions, normals)
    return 0.5 * float(tau @ tau)


def _surface_data(shape: Shape, positions, face_hint):
    if not isinstance(shape, Shape):
        raise GraspInputError(f"shape must be a drake_grasp.geometry.shapes.Shape, got {shape!r}")
    p = _as_contacts(positions, "positions")
    q, n, t1, t2 = shape.surface_frame(p, face_hint)
    frame = np.stack([t1, t2], axis=2)  # (n_c, 3, 2) = T_i
    return p, q, n, frame


def force_residual_jacobian(
    shape: Shape, positions, face_hint=None, curvature: str = "exact"
) -> np.ndarray:
    """J_f = df/du (3.15)-(3.17), (3, 2 n_c), in each contact's (t1, t2) basis.

    Args:
        shape: the object.
        positions: (n_c, 3) contact points; they are projected onto the surface first, and
            normals, frames and curvature are those at the projections.
        face_hint: optional face per contact (polyhedra), see
            :mod:`drake_grasp.geometry.polyhedron`.
        curvature: ``"exact"``: ``J_f = J^_f K`` with the shape's Weingarten maps (zero on
            flat faces); ``"unit"``: the thesis' controller Jacobian ``J^_f = [T_1 ... T_n]``
            of (3.19) (K = I).
    """
    choose(curvature, "curvature", {"exact", "unit"})
    p, _, _, frame = _surface_data(shape, positions, face_hint)
    if curvature == "exact":
        frame = frame @ shape.curvature(p, face_hint)
    return frame.transpose(1, 0, 2).reshape(3, 2 * frame.shape[0])


def moment_residual_jacobian(
    shape: Shape, positions, exact: bool = True, face_hint=None
) -> np.ndarray:
    """J_tau = dtau/du (3.24), (3, 2 n_c), in each contact's (t1, t2) basis.

    ``exact=True``: ``dtau/du_i = T_i x n_i - (1/n_c) T_i x f + r_i x (T_i K_i)`` (the module
    docstring derives it; (3.25) plus the centroid's motion). ``exact=False``: the thesis'
    approximation (3.26)-(3.27), ``[-t2, t1]`` per contact.

    Positions are projected onto the surface first (see :func:`force_residual_jacobian`).
    """
    if not isinstance(exact, bool | np.bool_):
        raise GraspInputError(f"exact must be a bool, got {exact!r}")
    p, q, n, frame = _surface_data(shape, positions, face_hint)
    if not exact:
        t1, t2 = frame[:, :, 0], frame[:, :, 1]
        return np.stack([-t2, t1], axis=1).reshape(2 * len(q), 3).T
    count = len(q)
    f = n.sum(axis=0)
    r = q - q.mean(axis=0)
    dn = frame @ shape.curvature(p, face_hint)  # (n_c, 3, 2) = dn_i/du_i
    tangents = np.swapaxes(frame, 1, 2)  # (n_c, 2, 3): rows t1, t2
    blocks = (
        cross(tangents, n[:, None, :])
        - cross(tangents, np.broadcast_to(f, tangents.shape)) / count
        + cross(np.broadcast_to(r[:, None, :], tangents.shape), np.swapaxes(dn, 1, 2))
    )  # (n_c, 2, 3): block i, column a
    return blocks.reshape(2 * count, 3).T
