"""The backtracking line search of the pole-free controllers on the true residuals after
retraction, with the edge remedies of thesis 3.5 (docs/position_optimization.md, "Step size"
and "Edges").

Trial steps ``lambda, lambda/2, ...`` (at most ``max_backtracks`` halvings); the next step
starts at twice the accepted one when the first trial was accepted (capped at
``max_step_size``), at the accepted one otherwise, and at the initial step again when none was
acceptable.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.position.retraction import retract
from drake_grasp.position.state import BatchState, Phase
from drake_grasp.position.steps.switching import Descent

#: Armijo sufficient-decrease constant.
ARMIJO = 0.25
#: A normal "changes" (a contact changes face) when it moves by more than this.
NORMAL_CHANGE = 1e-9


def line_search(ctrl, state: BatchState, lam: np.ndarray, step: Descent) -> tuple[dict, BatchState]:
    """Search along ``step`` from ``state`` with the trial sizes ``lam`` (B,): the output dict
    of :meth:`~drake_grasp.position.controller.ContactPositionController.step_batch` (without
    the escape fields) and the evaluated state after the step."""
    b = state.positions.shape[0]
    direction, flat, moment_like = step.direction, step.flat, step.moment_like
    slope, merit0, all_flat, active = step.slope, step.merit0, step.all_flat, step.active
    out_pos = state.positions.copy()
    out_n = state.normals.copy()
    out_eps_f = state.eps_f.copy()
    out_eps_tau = state.eps_tau.copy()
    out_f = state.f.copy()
    out_tau = state.tau.copy()
    taken = np.zeros(b)
    accepted = np.zeros(b, dtype=bool)
    first_try = np.zeros(b, dtype=bool)
    alternation = np.zeros(b, dtype=bool)
    pending = active & np.any(direction != 0.0, axis=(1, 2))
    trial_lam = np.minimum(lam, ctrl.max_step_size)
    for attempt in range(ctrl.max_backtracks + 1):
        if not pending.any():
            break
        rows = np.flatnonzero(pending)
        if rows.size == b:  # every grasp still pending (always so for one grasp)
            sub = state
            disp = trial_lam[:, None, None] * direction
            new_pos = retract(ctrl.shape, ctrl.length, sub, disp, flat)
        else:
            sub = state.take(rows)
            disp = trial_lam[rows, None, None] * direction[rows]
            new_pos = retract(ctrl.shape, ctrl.length, sub, disp, flat[rows])
        new = ctrl.evaluate_batch(new_pos)
        dn = new.normals - sub.normals
        changed = np.sqrt((dn * dn).sum(axis=2)) > NORMAL_CHANGE  # np.linalg.norm
        # a contact "changes face" only from a flat patch: on a curved patch the normal
        # turns with every step (the waiting remedy below is for face changes)
        crossed = changed if ctrl.polyhedral else changed & flat[rows]
        if b == 1:  # one grasp: the acceptance test on Python floats
            ok_one, alt_one = acceptable_one(
                sub, new, changed, bool(moment_like[0]), trial_lam, slope, merit0, all_flat[0]
            )
            if ok_one:
                out_pos, out_n = new.positions, new.normals
                out_eps_f, out_eps_tau = new.eps_f, new.eps_tau
                out_f, out_tau = new.f, new.tau
                taken[0] = trial_lam[0]
                accepted[0] = True
                first_try[0] = attempt == 0
                break
            some_moved = crossed.any()
            if not alt_one and not (moment_like[0] and some_moved and not crossed.all()):
                trial_lam[0] *= 0.5  # rejected, no remedy to try: shrink
                continue
            ok, alt = np.array([ok_one]), np.array([alt_one])
        else:
            ok, alt = acceptable(
                sub,
                new,
                changed,
                moment_like[rows],
                trial_lam[rows],
                slope[rows],
                merit0[rows],
                all_flat[rows],
            )
        if alt.any():
            fixed = one_finger(ctrl, sub, disp, flat[rows], changed, alt)
            for k, (positions, state_k) in fixed.items():
                ok[k] = True
                alternation[rows[k]] = True
                _set_row(new, k, positions, state_k, 0)
        wait = moment_like[rows] & ~ok & crossed.any(axis=1) & ~crossed.all(axis=1)
        if wait.any():
            # a moment step pushing some contacts over an edge: those contacts wait on
            # their faces while the others move (section 3.5's remedy, moment phase)
            k_rows = np.flatnonzero(wait)
            frozen = disp[k_rows] * ~crossed[k_rows][..., None]
            held = sub.take(k_rows)
            moved = ctrl.evaluate_batch(
                retract(ctrl.shape, ctrl.length, held, frozen, flat[rows][k_rows])
            )
            g_rows = step.g_exact[rows][k_rows]
            wait_slope = np.einsum("bij,bij->b", g_rows, frozen) / ctrl.length**2
            merit = moved.eps_tau + moved.eps_f
            good_wait = (merit <= merit0[rows][k_rows] + ARMIJO * wait_slope) & (
                merit < merit0[rows][k_rows]
            )
            for j, k in enumerate(k_rows):
                if good_wait[j]:
                    ok[k] = True
                    alternation[rows[k]] = True
                    _set_row(new, k, moved.positions[j], moved, j)
        good = rows[ok]
        out_pos[good] = new.positions[ok]
        out_n[good] = new.normals[ok]
        out_eps_f[good] = new.eps_f[ok]
        out_eps_tau[good] = new.eps_tau[ok]
        out_f[good] = new.f[ok]
        out_tau[good] = new.tau[ok]
        taken[good] = trial_lam[good]
        accepted[good] = True
        first_try[good] = attempt == 0
        pending[good] = False
        trial_lam[pending] *= 0.5

    if b == 1:
        if not active[0]:
            next_one = lam[0]
        elif accepted[0]:
            next_one = min(2.0 * taken[0], ctrl.max_step_size) if first_try[0] else taken[0]
        else:
            next_one = ctrl.initial_step_size()
        next_lam = np.array([next_one], dtype=float)
    else:
        next_lam = np.where(
            accepted,
            np.where(first_try, np.minimum(2.0 * taken, ctrl.max_step_size), taken),
            np.full(b, ctrl.initial_step_size()),  # none acceptable: restart the search
        )
        next_lam = np.where(active, next_lam, lam)
    final = BatchState(out_pos, out_n, out_f, out_tau, out_eps_f, out_eps_tau)
    out = {
        "positions": out_pos,
        "normals": out_n,
        "phase": Phase.public(step.phase),
        "eps_f": out_eps_f,
        "eps_tau": out_eps_tau,
        "step": taken,
        "next_step": next_lam,
        "converged": ctrl.converged_mask(final),
        "accepted": accepted,
        "alternation": alternation,
    }
    return out, final


def _set_row(new: BatchState, k: int, positions, source: BatchState, j: int) -> None:
    """Row ``k`` of the trial state ``new`` replaced by row ``j`` of ``source``."""
    new.positions[k] = positions
    new.normals[k] = source.normals[j]
    new.eps_f[k] = source.eps_f[j]
    new.eps_tau[k] = source.eps_tau[j]
    new.f[k] = source.f[j]
    new.tau[k] = source.tau[j]


def acceptable(old, new, changed, moment_like, lam, slope, merit0, all_flat):
    """Acceptance test of a trial step and the edge-alternation signature.

    Force phase: eps_f strictly decreases with Armijo sufficient decrease along the true slope
    of eps_f (zero on flat faces; it rejects the near-reflections f -> -f on curved patches),
    or it is unchanged while no normal changed and every contact is on a flat patch (progress
    across a flat face, where eps_f is piecewise constant). Moment phase: Armijo decrease of
    the merit eps_tau~ + eps_f (the eps_f term rejects moment steps that break the force
    equilibrium). Alternation: a rejected force step in which two or more contacts change
    face while eps_f is unchanged (thesis 3.5, Fig. 3.1)."""
    rel = 1e-12
    decrease_f = new.eps_f < old.eps_f * (1.0 - rel) - 1e-300
    same_f = np.abs(new.eps_f - old.eps_f) <= rel * old.eps_f + 1e-30
    moved_face = changed.any(axis=1)
    armijo_f = new.eps_f <= old.eps_f + ARMIJO * lam * slope
    force_ok = (decrease_f & armijo_f) | (same_f & ~moved_face & all_flat)
    merit = new.eps_tau + new.eps_f
    moment_ok = (merit <= merit0 + ARMIJO * lam * slope) & (merit < merit0)
    ok = np.where(moment_like, moment_ok, force_ok)
    alt = (~moment_like) & (~ok) & same_f & (changed.sum(axis=1) >= 2)
    return ok, alt


def acceptable_one(old, new, changed, moment_like, lam, slope, merit0, all_flat):
    """:func:`acceptable` for one grasp (B = 1) on Python floats: the same IEEE operations in
    the same order, without a dozen array operations. Returns ``(ok, alternation)``."""
    rel = 1e-12
    old_f, new_f = float(old.eps_f[0]), float(new.eps_f[0])
    lam, slope, merit0 = float(lam[0]), float(slope[0]), float(merit0[0])
    same_f = abs(new_f - old_f) <= rel * old_f + 1e-30
    if moment_like:
        merit = float(new.eps_tau[0]) + new_f
        return (merit <= merit0 + ARMIJO * lam * slope) and (merit < merit0), False
    decrease_f = new_f < old_f * (1.0 - rel) - 1e-300
    armijo_f = new_f <= old_f + ARMIJO * lam * slope
    ok = (decrease_f and armijo_f) or (same_f and not changed.any() and bool(all_flat))
    alt = (not ok) and same_f and int(changed.sum()) >= 2
    return ok, alt


def one_finger(ctrl, sub, disp, flat, changed, alt) -> dict:
    """Section 3.5's remedy for edge alternation: move each crossing contact alone while the
    others wait, keep the best strict decrease of eps_f. Returns {row: (positions, state)}."""
    fixed = {}
    for k in np.flatnonzero(alt):
        best = None
        one = sub.take(np.array([k]))
        for i in np.flatnonzero(changed[k]):
            d = np.zeros_like(disp[k : k + 1])
            d[0, i] = disp[k, i]
            positions = retract(ctrl.shape, ctrl.length, one, d, flat[k : k + 1])
            trial = ctrl.evaluate_batch(positions)
            if trial.eps_f[0] < one.eps_f[0] * (1.0 - 1e-12) and (
                best is None or trial.eps_f[0] < best[1].eps_f[0]
            ):
                best = (positions[0], trial)
        if best is not None:
            fixed[int(k)] = best
    return fixed
