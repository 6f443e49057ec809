"""The batch driver: :func:`optimize_contact_positions_batch`, the controller's step on B
grasps at once (vectorised over grasps; the same step as the one-grasp driver)."""

from __future__ import annotations

import numpy as np

from drake_grasp.position.controller import ContactPositionController, as_grasps
from drake_grasp.position.escapes import escape_rows
from drake_grasp.position.solution import BatchPositionSolution
from drake_grasp.position.stall import check_escapes, check_iterations, stall_defaults

__all__ = ["optimize_contact_positions_batch"]


def optimize_contact_positions_batch(
    shape,
    positions,
    controller: str = "switching",
    parametrization: str = "pole_free",
    tol: float = 1e-12,
    max_iterations: int = 500,
    stall_iterations: int | None = None,
    max_escapes: int | None = None,
    **options,
) -> BatchPositionSolution:
    """Run the controller on B grasps at once (vectorised over grasps; same step as
    :func:`~drake_grasp.position.optimize.optimize_contact_positions`). ``positions`` is
    (B, n, 3); start points are projected onto the surface first. Grasps leave the batch when
    converged or stalled (after up to ``max_escapes`` escapes each)."""
    controller_obj = ContactPositionController(
        shape, controller, parametrization, tol=tol, **options
    )
    points, single = as_grasps(positions)
    if single:
        points = points[None]
    check_iterations(max_iterations, "max_iterations")
    stall_iterations, max_escapes = stall_defaults(controller_obj, stall_iterations, max_escapes)
    check_iterations(stall_iterations, "stall_iterations")
    max_escapes = check_escapes(max_escapes)
    current = controller_obj.project(points)
    b = current.shape[0]
    state = controller_obj.evaluate(current)
    normals = state["normals"].copy()
    eps_f = state["eps_f"].copy()
    eps_tau = state["eps_tau"].copy()
    converged = state["converged"].copy()
    stalled = np.zeros(b, dtype=bool)
    iterations = np.zeros(b, dtype=int)
    lam = np.full(b, controller_obj.initial_step_size())
    best = eps_f + eps_tau
    since_best = np.zeros(b, dtype=int)
    escapes = np.zeros(b, dtype=int)
    running = ~converged
    for _ in range(max_iterations):
        rows = np.flatnonzero(running)
        if rows.size == 0:
            break
        state_rows = controller_obj.state_from(current[rows], normals[rows])
        allow = escapes[rows] < max_escapes
        out, after = controller_obj.advance(state_rows, lam[rows].copy(), allow)
        escaped = out["escape"]
        merit = out["eps_f"] + out["eps_tau"]
        improved = (merit < best[rows] * (1.0 - controller_obj.progress)) | escaped
        best[rows] = np.where(improved, merit, best[rows])
        since_best[rows] = np.where(improved, 0, since_best[rows] + 1)
        slow = (since_best[rows] >= stall_iterations) & ~out["converged"] & allow & ~escaped
        if controller_obj.escape and slow.any():
            # no decrease for stall_iterations steps: escape from there too
            k = np.flatnonzero(slow)
            out["next_step"] = out["next_step"].copy()
            sub_out = {key: value[k].copy() for key, value in out.items()}
            escape_rows(controller_obj, sub_out, after.take(k), np.arange(k.size), uphill=True)
            for key in out:
                out[key][k] = sub_out[key]
            escaped = out["escape"]
            merit = out["eps_f"] + out["eps_tau"]
            best[rows[k]] = np.where(escaped[k], merit[k], best[rows[k]])
            since_best[rows[k]] = np.where(escaped[k], 0, since_best[rows[k]])
        escapes[rows] += escaped
        current[rows] = out["positions"]
        normals[rows] = out["normals"]
        eps_f[rows] = out["eps_f"]
        eps_tau[rows] = out["eps_tau"]
        lam[rows] = out["next_step"]
        iterations[rows] += 1
        converged[rows] = out["converged"]
        stuck = ~out["accepted"] & ~out["converged"] & ~escaped
        stalled[rows] = stuck | (since_best[rows] >= stall_iterations)
        running[rows] = ~(out["converged"] | stalled[rows])
    return BatchPositionSolution(
        positions=current,
        normals=normals,
        force_residual=eps_f,
        moment_residual=eps_tau * controller_obj.length**2,
        scaled_moment_residual=eps_tau,
        iterations=iterations,
        converged=converged,
        stalled=stalled & ~converged,
        escapes=escapes,
    )
