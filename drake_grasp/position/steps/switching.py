"""Which step each grasp takes (the switching rule 3.32-3.33 and its variants per controller)
and the descent direction it gives (docs/position_optimization.md, "The pole-free
controllers")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_grasp.position.state import BatchState, Phase, contact_frames
from drake_grasp.position.steps.force import force_direction, force_slope, gauss_newton_direction
from drake_grasp.position.steps.joint import joint_gauss_newton
from drake_grasp.position.steps.moment import moment_gauss_newton, moment_gradient
from drake_grasp.position.steps.null_space import null_space_project


def phase_one(ctrl, eps_f: float, eps_tau: float) -> Phase:
    """:func:`phases` for one grasp, on Python floats (the same IEEE operations)."""
    if ctrl.converged_one(eps_f, eps_tau):
        return Phase.CONVERGED
    if ctrl.controller == "force":
        return Phase.FORCE
    if ctrl.controller == "moment":
        return Phase.MOMENT
    force_left = math.sqrt(2.0 * eps_f) > ctrl.beta or (eps_tau <= ctrl.tol and eps_f > ctrl.tol)
    if ctrl.controller == "null_space":
        return Phase.NULL_SPACE if force_left else Phase.NULL_SPACE_MOMENT
    return Phase.FORCE if force_left else Phase.MOMENT


def phases(ctrl, state: BatchState) -> np.ndarray:
    """Phase per grasp from the residuals at the start of the step (3.33): the force phase
    while ||f|| > beta (or when only eps_f is left above tol), the moment phase otherwise."""
    if state.eps_f.shape[0] == 1:
        return np.array([phase_one(ctrl, float(state.eps_f[0]), float(state.eps_tau[0]))])
    done = ctrl.converged_mask(state)
    if ctrl.controller == "force":
        phase = np.full(done.shape, Phase.FORCE)
    elif ctrl.controller == "moment":
        phase = np.full(done.shape, Phase.MOMENT)
    else:
        force_norm = np.sqrt(2.0 * state.eps_f)
        force_left = (force_norm > ctrl.beta) | (
            (state.eps_tau <= ctrl.tol) & (state.eps_f > ctrl.tol)
        )
        if ctrl.controller == "null_space":
            phase = np.where(force_left, Phase.NULL_SPACE, Phase.NULL_SPACE_MOMENT)
        else:
            phase = np.where(force_left, Phase.FORCE, Phase.MOMENT)
    return np.where(done, Phase.CONVERGED, phase)


@dataclass
class Descent:
    """The step every grasp of a batch takes, before the line search.

    ``direction`` (B, n, 3) is the full step (lambda = 1); ``slope`` (B,) the slope of the
    merit along it (<= 0); ``merit0`` the merit at the start: eps_f in the force phase,
    eps_f + eps_tau~ where ``moment_like``. ``flat`` (B, n) marks contacts on K = 0 patches,
    ``all_flat`` (B,) grasps with every contact there; ``g_exact`` the exact moment gradient
    (for the waiting remedy's slope)."""

    phase: np.ndarray
    active: np.ndarray
    direction: np.ndarray
    slope: np.ndarray
    moment_like: np.ndarray
    merit0: np.ndarray
    g_exact: np.ndarray
    flat: np.ndarray
    all_flat: np.ndarray


def descent(ctrl, state: BatchState) -> Descent:
    """The descent direction of each grasp in its phase (:func:`phases`)."""
    b = state.positions.shape[0]
    phase = phases(ctrl, state)
    active = phase != Phase.CONVERGED
    if ctrl.polyhedral:  # K = 0 everywhere: no frames or curvature terms needed
        t1 = t2 = None
        curvature = None
        flat = np.ones(state.positions.shape[:2], dtype=bool)
    else:
        t1, t2, curvature = contact_frames(ctrl.shape, state)
        flat = np.all(np.abs(curvature) <= 1e-12 / ctrl.length, axis=(2, 3))

    direction = np.zeros_like(state.positions)
    moment_like = (phase == Phase.MOMENT) | (phase == Phase.NULL_SPACE_MOMENT)
    need_force = (phase == Phase.FORCE) | (phase == Phase.NULL_SPACE)
    if b == 1:  # which phases occur, without array reductions
        phase_set = {int(phase[0])}
    else:
        phase_set = set(np.unique(phase).tolist())
    any_force = Phase.FORCE in phase_set or Phase.NULL_SPACE in phase_set
    any_null_space_phase = Phase.NULL_SPACE in phase_set
    any_ns = any_null_space_phase or Phase.NULL_SPACE_MOMENT in phase_set
    any_moment = Phase.MOMENT in phase_set or Phase.NULL_SPACE_MOMENT in phase_set
    if any_force:
        direction[need_force] = force_direction(state, ctrl.length)[need_force]
        curved = need_force & ~flat.any(axis=1)
        if ctrl.force_step == "gauss_newton" and curved.any():
            direction[curved] = gauss_newton_direction(
                state.f[curved], t1[curved], t2[curved], curvature[curved]
            )
    slope = np.zeros(b)
    g_exact = np.zeros_like(state.positions)
    if any_moment or any_null_space_phase:
        g_exact = moment_gradient(state, t1, t2, curvature, exact=True)
        if ctrl.moment_jacobian == "approximate":
            g = moment_gradient(state, t1, t2, curvature, exact=False)
        else:
            g = g_exact
        moment_dir = -g
        ns = (phase == Phase.NULL_SPACE) | (phase == Phase.NULL_SPACE_MOMENT)
        if any_ns and not ctrl.polyhedral:
            moment_dir[ns] = null_space_project(moment_dir[ns], t1[ns], t2[ns], curvature[ns])
        if ctrl.force_step == "gauss_newton" and not ctrl.polyhedral:
            # null-space controller: both of its phases; switching: its moment phase,
            # taken in the tangent space of the force-equilibrium manifold
            gn = (ns | (phase == Phase.MOMENT)) & ~flat.any(axis=1)
            if gn.any():
                moment_dir[gn] = moment_gauss_newton(
                    state.take(np.flatnonzero(gn)),
                    t1[gn],
                    t2[gn],
                    curvature[gn],
                    null_space=True,
                )
        direction[moment_like] = moment_dir[moment_like]
        if any_null_space_phase:
            direction[phase == Phase.NULL_SPACE] += moment_dir[phase == Phase.NULL_SPACE]
        # Armijo slope of the merit eps_tau~ (+ eps_f, stationary there) along the step
        moment_slope = np.einsum("bij,bij->b", g_exact, moment_dir) / ctrl.length**2
        slope = np.where(moment_like, np.minimum(moment_slope, 0.0), slope)
    if any_force and not ctrl.polyhedral:
        slope = np.where(
            need_force,
            np.minimum(force_slope(state, direction, t1, t2, curvature), 0.0),
            slope,
        )
    if ctrl.joint_step and (any_force or any_moment):
        # both residuals at once where no contact is on a flat patch
        joint = active & ~flat.any(axis=1)
        if joint.any():
            k = np.flatnonzero(joint)
            direction[k], slope[k] = joint_gauss_newton(
                state.take(k), t1[k], t2[k], curvature[k], ctrl.length
            )
            moment_like = moment_like | joint
    merit0 = np.where(moment_like, state.eps_tau + state.eps_f, state.eps_f)
    # "eps_f unchanged, no normal changed" is progress only across flat faces
    all_flat = np.ones(b, dtype=bool) if ctrl.polyhedral else flat.all(axis=1)
    return Descent(phase, active, direction, slope, moment_like, merit0, g_exact, flat, all_flat)
