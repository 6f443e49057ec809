"""The contact-position controller: its state and its step (thesis ch. 3, 6).

The controllers descend the unit frictionless force and moment residuals (3.1-3.4) until both
vanish (UFE); the methods, the line search, the escapes and the scaling are described in
docs/position_optimization.md. The steps of each method are in :mod:`.steps`, the line search
in :mod:`.line_search`, the escapes in :mod:`.escapes`; the drivers over this step are
:mod:`.optimize` (one grasp) and :mod:`.batch` (B grasps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_grasp._validation import (
    as_finite_array,
    as_nonnegative_float,
    as_positive_float,
    choose,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.position.escapes import escape_kind_name, escape_rows
from drake_grasp.position.linalg import cross
from drake_grasp.position.line_search import line_search
from drake_grasp.position.stall import MESH_PROGRESS, PROGRESS
from drake_grasp.position.state import PHASE_NAMES, BatchState, contact_frames
from drake_grasp.position.steps.moment import moment_gradient
from drake_grasp.position.steps.switching import descent, phases

__all__ = ["CONTROLLERS", "PARAMETRIZATIONS", "ContactPositionController", "ControllerStep"]

CONTROLLERS = ("switching", "force", "moment", "null_space")
PARAMETRIZATIONS = ("pole_free", "spherical")


@dataclass(frozen=True, eq=False)
class ControllerStep:
    """One controller update (the quantities a periodic LeafSystem keeps and publishes).

    Attributes:
        positions: (n, 3) contact positions after the step, on the surface.
        normals: (n, 3) outward normals there.
        phase: ``"force"``, ``"moment"``, ``"null_space"`` or ``"converged"`` (the phase the
            step was taken in, chosen from the residuals at the start of the step).
        force_residual: eps_f after the step (3.1).
        moment_residual: eps_tau after the step (3.3), unscaled [m^2].
        scaled_moment_residual: eps_tau / L^2, the value compared to ``tol``.
        step_size: the dimensionless step lambda actually taken (0 if none was acceptable).
        next_step_size: the step size to pass to the next call (the initial step size again
            after a step with no acceptable trial, so the line search restarts).
        converged: both residuals required by the controller are <= tol after the step.
        accepted: a step was taken (False: no acceptable step down to the smallest trial, a
            stationary point of the controller, or already converged).
        alternation: the edge-alternation signature was seen and resolved by moving one finger.
        escape: no step was acceptable at a point that is not converged, and one contact was
            moved elsewhere instead (:mod:`drake_grasp.position.escapes`); ``positions`` are
            then the escaped ones and ``accepted`` is False.
        escape_contact: the index of the contact moved by the escape (-1: none).
        escape_kind: ``"opposite"``, ``"through"`` or ``"restart"`` ("" if no escape).
    """

    positions: np.ndarray
    normals: np.ndarray
    phase: str
    force_residual: float
    moment_residual: float
    scaled_moment_residual: float
    step_size: float
    next_step_size: float
    converged: bool
    accepted: bool = True
    alternation: bool = False
    escape: bool = False
    escape_contact: int = -1
    escape_kind: str = ""


class ContactPositionController:
    """Step-wise contact-position controller (one call per control period); the methods are
    described in docs/position_optimization.md.

    ``optimize_contact_positions`` is a loop over :meth:`step_batch`, so the simulation's
    LeafSystem (which calls :meth:`step` once per periodic update and keeps the positions and
    step size in its discrete state) and the offline optimiser cannot diverge.

    Args:
        shape: a :class:`drake_grasp.geometry.shapes.Shape`.
        controller: one of ``CONTROLLERS``: ``"switching"`` (3.32-3.33), ``"force"`` (3.19),
            ``"moment"`` (3.28) or ``"null_space"`` (Platt, Fagg & Grupen 2010).
        parametrization: ``"pole_free"`` (tangent basis + retraction) or ``"spherical"`` (the
            thesis' Algorithms 1-2, :mod:`drake_grasp.position.spherical`).
        tol: tolerance on eps_f and on the scaled eps_tau~ = eps_tau / L^2 (default 1e-12).
        beta: switching threshold on ||f|| of (3.33); default ``sqrt(2 tol)``, i.e. the moment
            phase starts once the force residual is within tolerance (a larger beta starts the
            moment phase earlier; the force phase resumes when ||f|| > beta again or when only
            eps_f is left above tol).
        max_backtracks: trial halvings per step (default 40, lambda shrinks by up to 1e12).
        max_step_size: cap on the dimensionless step (default 2).
        moment_jacobian: ``"exact"`` (default) or ``"approximate"`` (the thesis' J^_tau 3.27).
        sphere_radius, spherical_step: the spherical version's options.
        force_step: ``"gauss_newton"`` (default: Gauss-Newton force step, and null-space
            moment step, when all contacts are on curved patches) or ``"gradient"`` (the
            thesis' gradient steps everywhere).
        escape: move one contact elsewhere when no step is acceptable at a point that is not
            converged. Default: on for ``"pole_free"``, off for ``"spherical"`` (the thesis'
            algorithms are reproduced as printed).
        joint_step: take joint Gauss-Newton steps on both residuals (pole-free only).
            :func:`~drake_grasp.position.optimize.optimize_contact_positions` uses them as a
            mesh's second stage unless ``joint_step`` is given.
    """

    def __init__(
        self,
        shape,
        controller: str = "switching",
        parametrization: str = "pole_free",
        *,
        tol: float = 1e-12,
        beta: float | None = None,
        max_backtracks: int = 40,
        max_step_size: float = 2.0,
        moment_jacobian: str = "exact",
        sphere_radius: float | None = None,
        spherical_step: float = 0.25,
        force_step: str = "gauss_newton",
        escape: bool | None = None,
        joint_step: bool = False,
    ):
        for attribute in ("project", "normal", "tangent_frame", "curvature"):
            if not callable(getattr(shape, attribute, None)):
                raise GraspInputError(f"shape must be a drake_grasp Shape, got {shape!r}")
        self.shape = shape
        self.controller = choose(controller, "controller", CONTROLLERS)
        self.parametrization = choose(parametrization, "parametrization", PARAMETRIZATIONS)
        self.moment_jacobian = choose(moment_jacobian, "moment_jacobian", ("exact", "approximate"))
        self.force_step = choose(force_step, "force_step", ("gauss_newton", "gradient"))
        if self.parametrization == "spherical" and self.controller == "null_space":
            raise GraspInputError(
                "controller 'null_space' is only defined for parametrization 'pole_free'"
            )
        self.tol = positive_float(tol, "tol")
        self.beta = (
            math.sqrt(2.0 * self.tol) if beta is None else as_nonnegative_float(beta, "beta")
        )
        if isinstance(max_backtracks, bool) or not isinstance(max_backtracks, int | np.integer):
            raise GraspInputError(f"max_backtracks must be an integer, got {max_backtracks!r}")
        if max_backtracks < 0:
            raise GraspInputError(f"max_backtracks must be >= 0, got {max_backtracks!r}")
        self.max_backtracks = int(max_backtracks)
        self.max_step_size = positive_float(max_step_size, "max_step_size")
        self.length = float(shape.characteristic_length)
        #: K = 0 everywhere: no frames or curvature terms are needed.
        self.polyhedral = isinstance(shape, ConvexPolyhedron)
        self.sphere_radius = (
            self.length
            if sphere_radius is None
            else as_positive_float(sphere_radius, "sphere_radius")
        )
        self.spherical_step = positive_float(spherical_step, "spherical_step")
        if escape is None:
            escape = self.parametrization == "pole_free"
        if not isinstance(escape, bool | np.bool_):
            raise GraspInputError(f"escape must be True, False or None, got {escape!r}")
        self.escape = bool(escape)
        #: Escapes drawn so far (the seed of the next escape's surface samples).
        self.escape_draws = 0
        if not isinstance(joint_step, bool | np.bool_):
            raise GraspInputError(f"joint_step must be True or False, got {joint_step!r}")
        self.joint_step = bool(joint_step) and self.parametrization == "pole_free"
        self.interpolated = bool(getattr(shape, "interpolated_normals", False))
        self.progress = MESH_PROGRESS if self.interpolated else PROGRESS

    # ----------------------------------------------------------------------------------------
    # public step API
    def initial_step_size(self, positions=None) -> float:
        """The first dimensionless step size lambda_0 (positions accepted for the API; the
        scaling by L makes lambda_0 independent of them): 0.25 for the pole-free version, the
        fixed ``spherical_step`` gamma for the spherical one."""
        if positions is not None:
            as_grasps(positions)
        if self.parametrization == "spherical":
            return self.spherical_step
        return 0.25

    def step(self, positions, step_size: float) -> ControllerStep:
        """One controller update from ``positions`` (n, 3) with step size ``step_size``.

        ``positions`` off the surface (e.g. measured contacts) are projected onto it first; on
        the surface the projection changes nothing."""
        points, single = as_grasps(positions)
        if not single:
            raise GraspInputError(f"positions must have shape (n, 3), got {points.shape}")
        lam = as_positive_float(step_size, "step_size")
        points = np.asarray(self.shape.project(points[0]), dtype=float)[None]
        out = self.step_batch(points, np.array([lam]))
        return ControllerStep(
            positions=out["positions"][0],
            normals=out["normals"][0],
            phase=PHASE_NAMES[int(out["phase"][0])],
            force_residual=float(out["eps_f"][0]),
            moment_residual=float(out["eps_tau"][0]) * self.length**2,
            scaled_moment_residual=float(out["eps_tau"][0]),
            step_size=float(out["step"][0]),
            next_step_size=float(out["next_step"][0]),
            converged=bool(out["converged"][0]),
            accepted=bool(out["accepted"][0]),
            alternation=bool(out["alternation"][0]),
            escape=bool(out["escape"][0]),
            escape_contact=int(out["escape_contact"][0]),
            escape_kind=escape_kind_name(int(out["escape_kind"][0])),
        )

    def project(self, positions) -> np.ndarray:
        """Project (n, 3) or (B, n, 3) start points onto the surface."""
        points, _ = as_grasps(positions)
        shape = points.shape
        return np.asarray(self.shape.project(points.reshape(-1, 3)), dtype=float).reshape(shape)

    def evaluate(self, positions) -> dict:
        """Residuals of (B, n, 3) surface points: ``eps_f``, ``eps_tau`` (scaled), ``normals``."""
        points, _ = as_grasps(positions)
        state = self.evaluate_batch(points)
        return {
            "normals": state.normals,
            "eps_f": state.eps_f,
            "eps_tau": state.eps_tau,
            "converged": self.converged_mask(state),
        }

    def step_batch(
        self, positions: np.ndarray, step_size: np.ndarray, normals: np.ndarray | None = None
    ) -> dict:
        """One update of B grasps at once: ``positions`` (B, n, 3) on the surface, ``step_size``
        (B,). Returns a dict of arrays: positions, normals, phase (index into the phase names),
        eps_f, eps_tau (scaled), step, next_step, converged, accepted, alternation, escape,
        escape_contact, escape_kind (an index into ``ESCAPE_KINDS``, -1 for none).

        ``normals`` (B, n, 3), if given, must be ``shape.normal(positions)`` (the previous
        step's output); it saves evaluating them again."""
        if normals is None:
            state = self.evaluate_batch(positions)
        else:
            state = self.state_from(positions, normals)
        lam = np.asarray(step_size, dtype=float).copy()
        return self.advance(state, lam)[0]

    def advance(
        self, state: BatchState, lam: np.ndarray, allow_escape: np.ndarray | None = None
    ) -> tuple[dict, BatchState]:
        """One update from an evaluated state: the output dict of :meth:`step_batch` and the
        evaluated state after the step (the next step's input, without re-evaluating it).
        ``allow_escape`` (B,) bool: the grasps that may escape, from the drivers' budget (and
        then also uphill, see :func:`~drake_grasp.position.escapes.escape_rows`); None: the
        step API (downhill only)."""
        if self.parametrization == "spherical":
            from drake_grasp.position.spherical import spherical_step_batch

            out = spherical_step_batch(self, state, lam)
            final = self.state_from(out["positions"], out["normals"])
        else:
            out, final = line_search(self, state, lam, descent(self, state))
        b = lam.shape[0]
        out["escape"] = np.zeros(b, dtype=bool)
        out["escape_contact"] = np.full(b, -1)
        out["escape_kind"] = np.full(b, -1)
        if self.escape:
            if b == 1:
                need = not out["accepted"][0] and not out["converged"][0]
                if need and allow_escape is not None:
                    need = bool(allow_escape[0])
                if need:
                    final = escape_rows(
                        self, out, final, np.array([0]), uphill=allow_escape is not None
                    )
            else:
                stuck = ~out["accepted"] & ~out["converged"]
                if allow_escape is not None:
                    stuck &= allow_escape
                if stuck.any():
                    final = escape_rows(
                        self, out, final, np.flatnonzero(stuck), uphill=allow_escape is not None
                    )
        return out, final

    # ----------------------------------------------------------------------------------------
    # evaluation
    def evaluate_batch(self, positions: np.ndarray) -> BatchState:
        """The evaluated state of (B, n, 3) surface points (normals from the shape)."""
        b, n, _ = positions.shape
        normals = np.asarray(self.shape.normal(positions.reshape(-1, 3)), dtype=float)
        normals = normals.reshape(b, n, 3)
        return self.state_from(positions, normals)

    def state_from(self, positions: np.ndarray, normals: np.ndarray) -> BatchState:
        """The evaluated state of (B, n, 3) points with the given (B, n, 3) normals."""
        f = normals.sum(axis=1)
        # sum / n is what np.mean computes, without its Python-level overhead
        r = positions - positions.sum(axis=1, keepdims=True) / positions.shape[1]
        tau = cross(r, normals).sum(axis=1)
        eps_f = 0.5 * np.einsum("bi,bi->b", f, f)
        tau_s = tau / self.length
        eps_tau = 0.5 * np.einsum("bi,bi->b", tau_s, tau_s)
        return BatchState(positions, normals, f, tau, eps_f, eps_tau)

    def converged_mask(self, state: BatchState) -> np.ndarray:
        """Per grasp: the residuals this controller asks for are <= tol."""
        if state.eps_f.shape[0] == 1:  # one grasp: the same tests on Python floats
            return np.array([self.converged_one(float(state.eps_f[0]), float(state.eps_tau[0]))])
        if self.controller == "force":
            return state.eps_f <= self.tol
        if self.controller == "moment":
            return state.eps_tau <= self.tol
        return (state.eps_f <= self.tol) & (state.eps_tau <= self.tol)

    def converged_one(self, eps_f: float, eps_tau: float) -> bool:
        """:meth:`converged_mask` for one grasp's residuals, on Python floats."""
        if self.controller == "force":
            return eps_f <= self.tol
        if self.controller == "moment":
            return eps_tau <= self.tol
        return eps_f <= self.tol and eps_tau <= self.tol

    def phases(self, state: BatchState) -> np.ndarray:
        """Phase per grasp from the residuals at the start of the step (3.33)."""
        return phases(self, state)

    def _frames(self, state: BatchState):
        """:func:`~drake_grasp.position.state.contact_frames` of this controller's shape."""
        return contact_frames(self.shape, state)

    def _moment_gradient(self, state: BatchState, t1, t2, curvature, exact: bool) -> np.ndarray:
        """:func:`~drake_grasp.position.steps.moment.moment_gradient`."""
        return moment_gradient(state, t1, t2, curvature, exact)


def as_grasps(positions) -> tuple[np.ndarray, bool]:
    """(n, 3) -> ((1, n, 3), True); (B, n, 3) -> ((B, n, 3), False). n >= 2, finite."""
    array = as_finite_array(positions, "positions")
    if array.ndim == 2 and array.shape[1] == 3:
        single, array = True, array[None]
    elif array.ndim == 3 and array.shape[2] == 3:
        single = False
    else:
        raise GraspInputError(
            f"positions must have shape (n, 3) or (B, n, 3), got shape {array.shape}"
        )
    if array.shape[1] < 2:
        raise GraspInputError(f"at least 2 contacts are needed, got {array.shape[1]}")
    return array.copy(), single


def positive_float(value, name: str) -> float:
    """:func:`as_positive_float` with a shortcut for a plain finite positive float (the
    defaults; ~10 us saved per check on the one-grasp path)."""
    if type(value) is float and 0.0 < value < math.inf:
        return value
    return as_positive_float(value, name)
