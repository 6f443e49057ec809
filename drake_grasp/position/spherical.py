"""The thesis' residual controllers in sphere coordinates (Algorithms 1-2, 3.9-3.31, 6.4-6.5).

Used by :class:`drake_grasp.position.controller.ContactPositionController` with
``parametrization="spherical"``. This is a faithful reproduction, kept beside the pole-free
default so the two can be compared; where the thesis is ambiguous the most reasonable reading is
taken and said so below.

Sphere coordinates (3.9)-(3.11), u = phi and v = theta give a right-hand frame (3.5):

    r(phi, theta) = [-sin(theta) cos(phi), sin(theta) sin(phi), cos(theta)]
    e_phi   = [sin(phi), cos(phi), 0]                                   (normalised d r / d phi)
    e_theta = [-cos(theta) cos(phi), cos(theta) sin(phi), -sin(theta)]   (= d r / d theta)
    phi = mod(atan2(r_y, -r_x), 2 pi),  theta = arccos(r_z)

Each contact i carries its own sphere, centred at ``p_i - rho n_i`` so that the contact's point
on it is its normal (section 3.2.2: "the contact position equals the contact normal in the new
frame"). One step updates the angles with the NORMALISED gradients of (3.10) while moving the
raw angles (as the thesis does), maps them back with (3.9) to ``q_i = p_i + rho (r_i' - n_i)`` and
projects q_i onto the object ("project point on sphere onto closest object surface").

* Force step, Algorithm 1 (3.19, unit curvature): [u_i, v_i] -= gamma [e_u . f, e_v . f]. As
  (6.1) notes, the assignment of (phi, theta) to (u, v) does not change this update; it is
  still computed and recorded as the algorithm prescribes.
* Moment step, Algorithm 2 (3.28 with J^_tau of 3.27): [u_i, v_i] -= gamma [-e_v . tau,
  e_u . tau]. Here the assignment matters (6.2).
* Parameter choice: the strict rule (3.20) (``e_v`` equal at contacts 1 and 2: first
  ``e_phi``, then ``e_theta``), and when neither holds the thesis' rule (6.4)-(6.5),
  ``a = |e_phi1 . e_phi2| - |e_theta1 . e_theta2|``, v = phi if a >= 0 else theta.
  Note (a finding of this reproduction): with v = phi the frame (e_theta, e_phi, n) is
  LEFT-handed (e_theta x e_phi = -n), so (3.26) has the wrong sign and the moment step with
  (3.27) ascends eps_tau instead of descending it. On a cube's opposite faces the strict rule
  always picks v = theta (right-handed), which is why the algorithm works there.
* Poles, n = +-z (phi undefined), Algorithm 1 lines 5-16: with j the other contact, if
  e_phi_j . f = 0 then phi_i = phi_j; else if e_theta_j . f = 0, phi_i is chosen so that
  e_theta_i is as close as possible to e_theta_j (equal when e_theta_j is horizontal); the
  listing leaves the remaining case open and we take phi_i = phi_j there too. When every
  contact is at a pole, phi_i = 0.
* Poles in the moment step, Algorithm 2 lines 6-24: all normals (and tau) are rotated by
  Rot(270 deg, k) (3.31), k = e_y when all contacts are at poles ("e_u" in the listing, "the
  y-axis" in the text), else k = n_j of the first contact that is not at a pole; the step is
  taken in the rotated frame and the new sphere points rotated back with R^T.
* More than two contacts (the thesis only treats two): the parameter choice compares contacts
  1 and 2, and "the other contact" j of the pole rules is the first contact not at a pole.
* Scaling: the sphere radius rho defaults to the shape's characteristic length L (the thesis
  uses a unit sphere with a 0.05 m cube; ``sphere_radius=1.0`` gives that literally), and tau is
  divided by L, so the fixed step gamma means the same for every object size.
* Step size: the thesis uses fixed steps gamma_f, gamma_tau (no line search): a step is always
  taken, except that the edge-alternation signature of Fig. 3.1 (two or more contacts change
  face and eps_f is unchanged) halves gamma_f and retries, as section 3.5 proposes ("resolved by
  reducing the step size gamma_f"); the reduced gamma_f is the controller's ``next_step_size``.
  gamma_tau is the fixed ``spherical_step``.
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.position.state import BatchState, Phase

__all__ = [
    "choose_v",
    "rotation",
    "sphere_angles",
    "sphere_gradients",
    "sphere_point",
    "spherical_force_update",
    "spherical_moment_update",
]

_POLE = 1e-12
_EQUAL = 1e-9


def sphere_angles(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(phi, theta) of unit vectors r (..., 3) by (3.11)."""
    r = np.asarray(r, dtype=float)
    phi = np.mod(np.arctan2(r[..., 1], -r[..., 0]), 2.0 * math.pi)
    theta = np.arccos(np.clip(r[..., 2], -1.0, 1.0))
    return phi, theta


def sphere_point(phi, theta) -> np.ndarray:
    """r(phi, theta) of (3.9), shape (..., 3)."""
    phi = np.asarray(phi, dtype=float)
    theta = np.asarray(theta, dtype=float)
    return np.stack(
        [-np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1
    )


def sphere_gradients(phi, theta) -> tuple[np.ndarray, np.ndarray]:
    """Normalised (e_phi, e_theta) of (3.10), each (..., 3); e_phi x e_theta = r."""
    phi = np.asarray(phi, dtype=float)
    theta = np.asarray(theta, dtype=float)
    e_phi = np.stack([np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)
    e_theta = np.stack(
        [-np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)], axis=-1
    )
    return e_phi, e_theta


def rotation(angle: float, axis) -> np.ndarray:
    """Rot(angle, k) of (3.31) (Rodrigues' formula), angle in radians, k a unit axis."""
    k = np.asarray(axis, dtype=float)
    norm = float(np.linalg.norm(k))
    if norm == 0.0:
        raise GraspInputError(f"rotation axis must be non-zero, got {axis!r}")
    kx, ky, kz = k / norm
    c, s = math.cos(angle), math.sin(angle)
    a = 1.0 - c
    return np.array(
        [
            [c + kx * kx * a, kx * ky * a - kz * s, kx * kz * a + ky * s],
            [kx * ky * a + kz * s, c + ky * ky * a, ky * kz * a - kx * s],
            [kx * kz * a - ky * s, ky * kz * a + kx * s, c + kz * kz * a],
        ]
    )


def choose_v(e_phi: np.ndarray, e_theta: np.ndarray) -> str:
    """Which angle is v: the strict rule (3.20) on contacts 0 and 1, else (6.4)-(6.5).

    Returns ``"phi"`` (u = theta, v = phi) or ``"theta"`` (u = phi, v = theta).
    """
    if np.allclose(e_phi[0], e_phi[1], atol=_EQUAL):
        return "phi"
    if np.allclose(e_theta[0], e_theta[1], atol=_EQUAL):
        return "theta"
    a = abs(float(e_phi[0] @ e_phi[1])) - abs(float(e_theta[0] @ e_theta[1]))
    return "phi" if a >= 0.0 else "theta"


def _poles(normals: np.ndarray) -> np.ndarray:
    return np.abs(normals[:, 2]) >= 1.0 - _POLE


def _pole_phi(normals, phi, theta, f) -> np.ndarray:
    """Algorithm 1 lines 5-16: the ambiguous phi of contacts at a pole (module docstring)."""
    poles = _poles(normals)
    if not poles.any():
        return phi
    phi = phi.copy()
    others = np.flatnonzero(~poles)
    if others.size == 0:
        phi[poles] = 0.0
        return phi
    j = int(others[0])
    e_phi_j, e_theta_j = sphere_gradients(phi[j], theta[j])
    for i in np.flatnonzero(poles):
        phi[i] = phi[j]
        if abs(float(e_phi_j @ f)) <= _EQUAL:
            continue
        if abs(float(e_theta_j @ f)) <= _EQUAL and math.hypot(*e_theta_j[:2]) > _EQUAL:
            # e_theta_i = s [-cos phi, sin phi, 0] with s = +1 at theta = 0, -1 at theta = pi
            s = 1.0 if normals[i, 2] > 0.0 else -1.0
            phi[i] = math.atan2(s * e_theta_j[1], -s * e_theta_j[0]) % (2.0 * math.pi)
    return phi


def spherical_force_update(normals: np.ndarray, f: np.ndarray, gamma: float):
    """Algorithm 1, one step: new unit sphere points (n, 3) and the chosen v.

    ``normals`` (n, 3) outward unit normals, ``f`` their sum (3.2), ``gamma`` the step.
    """
    phi, theta = sphere_angles(normals)
    phi = _pole_phi(normals, phi, theta, f)
    e_phi, e_theta = sphere_gradients(phi, theta)
    v = choose_v(e_phi, e_theta)  # recorded; irrelevant for the force update (6.1)
    phi_new = phi - gamma * (e_phi @ f)
    theta_new = theta - gamma * (e_theta @ f)
    return sphere_point(phi_new, theta_new), v


def spherical_moment_update(normals: np.ndarray, tau: np.ndarray, gamma: float):
    """Algorithm 2, one step: new unit sphere points (n, 3) and the chosen v.

    ``tau`` is the (scaled) moment (3.4) about the centroid; poles are handled by the 270-degree
    rotation of lines 6-24 (module docstring).
    """
    poles = _poles(normals)
    rot = None
    if poles.any():
        others = np.flatnonzero(~poles)
        axis = np.array([0.0, 1.0, 0.0]) if others.size == 0 else normals[int(others[0])]
        rot = rotation(1.5 * math.pi, axis)
        normals = normals @ rot.T
        tau = rot @ tau
    phi, theta = sphere_angles(normals)
    e_phi, e_theta = sphere_gradients(phi, theta)
    v = choose_v(e_phi, e_theta)
    if v == "theta":  # u = phi, v = theta: d tau / d u = -e_theta, d tau / d v = e_phi
        phi_new = phi - gamma * (-(e_theta @ tau))
        theta_new = theta - gamma * (e_phi @ tau)
    else:  # u = theta, v = phi: d tau / d u = -e_phi, d tau / d v = e_theta (3.27 as written)
        theta_new = theta - gamma * (-(e_phi @ tau))
        phi_new = phi - gamma * (e_theta @ tau)
    points = sphere_point(phi_new, theta_new)
    if rot is not None:
        points = points @ rot  # r = R^T r~, row-wise
    return points, v


def spherical_step_batch(ctrl, state, lam: np.ndarray) -> dict:
    """One spherical-parametrisation step for a batch (see ContactPositionController)."""
    if ctrl.controller == "null_space":
        raise GraspInputError(
            "controller 'null_space' is only defined for parametrization 'pole_free'"
        )
    b, n, _ = state.positions.shape
    phase = ctrl.phases(state)
    rho = ctrl.sphere_radius
    out_pos = state.positions.copy()
    out_n = state.normals.copy()
    out_eps_f = state.eps_f.copy()
    out_eps_tau = state.eps_tau.copy()
    taken = np.zeros(b)
    next_lam = lam.copy()
    accepted = np.zeros(b, dtype=bool)
    alternation = np.zeros(b, dtype=bool)
    gamma = lam.copy()
    pending = phase != Phase.CONVERGED
    for _ in range(ctrl.max_backtracks + 1):
        rows = np.flatnonzero(pending)
        if rows.size == 0:
            break
        targets = np.empty((rows.size, n, 3))
        for k, row in enumerate(rows):
            normals = state.normals[row]
            if phase[row] == Phase.MOMENT:
                points, _ = spherical_moment_update(
                    normals, state.tau[row] / ctrl.length, ctrl.spherical_step
                )
            else:
                points, _ = spherical_force_update(normals, state.f[row], gamma[row])
            targets[k] = state.positions[row] + rho * (points - normals)
        projected = np.asarray(ctrl.shape.project(targets.reshape(-1, 3)), dtype=float)
        new = ctrl.evaluate_batch(projected.reshape(rows.size, n, 3))
        changed = np.linalg.norm(new.normals - state.normals[rows], axis=2) > 1e-9
        same_f = np.abs(new.eps_f - state.eps_f[rows]) <= 1e-12 * state.eps_f[rows] + 1e-30
        alt = (phase[rows] == Phase.FORCE) & same_f & (changed.sum(axis=1) >= 2)
        ok = ~alt
        good = rows[ok]
        out_pos[good] = new.positions[ok]
        out_n[good] = new.normals[ok]
        out_eps_f[good] = new.eps_f[ok]
        out_eps_tau[good] = new.eps_tau[ok]
        moment = phase[good] == Phase.MOMENT
        taken[good] = np.where(moment, ctrl.spherical_step, gamma[good])
        next_lam[good] = np.where(moment, lam[good], gamma[good])
        accepted[good] = True
        pending[good] = False
        alternation[rows[alt]] = True
        gamma[pending] *= 0.5
    final = BatchState(out_pos, out_n, None, None, out_eps_f, out_eps_tau)
    return {
        "positions": out_pos,
        "normals": out_n,
        "phase": phase,
        "eps_f": out_eps_f,
        "eps_tau": out_eps_tau,
        "step": taken,
        "next_step": next_lam,
        "converged": ctrl.converged_mask(final),
        "accepted": accepted,
        "alternation": alternation,
    }
