"""Escapes from stationary points that are not UFE: one contact moved elsewhere instead of
stopping (docs/position_optimization.md, "Escapes from stalls that are not UFE").

Candidates for every contact i, all evaluated in one batch: ``"opposite"`` (finger i restarted
where the ray from the others' centroid along minus the sum of their normals leaves the
object), ``"through"`` (contact i through the object along its inward normal) and
``"restart"`` (contact i at each of 16 seeded surface samples). The candidate with the lowest
eps_f + eps_tau~ is taken if it lowers that merit by the relative 1e-6.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.position.state import BatchState

#: Escape moves, in the order of their codes 0, 1, 2.
ESCAPE_KINDS = ("opposite", "through", "restart")
_ESCAPE_SAMPLES = 16  # surface samples per contact for the "restart" candidates
_ESCAPE_DECREASE = 1e-6  # an escape must lower eps_f + eps_tau~ by this relative amount
_RESTART_DISTANCE = 0.25  # an uphill restart moves a contact by at least this times L


def escape_kind_name(code: int) -> str:
    """The name of an escape kind code (-1: no escape, "")."""
    return ESCAPE_KINDS[code] if code >= 0 else ""


def escape_candidates(ctrl, state: BatchState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate grasps for an escape from each of B grasps.

    Returns ``positions`` (B, C, n, 3), each candidate one contact moved, and per candidate
    the moved contact (C,) and the kind code (C,) (index into ``ESCAPE_KINDS``)."""
    p, normals = state.positions, state.normals
    b, n, _ = p.shape
    total_p = p.sum(axis=1, keepdims=True)
    others_n = state.f[:, None, :] - normals  # sum of the other contacts' normals
    others_norm = np.linalg.norm(others_n, axis=2, keepdims=True)
    toward = np.where(others_norm > 1e-9, -others_n / np.maximum(others_norm, 1e-300), -normals)
    # "opposite": from the others' centroid (for two contacts: the other contact) along
    # minus the sum of their normals, to where the ray leaves the object
    origin = (total_p - p) / (n - 1)
    if n == 2:
        origin = p[:, ::-1]
    opposite = np.asarray(
        ctrl.shape.ray_exit(origin.reshape(-1, 3), toward.reshape(-1, 3)), dtype=float
    ).reshape(b, n, 3)
    # "through": the contact itself through the object along its inward normal
    through = np.asarray(
        ctrl.shape.ray_exit(p.reshape(-1, 3), -normals.reshape(-1, 3)), dtype=float
    ).reshape(b, n, 3)
    # fresh samples per escape (seeded by the controller's escape count, so a run is
    # deterministic): a second stall does not restart at the first one's samples
    seed = ctrl.escape_draws
    ctrl.escape_draws += 1
    samples = np.asarray(
        ctrl.shape.sample_surface(_ESCAPE_SAMPLES, np.random.default_rng(seed)), dtype=float
    )
    moved = [opposite, through]
    contact = [np.arange(n), np.arange(n)]
    kind = [np.zeros(n, dtype=int), np.ones(n, dtype=int)]
    moved.append(np.broadcast_to(samples[None, None], (b, n, _ESCAPE_SAMPLES, 3)))
    moved[2] = moved[2].transpose(0, 2, 1, 3).reshape(b, n * _ESCAPE_SAMPLES, 3)
    contact.append(np.repeat(np.arange(n)[None], _ESCAPE_SAMPLES, axis=0).reshape(-1))
    kind.append(np.full(n * _ESCAPE_SAMPLES, 2))
    new_points = np.concatenate(moved, axis=1)  # (B, C, 3)
    contact = np.concatenate(contact)
    kind = np.concatenate(kind)
    count = contact.shape[0]
    positions = np.repeat(p[:, None], count, axis=1)  # (B, C, n, 3)
    positions[:, np.arange(count), contact] = new_points
    return positions, contact, kind


def escape_rows(ctrl, out: dict, final: BatchState, rows: np.ndarray, uphill: bool = False):
    """Escape the grasps ``rows`` of a step's output in place (positions, residuals,
    converged, next step size, escape fields); returns the updated evaluated state.
    ``uphill``: when no candidate lowers the merit, restart from the best one anyway (the
    drivers, which cap the escapes per run)."""
    sub = final.take(rows)
    candidates, contact, kind = escape_candidates(ctrl, sub)
    k, count, n, _ = candidates.shape
    trial = ctrl.evaluate_batch(candidates.reshape(k * count, n, 3))
    merit = (trial.eps_f + trial.eps_tau).reshape(k, count)
    best = merit.argmin(axis=1)
    merit0 = sub.eps_f + sub.eps_tau
    good = merit[np.arange(k), best] < merit0 * (1.0 - _ESCAPE_DECREASE)
    if uphill:
        # a restart must change the grasp: the best candidate that moves a contact by at
        # least L / 4 (near a local minimum the "opposite" point is the contact itself)
        shift = np.linalg.norm(candidates - sub.positions[:, None], axis=3).max(axis=2)
        moved = shift > _RESTART_DISTANCE * ctrl.length
        merit_moved = np.where(moved, merit, np.inf)
        best = np.where(good, best, merit_moved.argmin(axis=1))
        good = good | np.isfinite(merit_moved.min(axis=1))
    if not good.any():
        return final
    pick = np.arange(k)[good] * count + best[good]
    target = rows[good]
    positions = final.positions.copy()
    normals = final.normals.copy()
    positions[target] = trial.positions[pick]
    normals[target] = trial.normals[pick]
    final = ctrl.state_from(positions, normals)
    out["positions"] = positions
    out["normals"] = normals
    out["eps_f"] = final.eps_f
    out["eps_tau"] = final.eps_tau
    out["converged"] = ctrl.converged_mask(final)
    out["next_step"] = out["next_step"].copy()
    out["next_step"][target] = ctrl.initial_step_size()
    out["escape"][target] = True
    out["escape_contact"][target] = contact[best[good]]
    out["escape_kind"][target] = kind[best[good]]
    return final
