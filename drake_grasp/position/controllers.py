"""Contact-position optimisation: residual controllers that move contacts to UFE (thesis ch. 3, 6).

The controllers descend the unit frictionless force residual (3.1)-(3.2)

    eps_f   = 0.5 f'f,      f   = sum_i n_i,

and the unit frictionless moment residual (3.3)-(3.4), about the contacts' centroid c,

    eps_tau = 0.5 tau'tau,  tau = sum_i (p_i - c) x n_i,

until both vanish: unit frictionless equilibrium (UFE), a nonmarginal equilibrium and so a
force-closure grasp for any friction mu > 0 (thesis 2.3.3, 3.1).

Controllers (``controller=``):

* ``"force"``  -- force residual descent (3.19) only; converged when eps_f <= tol.
* ``"moment"`` -- moment residual descent (3.28) only; converged when eps_tau~ <= tol.
* ``"switching"`` -- (3.32)-(3.33): a force step while ||f|| > beta, a moment step otherwise.
* ``"null_space"`` -- Platt, Fagg & Grupen (2010): the force step plus the moment step projected
  into the null space of the force Jacobian J_f = J^_f K (3.17), so that the moment descent does
  not undo the force equilibrium to first order; a pure null-space moment step once
  ||f|| <= beta.

Parametrisations (``parametrization=``):

* ``"pole_free"`` (default) -- the descent written in each contact's tangent basis (t1, t2) of
  :meth:`Shape.tangent_frame`, with t1 x t2 = n (the right-hand frame 3.5-3.6 that the sphere
  coordinates only approximate). One step moves contact i by ``dp_i = du_i t1_i + dv_i t2_i``
  and retracts it onto the surface (:meth:`Shape.project`). No poles, no parameter-choice rules.
  The force step is (3.19) with the thesis' unit-curvature Jacobian J^_f::

      [du_i, dv_i] = -lambda * L * [t1_i . f, t2_i . f],   i.e.  dp_i = -lambda L P_i f,

  P_i = I - n_i n_i' (on a strictly convex patch this is a descent direction of the true eps_f,
  whose gradient is K_i [t1.f, t2.f] with K_i positive definite; on a flat face, where the true
  gradient vanishes, it is the direction in which an edge crossing lowers eps_f). The moment
  step uses the exact gradient of eps_tau (3.25 with the curvature term kept, and the motion of
  the centroid), ``dp_i = -lambda * g_i`` with::

      g_i = P_i [ (n_i - f / n_c) x tau ] + W_i' (tau x (p_i - c)),   W_i = [t1 t2] K_i [t1 t2]'

  (W_i' = W_i on smooth surfaces; the interpolated normals of a mesh give a non-symmetric K).

  ``moment_jacobian="approximate"`` uses the thesis' J^_tau (3.27) instead: g_i = n_i x tau.

  Curved patches (``force_step="gauss_newton"``, the default; ``"gradient"`` keeps the plain
  descent everywhere): when every contact of a grasp is on a curved patch, the force step is the
  minimum-norm Gauss-Newton step ``du = -J_f^+ f`` with the real J_f = J^_f K (3.17), and the
  moment step (of the null-space controller, and of the switching controller's moment phase) is
  ``du = -N (J_tau N)^+ tau``, N = I - J_f^+ J_f, with the exact J_tau (3.24-3.25 plus the
  centroid motion): a moment step in the tangent space of the force-equilibrium manifold.
  Both are descent directions of the true residuals (so the same line search applies) and
  converge quadratically on spheres and ellipsoids, where the gradient steps are linear and
  badly conditioned. Pseudo-inverses are truncated: relative 1e-2 for J_f (at f = 0 two
  contacts' J_f drops to rank 2), absolute 1e-3 for the dimensionless J_tau N (on a sphere
  tau = -c x f, so J_tau N ~ 0 near UFE).
  This deviates from (3.28) on purpose: with the plain gradient moment step the switching
  controller chatters on curved objects (each moment phase breaks f, each force phase repairs it
  elsewhere; 0 % of three-contact ellipsoid grasps reach 1e-12 in 300 steps, 98 % with this
  step). On polyhedra J_f = 0 and nothing changes.
* ``"spherical"`` -- the thesis' own version, Algorithms 1 and 2 in the sphere coordinates
  (3.9)-(3.11): see :mod:`drake_grasp.position.spherical`.

Scaling (so that one set of defaults works from 1 cm to 1 m): with L the shape's
``characteristic_length`` (bounding-sphere radius), the step size ``lambda`` is dimensionless
(the force step is lambda * L * P f, the moment step lambda * g with g a length), and the
moment tolerance is applied to the SCALED residual ``eps_tau~ = eps_tau / L^2 = 0.5 |tau / L|^2``.
Scaling an object and its grasp by s leaves every iteration identical. ``moment_residual`` is
reported unscaled [m^2]; ``scaled_moment_residual`` is what ``tol`` is compared to. For L <= 1 m,
eps_tau~ <= tol implies eps_tau <= tol as well.

Step size (no hand tuning): a backtracking line search on the true residual after retraction.
Trial steps ``lambda, lambda/2, lambda/4, ...`` (at most ``max_backtracks``) are tried; the first
acceptable one is taken and the next step starts at twice it (capped at ``max_step_size``) when
the first trial was accepted, or at the accepted one otherwise. Acceptance:

* force phase: eps_f strictly decreases, or it is unchanged while no normal changed and every
  contact is on a flat patch (progress across a flat face, where eps_f is piecewise constant;
  on curved patches such a step is merely too small to matter);
* force phase: in addition, Armijo sufficient decrease (c = 0.25) along the true slope of eps_f
  (zero on flat faces; it rejects the near-reflections f -> -f on curved patches);
* moment phase: Armijo sufficient decrease (c = 0.25) of the merit eps_tau~ + eps_f along the
  descent direction (the eps_f term rejects moment steps that break the force equilibrium, e.g.
  by pushing a contact over an edge). A trial in which some (not all) contacts would change face
  is retried with those contacts waiting on their faces while the others move (section 3.5's
  remedy for the moment phase, e.g. a contact pinned at the edge of a narrow face).

Stationary points: when no trial is acceptable down to ``lambda * 2^-max_backtracks`` the step
is not taken (``accepted=False``) and the drivers report the grasp as stalled (also after
``stall_iterations`` steps without a decrease of eps_f + eps_tau~), unless an escape (below)
lowers the residual. Two contacts on the same flat face are such a point for every controller
(f is normal to the face).

Escapes (pole-free parametrisation, ``escape=True`` by default): at a
stationary point that is not converged (no acceptable trial, or in the drivers also no
decrease for ``stall_iterations`` steps) one contact is moved elsewhere instead of stopping.
Candidates, for every contact i (all evaluated in one batch):

* ``"opposite"``: restart finger i on the face opposite the others, where the ray from the
  others' centroid (for two contacts: from the other contact) along ``-sum_{j != i} n_j``
  leaves the object (:meth:`Shape.ray_exit`). Two contacts on one flat face become two
  contacts facing each other through the object (f = 0 and tau = 0 at once on parallel faces);
* ``"through"``: contact i through the object along its own inward normal ``-n_i``;
* ``"restart"``: contact i at each of 16 fixed surface samples (seed 0), for stalls that the
  two structured moves do not lower.

The candidate with the lowest ``eps_f + eps_tau~`` is taken if it lowers that merit by at least
the relative 1e-6; otherwise the grasp stalls as before. The step that escaped has
``accepted=False`` and ``escape=True`` (history columns ``escape``, ``escape_contact``,
``escape_kind``; ``PositionSolution.escapes``), the line search restarts at the initial step.
The drivers allow at most ``max_escapes`` (default 5) escapes per run, so a run cannot cycle
between escapes.
Two contacts on one flat face, a stationary point of every controller (f is normal to the
face), therefore reach UFE. The step API (:meth:`ContactPositionController.step`) escapes too:
a simulated controller that must not jump a finger through the object passes
``escape=False``.

Joint Gauss-Newton steps (meshes; ``joint_step=True``): both residuals at once,
``du = -J^+ r`` with r = [f; tau / L] (0.5 |r|^2 = eps_f + eps_tau~) and the exact
J = [J_f; J_tau / L] (3.17, 3.24-3.25 plus the centroid motion), the pseudo-inverse truncated
at 3 % of the largest singular value, Armijo backtracking on eps_f + eps_tau~, on every grasp
none of whose contacts is on a flat patch. On a shape with ``interpolated_normals``
(:class:`~drake_grasp.geometry.mesh.MeshShape`) :func:`optimize_contact_positions` runs the
switching controller first and, if it does not reach UFE, restarts from the same start with
joint steps (20 escapes); the drivers' stall test there asks for a 1 % decrease of
eps_f + eps_tau~ within 20 steps (1e-9 within 60 elsewhere). docs/shapes.md has the numbers.

Edge alternation (thesis 3.5, Fig. 3.1): a trial step in which two or more contacts change face
while eps_f does not decrease is the alternation signature (both fingers hop to the next faces
together and the residual is unchanged). It is resolved as section 3.5 proposes: each crossing
contact is moved alone while the others wait, and the best strictly decreasing single-finger
step is taken (``ControllerStep.alternation`` is then True); if none decreases, the step shrinks.

Retraction: ``p + dp`` is projected onto the surface. On a flat face (K = 0) a step that leaves
the face would be clamped onto the edge, where the normal is ambiguous; the overshoot ``e`` is
instead unfolded onto the next face: the projected point is moved a further ``e`` along the
new face, away from the edge (a geodesic continuation, then projected again). Curved patches use
the plain projection.

Start points off the surface are projected onto it first (:meth:`Shape.project`); the reported
``positions`` are always on the surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from drake_grasp._validation import (
    as_finite_array,
    as_nonnegative_float,
    as_positive_float,
    choose,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.position.faceted import solve_on_faces
from drake_grasp.position.state import (
    DONE,
    FORCE,
    MOMENT,
    NULL_SPACE,
    PHASE_NAMES,
    BatchState,
)

__all__ = [
    "CONTROLLERS",
    "ESCAPE_KINDS",
    "PARAMETRIZATIONS",
    "BatchPositionSolution",
    "ContactPositionController",
    "ControllerStep",
    "PositionSolution",
    "optimize_contact_positions",
    "optimize_contact_positions_batch",
]

CONTROLLERS = ("switching", "force", "moment", "null_space")
PARAMETRIZATIONS = ("pole_free", "spherical")


_ARMIJO = 0.25
_NORMAL_CHANGE = 1e-9
_NULL_SPACE_RTOL = 1e-2
_GN_CUTOFF = 1e-3
#: Escape moves (module docstring, "Escapes"), in the order of their codes 0, 1, 2.
ESCAPE_KINDS = ("opposite", "through", "restart")
_ESCAPE_SAMPLES = 16  # surface samples per contact for the "restart" candidates
_ESCAPE_DECREASE = 1e-6  # an escape must lower eps_f + eps_tau~ by this relative amount
_RESTART_DISTANCE = 0.25  # an uphill restart moves a contact by at least this times L
_JOINT_RTOL = 3e-2  # relative truncation of the joint Gauss-Newton pseudo-inverse (meshes)
# the drivers' stall test: a step "decreases" the merit when it lowers it by this relative
# amount; ``stall_iterations`` steps without such a decrease are a stall. Meshes (joint
# Gauss-Newton steps on an interpolated normal field): 1 % in 20 steps, 20 escapes.
_PROGRESS = 1e-9
_MESH_PROGRESS = 1e-2
_STALL_ITERATIONS, _MESH_STALL_ITERATIONS = 60, 20
_MAX_ESCAPES, _MESH_MAX_ESCAPES = 5, 20
_FACES_STAGE1_ITERATIONS = 60  # the smooth continuation before a mesh's polish (faceted.py)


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
            moved elsewhere instead (module docstring, "Escapes"); ``positions`` are then the
            escaped ones and ``accepted`` is False.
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
    """Step-wise contact-position controller (one call per control period).

    ``optimize_contact_positions`` is a loop over :meth:`step_batch`, so the simulation's
    LeafSystem (which calls :meth:`step` once per periodic update and keeps the positions and
    step size in its discrete state) and the offline optimiser cannot diverge.

    Args:
        shape: a :class:`drake_grasp.geometry.shapes.Shape`.
        controller: one of ``CONTROLLERS`` (module docstring).
        parametrization: ``"pole_free"`` or ``"spherical"``.
        tol: tolerance on eps_f and on the scaled eps_tau~ = eps_tau / L^2 (default 1e-12).
        beta: switching threshold on ||f|| of (3.33); default ``sqrt(2 tol)``, i.e. the moment
            phase starts once the force residual is within tolerance (a larger beta starts the
            moment phase earlier; the force phase resumes when ||f|| > beta again or when only
            eps_f is left above tol).
        max_backtracks: trial halvings per step (default 40, lambda shrinks by up to 1e12).
        max_step_size: cap on the dimensionless step (default 2).
        moment_jacobian: ``"exact"`` (default) or ``"approximate"`` (the thesis' J^_tau 3.27).
        sphere_radius, spherical_step: the spherical version's options
            (:mod:`drake_grasp.position.spherical`).
        force_step: ``"gauss_newton"`` (default: Gauss-Newton force step, and null-space
            moment step, when all contacts are on curved patches) or ``"gradient"`` (the
            thesis' gradient steps everywhere); see the module docstring.
        escape: move one contact elsewhere when no step is acceptable at a point that is not
            converged (module docstring, "Escapes"). Default: on for ``"pole_free"``, off for
            ``"spherical"`` (the thesis' algorithms are reproduced as printed).
        joint_step: take joint Gauss-Newton steps on both residuals (module docstring,
            "Joint Gauss-Newton steps"; pole-free only). :func:`optimize_contact_positions`
            uses them as a mesh's second stage unless ``joint_step`` is given.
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
        self.tol = _positive_float(tol, "tol")
        self.beta = (
            math.sqrt(2.0 * self.tol) if beta is None else as_nonnegative_float(beta, "beta")
        )
        if isinstance(max_backtracks, bool) or not isinstance(max_backtracks, int | np.integer):
            raise GraspInputError(f"max_backtracks must be an integer, got {max_backtracks!r}")
        if max_backtracks < 0:
            raise GraspInputError(f"max_backtracks must be >= 0, got {max_backtracks!r}")
        self.max_backtracks = int(max_backtracks)
        self.max_step_size = _positive_float(max_step_size, "max_step_size")
        self.length = float(shape.characteristic_length)
        self._polyhedral = isinstance(shape, ConvexPolyhedron)
        self.sphere_radius = (
            self.length
            if sphere_radius is None
            else as_positive_float(sphere_radius, "sphere_radius")
        )
        self.spherical_step = _positive_float(spherical_step, "spherical_step")
        if escape is None:
            escape = self.parametrization == "pole_free"
        if not isinstance(escape, bool | np.bool_):
            raise GraspInputError(f"escape must be True, False or None, got {escape!r}")
        self.escape = bool(escape)
        self._restart_draws = 0
        if not isinstance(joint_step, bool | np.bool_):
            raise GraspInputError(f"joint_step must be True or False, got {joint_step!r}")
        self.joint_step = bool(joint_step) and self.parametrization == "pole_free"
        self.interpolated = bool(getattr(shape, "interpolated_normals", False))
        self.progress = _MESH_PROGRESS if self.interpolated else _PROGRESS

    # ----------------------------------------------------------------------------------------
    # public step API
    def initial_step_size(self, positions=None) -> float:
        """The first dimensionless step size lambda_0 (positions accepted for the API; the
        scaling by L makes lambda_0 independent of them): 0.25 for the pole-free version, the
        fixed ``spherical_step`` gamma for the spherical one."""
        if positions is not None:
            _as_grasps(positions)
        if self.parametrization == "spherical":
            return self.spherical_step
        return 0.25

    def step(self, positions, step_size: float) -> ControllerStep:
        """One controller update from ``positions`` (n, 3) with step size ``step_size``.

        ``positions`` off the surface (e.g. measured contacts) are projected onto it first; on
        the surface the projection changes nothing."""
        points, single = _as_grasps(positions)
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
            escape_kind=_escape_kind_name(int(out["escape_kind"][0])),
        )

    def project(self, positions) -> np.ndarray:
        """Project (n, 3) or (B, n, 3) start points onto the surface."""
        points, _ = _as_grasps(positions)
        shape = points.shape
        return np.asarray(self.shape.project(points.reshape(-1, 3)), dtype=float).reshape(shape)

    def evaluate(self, positions) -> dict:
        """Residuals of (B, n, 3) surface points: ``eps_f``, ``eps_tau`` (scaled), ``normals``."""
        points, _ = _as_grasps(positions)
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
            state = self._state(positions, normals)
        lam = np.asarray(step_size, dtype=float).copy()
        return self._advance(state, lam)[0]

    def _advance(
        self, state: BatchState, lam: np.ndarray, allow_escape: np.ndarray | None = None
    ) -> tuple[dict, BatchState]:
        """One update from an evaluated state: the output dict of :meth:`step_batch` and the
        evaluated state after the step (the next step's input, without re-evaluating it).
        ``allow_escape`` (B,) bool: the grasps that may escape, from the drivers' budget (and
        then also uphill, see :meth:`_escape_rows`); None: the step API (downhill only)."""
        if self.parametrization == "spherical":
            from drake_grasp.position.spherical import spherical_step_batch

            out = spherical_step_batch(self, state, lam)
            final = self._state(out["positions"], out["normals"])
        else:
            out, final = self._pole_free_step(state, lam)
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
                    final = self._escape_rows(
                        out, final, np.array([0]), uphill=allow_escape is not None
                    )
            else:
                stuck = ~out["accepted"] & ~out["converged"]
                if allow_escape is not None:
                    stuck &= allow_escape
                if stuck.any():
                    final = self._escape_rows(
                        out, final, np.flatnonzero(stuck), uphill=allow_escape is not None
                    )
        return out, final

    # ----------------------------------------------------------------------------------------
    # escapes from stationary points that are not UFE
    def escape_candidates(self, state: BatchState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate grasps for an escape from each of B grasps (module docstring, "Escapes").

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
            self.shape.ray_exit(origin.reshape(-1, 3), toward.reshape(-1, 3)), dtype=float
        ).reshape(b, n, 3)
        # "through": the contact itself through the object along its inward normal
        through = np.asarray(
            self.shape.ray_exit(p.reshape(-1, 3), -normals.reshape(-1, 3)), dtype=float
        ).reshape(b, n, 3)
        # fresh samples per escape (seeded by the controller's escape count, so a run is
        # deterministic): a second stall does not restart at the first one's samples
        seed = self._restart_draws
        self._restart_draws += 1
        samples = np.asarray(
            self.shape.sample_surface(_ESCAPE_SAMPLES, np.random.default_rng(seed)), dtype=float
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

    def _escape_rows(
        self, out: dict, final: BatchState, rows: np.ndarray, uphill: bool = False
    ) -> BatchState:
        """Escape the grasps ``rows`` of a step's output in place (positions, residuals,
        converged, next step size, escape fields); returns the updated evaluated state.
        ``uphill``: when no candidate lowers the merit, restart from the best one anyway (the
        drivers, which cap the escapes per run)."""
        sub = _take(final, rows)
        candidates, contact, kind = self.escape_candidates(sub)
        k, count, n, _ = candidates.shape
        trial = self.evaluate_batch(candidates.reshape(k * count, n, 3))
        merit = (trial.eps_f + trial.eps_tau).reshape(k, count)
        best = merit.argmin(axis=1)
        merit0 = sub.eps_f + sub.eps_tau
        good = merit[np.arange(k), best] < merit0 * (1.0 - _ESCAPE_DECREASE)
        if uphill:
            # a restart must change the grasp: the best candidate that moves a contact by at
            # least L / 4 (near a local minimum the "opposite" point is the contact itself)
            shift = np.linalg.norm(candidates - sub.positions[:, None], axis=3).max(axis=2)
            moved = shift > _RESTART_DISTANCE * self.length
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
        final = self._state(positions, normals)
        out["positions"] = positions
        out["normals"] = normals
        out["eps_f"] = final.eps_f
        out["eps_tau"] = final.eps_tau
        out["converged"] = self.converged_mask(final)
        out["next_step"] = out["next_step"].copy()
        out["next_step"][target] = self.initial_step_size()
        out["escape"][target] = True
        out["escape_contact"][target] = contact[best[good]]
        out["escape_kind"][target] = kind[best[good]]
        return final

    # ----------------------------------------------------------------------------------------
    # evaluation
    def evaluate_batch(self, positions: np.ndarray) -> BatchState:
        b, n, _ = positions.shape
        normals = np.asarray(self.shape.normal(positions.reshape(-1, 3)), dtype=float)
        normals = normals.reshape(b, n, 3)
        return self._state(positions, normals)

    def _state(self, positions: np.ndarray, normals: np.ndarray) -> BatchState:
        f = normals.sum(axis=1)
        # sum / n is what np.mean computes, without its Python-level overhead
        r = positions - positions.sum(axis=1, keepdims=True) / positions.shape[1]
        tau = _cross(r, normals).sum(axis=1)
        eps_f = 0.5 * np.einsum("bi,bi->b", f, f)
        tau_s = tau / self.length
        eps_tau = 0.5 * np.einsum("bi,bi->b", tau_s, tau_s)
        return BatchState(positions, normals, f, tau, eps_f, eps_tau)

    def converged_mask(self, state: BatchState) -> np.ndarray:
        if state.eps_f.shape[0] == 1:  # one grasp: the same tests on Python floats
            return np.array([self._converged_one(float(state.eps_f[0]), float(state.eps_tau[0]))])
        if self.controller == "force":
            return state.eps_f <= self.tol
        if self.controller == "moment":
            return state.eps_tau <= self.tol
        return (state.eps_f <= self.tol) & (state.eps_tau <= self.tol)

    def _converged_one(self, eps_f: float, eps_tau: float) -> bool:
        if self.controller == "force":
            return eps_f <= self.tol
        if self.controller == "moment":
            return eps_tau <= self.tol
        return eps_f <= self.tol and eps_tau <= self.tol

    def _phase_one(self, eps_f: float, eps_tau: float) -> int:
        """:meth:`_phases` for one grasp, on Python floats (the same IEEE operations)."""
        if self._converged_one(eps_f, eps_tau):
            return DONE
        if self.controller == "force":
            return FORCE
        if self.controller == "moment":
            return MOMENT
        force_left = math.sqrt(2.0 * eps_f) > self.beta or (
            eps_tau <= self.tol and eps_f > self.tol
        )
        if self.controller == "null_space":
            return NULL_SPACE if force_left else NULL_SPACE + 10
        return FORCE if force_left else MOMENT

    def phases(self, state: BatchState) -> np.ndarray:
        """Phase per grasp from the residuals at the start of the step (3.33)."""
        if state.eps_f.shape[0] == 1:
            return np.array([self._phase_one(float(state.eps_f[0]), float(state.eps_tau[0]))])
        done = self.converged_mask(state)
        if self.controller == "force":
            phase = np.full(done.shape, FORCE)
        elif self.controller == "moment":
            phase = np.full(done.shape, MOMENT)
        else:
            force_norm = np.sqrt(2.0 * state.eps_f)
            force_left = (force_norm > self.beta) | (
                (state.eps_tau <= self.tol) & (state.eps_f > self.tol)
            )
            if self.controller == "null_space":
                phase = np.where(
                    force_left, NULL_SPACE, NULL_SPACE + 10
                )  # NULL_SPACE + 10: null-space moment step
            else:
                phase = np.where(force_left, FORCE, MOMENT)
        return np.where(done, DONE, phase)

    # ----------------------------------------------------------------------------------------
    # pole-free descent directions (B, n, 3), in the tangent planes
    def _frames(self, state: BatchState):
        flat = state.positions.reshape(-1, 3)
        b, n, _ = state.positions.shape
        t1, t2 = self.shape.tangent_frame(flat)
        curvature = np.asarray(self.shape.curvature(flat), dtype=float).reshape(b, n, 2, 2)
        return (
            np.asarray(t1, dtype=float).reshape(b, n, 3),
            np.asarray(t2, dtype=float).reshape(b, n, 3),
            curvature,
        )

    def _force_direction(self, state: BatchState) -> np.ndarray:
        """-L P_i f: (3.19) with J^_f (unit curvature) in the tangent basis."""
        n = state.normals
        f = state.f[:, None, :]
        tangential = f - np.einsum("bij,bj->bi", n, state.f)[..., None] * n
        return -self.length * tangential

    def _gauss_newton_direction(self, f, t1, t2, curvature) -> np.ndarray:
        """Minimum-norm Gauss-Newton step of eps_f on curved patches: J_f du = -f with the
        real J_f = J^_f K (3.17), du = -J_f^+ f (rank-truncated pseudo-inverse)."""
        b, n, _ = t1.shape
        frame = np.stack([t1, t2], axis=-1)  # (B, n, 3, 2)
        blocks = np.einsum("bixk,bikl->bixl", frame, curvature)
        jac = blocks.transpose(0, 2, 1, 3).reshape(b, 3, 2 * n)
        pinv = np.linalg.pinv(jac, rtol=_NULL_SPACE_RTOL)
        coords = -np.einsum("bkx,bx->bk", pinv, f).reshape(b, n, 2)
        return coords[..., 0:1] * t1 + coords[..., 1:2] * t2

    def _moment_gauss_newton(self, state: BatchState, t1, t2, curvature, null_space: bool):
        """Gauss-Newton moment step on curved patches: du = -J_tau^+ tau with the exact J_tau
        (3.24-3.25 plus the centroid motion), restricted to the null space of J_f for the
        null-space controller (du = -N (J_tau N)^+ tau)."""
        b, n, _ = t1.shape
        frame = np.stack([t1, t2], axis=2)  # (B, n, 2, 3): rows t1, t2
        dn = np.einsum("bikl,bikx->bilx", curvature, frame)  # (B, n, 2, 3): dn_i/du_a
        shifted = state.normals - state.f[:, None, :] / n
        r = state.positions - state.positions.mean(axis=1, keepdims=True)
        cols = _cross(frame, shifted[:, :, None, :]) + _cross(r[:, :, None, :], dn)
        jac_tau = cols.reshape(b, 2 * n, 3).transpose(0, 2, 1)  # (B, 3, 2n)
        rhs = -state.tau
        if null_space:
            jac_f = dn.reshape(b, 2 * n, 3).transpose(0, 2, 1)
            proj = np.eye(2 * n) - np.linalg.pinv(jac_f, rtol=_NULL_SPACE_RTOL) @ jac_f
            coords = (
                proj
                @ np.einsum("bkx,bx->bk", _pinv_absolute(jac_tau @ proj, _GN_CUTOFF), rhs)[
                    ..., None
                ]
            )
            coords = coords[..., 0]
        else:
            coords = np.einsum("bkx,bx->bk", _pinv_absolute(jac_tau, _GN_CUTOFF), rhs)
        coords = coords.reshape(b, n, 2)
        return coords[..., 0:1] * t1 + coords[..., 1:2] * t2

    def _joint_gauss_newton(self, state: BatchState, t1, t2, curvature):
        """Gauss-Newton step on both residuals at once: the stacked residual
        r = [f; tau / L] (0.5 |r|^2 = eps_f + eps_tau~) and its exact Jacobian
        J = [J_f; J_tau / L] (3.17, 3.24-3.25 with the centroid motion), du = -J^+ r
        (rank-truncated). Returns the displacements (B, n, 3) and the slope r' J du of the
        merit eps_f + eps_tau~ along them."""
        b, n, _ = t1.shape
        frame = np.stack([t1, t2], axis=2)  # (B, n, 2, 3): rows t1, t2
        dn = np.einsum("bikl,bikx->bilx", curvature, frame)  # (B, n, 2, 3): dn_i/du_a
        shifted = state.normals - state.f[:, None, :] / n
        r = state.positions - state.positions.mean(axis=1, keepdims=True)
        cols = _cross(frame, shifted[:, :, None, :]) + _cross(r[:, :, None, :], dn)
        jac = np.concatenate(
            [dn.reshape(b, 2 * n, 3), cols.reshape(b, 2 * n, 3) / self.length], axis=2
        ).transpose(0, 2, 1)  # (B, 6, 2n)
        residual = np.concatenate([state.f, state.tau / self.length], axis=1)  # (B, 6)
        coords = -np.einsum("bkx,bx->bk", np.linalg.pinv(jac, rtol=_JOINT_RTOL), residual)
        slope = np.einsum("bx,bxk,bk->b", residual, jac, coords)
        coords = coords.reshape(b, n, 2)
        return coords[..., 0:1] * t1 + coords[..., 1:2] * t2, np.minimum(slope, 0.0)

    def _moment_gradient(self, state: BatchState, t1, t2, curvature, exact: bool) -> np.ndarray:
        """Gradient of eps_tau [m^2] w.r.t. each contact's tangent displacement (3.23-3.25),
        as a 3-vector in the tangent plane (module docstring)."""
        n = state.normals
        tau = np.repeat(state.tau[:, None, :], n.shape[1], axis=1)  # one copy per contact
        if not exact:
            return _cross(n, tau)  # J^_tau' tau of (3.27): [-t2.tau, t1.tau] in (t1, t2)
        count = n.shape[1]
        shifted = n - state.f[:, None, :] / count
        g = _cross(shifted, tau)
        g -= np.einsum("bij,bij->bi", g, n)[..., None] * n
        if curvature is not None and np.any(curvature):
            r = state.positions - state.positions.mean(axis=1, keepdims=True)
            w = _cross(tau, r)
            a = np.stack([np.einsum("bij,bij->bi", t1, w), np.einsum("bij,bij->bi", t2, w)], -1)
            # K' a: the chain rule through dn = T K du (K is not symmetric on meshes)
            ka = np.einsum("bilk,bil->bik", curvature, a)
            g += ka[..., 0:1] * t1 + ka[..., 1:2] * t2
        return g

    def _null_space_project(self, direction, t1, t2, curvature) -> np.ndarray:
        """Project tangent displacements onto the null space of J_f = J^_f K (3.17)."""
        b, n, _ = direction.shape
        frame = np.stack([t1, t2], axis=-1)  # (B, n, 3, 2)
        blocks = np.einsum("bixk,bikl->bixl", frame, curvature)  # (B, n, 3, 2) = T_i K_i
        jac = blocks.transpose(0, 2, 1, 3).reshape(b, 3, 2 * n)
        coords = np.einsum("bixk,bix->bik", frame, direction).reshape(b, 2 * n)
        if not np.any(jac):
            return direction
        # rank-truncated pseudo-inverse: at f = 0 the force Jacobian of two contacts drops to
        # rank 2 (the antipodal manifold), and near it a tiny third singular value would
        # otherwise shrink the null space to a line.
        pinv = np.linalg.pinv(jac, rtol=_NULL_SPACE_RTOL)  # (B, 2n, 3)
        coords = coords - np.einsum("bkx,bx->bk", pinv, np.einsum("bxk,bk->bx", jac, coords))
        coords = coords.reshape(b, n, 2)
        return coords[..., 0:1] * t1 + coords[..., 1:2] * t2

    # ----------------------------------------------------------------------------------------
    # retraction
    def _retract(self, state: BatchState, displacement: np.ndarray, flat: np.ndarray) -> np.ndarray:
        """``project(p + dp)``, unfolding the overshoot past an edge of a flat face (module
        docstring). ``flat`` (B, n) marks contacts on K = 0 patches."""
        b, n, _ = displacement.shape
        trial = (state.positions + displacement).reshape(-1, 3)
        projected = np.asarray(self.shape.project(trial), dtype=float)
        if not flat.any():
            return projected.reshape(b, n, 3)
        excess = trial - projected
        if not (np.abs(excess) > 1e-12 * self.length).any():  # nothing left a face
            return projected.reshape(b, n, 3)
        e = np.linalg.norm(excess, axis=1)
        old = state.normals.reshape(-1, 3)
        unit = excess / np.where(e > 0.0, e, 1.0)[:, None]
        away = -(old - np.einsum("ij,ij->i", old, unit)[:, None] * unit)
        away_norm = np.linalg.norm(away, axis=1)
        tol = 1e-9 * self.length
        unfold = flat.reshape(-1) & (e > 1e-3 * tol) & (away_norm > 1e-6)
        if unfold.any():
            rows = np.flatnonzero(unfold)
            distance = np.maximum(e[rows], 10.0 * tol)
            target = projected[rows] + (distance / away_norm[rows])[:, None] * away[rows]
            projected[rows] = np.asarray(self.shape.project(target), dtype=float)
        return projected.reshape(b, n, 3)

    # ----------------------------------------------------------------------------------------
    # the pole-free step with its line search
    def _pole_free_step(self, state: BatchState, lam: np.ndarray) -> dict:
        b = state.positions.shape[0]
        phase = self.phases(state)
        active = phase != DONE
        if self._polyhedral:  # K = 0 everywhere: no frames or curvature terms needed
            t1 = t2 = None
            curvature = None
            flat = np.ones(state.positions.shape[:2], dtype=bool)
        else:
            t1, t2, curvature = self._frames(state)
            flat = np.all(np.abs(curvature) <= 1e-12 / self.length, axis=(2, 3))

        direction = np.zeros_like(state.positions)
        moment_like = (phase == MOMENT) | (phase == NULL_SPACE + 10)
        need_force = (phase == FORCE) | (phase == NULL_SPACE)
        if b == 1:  # which phases occur, without array reductions
            phase_set = {int(phase[0])}
        else:
            phase_set = set(np.unique(phase).tolist())
        any_force = FORCE in phase_set or NULL_SPACE in phase_set
        any_null_space_phase = NULL_SPACE in phase_set
        any_ns = any_null_space_phase or NULL_SPACE + 10 in phase_set
        any_moment = MOMENT in phase_set or NULL_SPACE + 10 in phase_set
        if any_force:
            direction[need_force] = self._force_direction(state)[need_force]
            curved = need_force & ~flat.any(axis=1)
            if self.force_step == "gauss_newton" and curved.any():
                direction[curved] = self._gauss_newton_direction(
                    state.f[curved], t1[curved], t2[curved], curvature[curved]
                )
        slope = np.zeros(b)
        g_exact = np.zeros_like(state.positions)
        if any_moment or any_null_space_phase:
            g_exact = self._moment_gradient(state, t1, t2, curvature, exact=True)
            if self.moment_jacobian == "approximate":
                g = self._moment_gradient(state, t1, t2, curvature, exact=False)
            else:
                g = g_exact
            moment_dir = -g
            ns = (phase == NULL_SPACE) | (phase == NULL_SPACE + 10)
            if any_ns and not self._polyhedral:
                moment_dir[ns] = self._null_space_project(
                    moment_dir[ns], t1[ns], t2[ns], curvature[ns]
                )
            if self.force_step == "gauss_newton" and not self._polyhedral:
                # null-space controller: both of its phases; switching: its moment phase,
                # taken in the tangent space of the force-equilibrium manifold
                gn = (ns | (phase == MOMENT)) & ~flat.any(axis=1)
                if gn.any():
                    moment_dir[gn] = self._moment_gauss_newton(
                        _take(state, np.flatnonzero(gn)),
                        t1[gn],
                        t2[gn],
                        curvature[gn],
                        null_space=True,
                    )
            direction[moment_like] = moment_dir[moment_like]
            if any_null_space_phase:
                direction[phase == NULL_SPACE] += moment_dir[phase == NULL_SPACE]
            # Armijo slope of the merit eps_tau~ (+ eps_f, stationary there) along the step
            moment_slope = np.einsum("bij,bij->b", g_exact, moment_dir) / self.length**2
            slope = np.where(moment_like, np.minimum(moment_slope, 0.0), slope)
        if any_force and not self._polyhedral:
            # true slope of eps_f: f . sum_i W_i d_i, W_i = T_i K_i T_i' (0 on flat faces)
            coords = np.stack(
                [
                    np.einsum("bij,bij->bi", t1, direction),
                    np.einsum("bij,bij->bi", t2, direction),
                ],
                axis=-1,
            )
            kd = np.einsum("bikl,bil->bik", curvature, coords)
            dn = kd[..., 0:1] * t1 + kd[..., 1:2] * t2
            force_slope = np.einsum("bj,bj->b", state.f, dn.sum(axis=1))
            slope = np.where(need_force, np.minimum(force_slope, 0.0), slope)
        if self.joint_step and (any_force or any_moment):
            # both residuals at once where no contact is on a flat patch (module docstring,
            # "Joint Gauss-Newton steps")
            joint = active & ~flat.any(axis=1)
            if joint.any():
                k = np.flatnonzero(joint)
                direction[k], slope[k] = self._joint_gauss_newton(
                    _take(state, k), t1[k], t2[k], curvature[k]
                )
                moment_like = moment_like | joint
        merit0 = np.where(moment_like, state.eps_tau + state.eps_f, state.eps_f)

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
        # "eps_f unchanged, no normal changed" is progress only across flat faces
        all_flat = np.ones(b, dtype=bool) if self._polyhedral else flat.all(axis=1)
        trial_lam = np.minimum(lam, self.max_step_size)
        for attempt in range(self.max_backtracks + 1):
            if not pending.any():
                break
            rows = np.flatnonzero(pending)
            if rows.size == b:  # every grasp still pending (always so for one grasp)
                sub = state
                disp = trial_lam[:, None, None] * direction
                new_pos = self._retract(sub, disp, flat)
            else:
                sub = _take(state, rows)
                disp = trial_lam[rows, None, None] * direction[rows]
                new_pos = self._retract(sub, disp, flat[rows])
            new = self.evaluate_batch(new_pos)
            dn = new.normals - sub.normals
            changed = np.sqrt((dn * dn).sum(axis=2)) > _NORMAL_CHANGE  # np.linalg.norm
            # a contact "changes face" only from a flat patch: on a curved patch the normal
            # turns with every step (the waiting remedy below is for face changes)
            crossed = changed if self._polyhedral else changed & flat[rows]
            if b == 1:  # one grasp: the acceptance test on Python floats
                ok_one, alt_one = self._acceptable_one(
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
                ok, alt = self._acceptable(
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
                fixed = self._one_finger(sub, disp, flat[rows], changed, alt, merit0[rows])
                for k, (positions, state_k) in fixed.items():
                    ok[k] = True
                    alternation[rows[k]] = True
                    new.positions[k] = positions
                    new.normals[k] = state_k.normals[0]
                    new.eps_f[k] = state_k.eps_f[0]
                    new.eps_tau[k] = state_k.eps_tau[0]
                    new.f[k] = state_k.f[0]
                    new.tau[k] = state_k.tau[0]
            wait = moment_like[rows] & ~ok & crossed.any(axis=1) & ~crossed.all(axis=1)
            if wait.any():
                # a moment step pushing some contacts over an edge: those contacts wait on
                # their faces while the others move (section 3.5's remedy, moment phase)
                k_rows = np.flatnonzero(wait)
                frozen = disp[k_rows] * ~crossed[k_rows][..., None]
                held = _take(sub, k_rows)
                moved = self.evaluate_batch(self._retract(held, frozen, flat[rows][k_rows]))
                g_rows = g_exact[rows][k_rows]
                wait_slope = np.einsum("bij,bij->b", g_rows, frozen) / self.length**2
                merit = moved.eps_tau + moved.eps_f
                good_wait = (merit <= merit0[rows][k_rows] + _ARMIJO * wait_slope) & (
                    merit < merit0[rows][k_rows]
                )
                for j, k in enumerate(k_rows):
                    if good_wait[j]:
                        ok[k] = True
                        alternation[rows[k]] = True
                        new.positions[k] = moved.positions[j]
                        new.normals[k] = moved.normals[j]
                        new.eps_f[k] = moved.eps_f[j]
                        new.eps_tau[k] = moved.eps_tau[j]
                        new.f[k] = moved.f[j]
                        new.tau[k] = moved.tau[j]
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
                next_one = min(2.0 * taken[0], self.max_step_size) if first_try[0] else taken[0]
            else:
                next_one = self.initial_step_size()
            next_lam = np.array([next_one], dtype=float)
        else:
            next_lam = np.where(
                accepted,
                np.where(first_try, np.minimum(2.0 * taken, self.max_step_size), taken),
                np.full(b, self.initial_step_size()),  # none acceptable: restart the search
            )
            next_lam = np.where(active, next_lam, lam)
        final = BatchState(out_pos, out_n, out_f, out_tau, out_eps_f, out_eps_tau)
        public_phase = np.where(phase == NULL_SPACE + 10, NULL_SPACE, phase)
        out = {
            "positions": out_pos,
            "normals": out_n,
            "phase": public_phase,
            "eps_f": out_eps_f,
            "eps_tau": out_eps_tau,
            "step": taken,
            "next_step": next_lam,
            "converged": self.converged_mask(final),
            "accepted": accepted,
            "alternation": alternation,
        }
        return out, final

    def _acceptable(self, old, new, changed, moment_like, lam, slope, merit0, all_flat):
        """Acceptance test of a trial step (module docstring) and the alternation signature."""
        rel = 1e-12
        decrease_f = new.eps_f < old.eps_f * (1.0 - rel) - 1e-300
        same_f = np.abs(new.eps_f - old.eps_f) <= rel * old.eps_f + 1e-30
        moved_face = changed.any(axis=1)
        armijo_f = new.eps_f <= old.eps_f + _ARMIJO * lam * slope
        force_ok = (decrease_f & armijo_f) | (same_f & ~moved_face & all_flat)
        merit = new.eps_tau + new.eps_f
        moment_ok = (merit <= merit0 + _ARMIJO * lam * slope) & (merit < merit0)
        ok = np.where(moment_like, moment_ok, force_ok)
        alt = (~moment_like) & (~ok) & same_f & (changed.sum(axis=1) >= 2)
        return ok, alt

    @staticmethod
    def _acceptable_one(
        old, new, changed, moment_like, lam, slope, merit0, all_flat
    ) -> tuple[bool, bool]:
        """:meth:`_acceptable` for one grasp (B = 1) on Python floats: the same IEEE operations
        in the same order, without a dozen array operations."""
        rel = 1e-12
        old_f, new_f = float(old.eps_f[0]), float(new.eps_f[0])
        lam, slope, merit0 = float(lam[0]), float(slope[0]), float(merit0[0])
        same_f = abs(new_f - old_f) <= rel * old_f + 1e-30
        if moment_like:
            merit = float(new.eps_tau[0]) + new_f
            return (merit <= merit0 + _ARMIJO * lam * slope) and (merit < merit0), False
        decrease_f = new_f < old_f * (1.0 - rel) - 1e-300
        armijo_f = new_f <= old_f + _ARMIJO * lam * slope
        ok = (decrease_f and armijo_f) or (same_f and not changed.any() and bool(all_flat))
        alt = (not ok) and same_f and int(changed.sum()) >= 2
        return ok, alt

    def _one_finger(self, sub, disp, flat, changed, alt, merit0) -> dict:
        """Section 3.5's remedy: move each crossing contact alone, keep the best decrease."""
        fixed = {}
        for k in np.flatnonzero(alt):
            best = None
            one = _take(sub, np.array([k]))
            for i in np.flatnonzero(changed[k]):
                d = np.zeros_like(disp[k : k + 1])
                d[0, i] = disp[k, i]
                positions = self._retract(one, d, flat[k : k + 1])
                trial = self.evaluate_batch(positions)
                if trial.eps_f[0] < one.eps_f[0] * (1.0 - 1e-12) and (
                    best is None or trial.eps_f[0] < best[1].eps_f[0]
                ):
                    best = (positions[0], trial)
            if best is not None:
                fixed[int(k)] = best
        return fixed


# --------------------------------------------------------------------------------------------
# results and drivers
@dataclass(eq=False)
class PositionSolution:
    """Result of :func:`optimize_contact_positions`.

    Attributes:
        positions: (n, 3) final contact positions on the surface (all n input contacts; lifted
            fingers keep their start positions).
        normals: (n, 3) outward normals there.
        force_residual: eps_f of the active contacts (3.1).
        moment_residual: eps_tau of the active contacts (3.3), unscaled [m^2].
        scaled_moment_residual: eps_tau / L^2, the value compared to ``tol``.
        iterations: controller steps taken (including those of a lift search's final run).
        converged: the residuals required by the controller are <= tol.
        history: DataFrame with columns iteration, phase, force_residual, moment_residual
            (unscaled), scaled_moment_residual, step, accepted, alternation, escape,
            escape_contact, escape_kind; row 0 is the start. An escape row's residuals are
            those after the escape.
        stalled: the iteration stopped at a stationary point above tolerance (no acceptable
            step, or no decrease for ``stall_iterations`` steps).
        lift_suggestion: for a stalled grasp with >= 3 contacts, the index (or tuple of
            indices) of the finger(s) whose removal lets the others reach UFE (6.1.2); None if
            not stalled or no subset converges.
        lifted: indices of fingers actually lifted (``lift="auto"``), else ().
        active: indices of the contacts that the residuals refer to.
        normal_model: ``"faces"`` (a mesh's own face normals, edge and vertex cones; the
            default on meshes with two contacts) or ``"smooth"`` (the shape's normal field,
            interpolated on a mesh).
        face_angles_deg: on a mesh, per contact the angle between its normal and the nearest
            face normal at it, 0 inside an edge's or vertex's cone (else ()).
        remedy: on ``normal_model="faces"``, the stage that found the equilibrium
            (``"polish"``, ``"pinch"``, ``"start"``, ``"restart"``; ``"none"``: no
            equilibrium; docs/position_optimization.md).
    """

    positions: np.ndarray
    normals: np.ndarray
    force_residual: float
    moment_residual: float
    scaled_moment_residual: float
    iterations: int
    converged: bool
    history_rows: list = field(repr=False, default_factory=list)
    stalled: bool = False
    lift_suggestion: int | tuple[int, ...] | None = None
    lifted: tuple[int, ...] = ()
    active: tuple[int, ...] = field(default_factory=tuple)
    controller: str = "switching"
    parametrization: str = "pole_free"
    length: float = 1.0
    normal_model: str = "smooth"
    face_angles_deg: tuple[float, ...] = ()
    remedy: str = ""
    _history: pd.DataFrame | None = field(default=None, repr=False)

    @property
    def escapes(self) -> list[tuple[int, int, str]]:
        """The escapes taken: (iteration, contact index, kind) per escape, in order (the rows
        of ``history`` with ``escape`` True)."""
        return [(row[0], row[8], row[9]) for row in self.history_rows if row[7]]

    @property
    def history(self) -> pd.DataFrame:
        """The per-iteration DataFrame (built on first access from ``history_rows``)."""
        if self._history is None:
            self._history = _history_frame(self.history_rows, self.length)
        return self._history


@dataclass(eq=False)
class BatchPositionSolution:
    """Result of :func:`optimize_contact_positions_batch` for B grasps (arrays over grasps)."""

    positions: np.ndarray  # (B, n, 3)
    normals: np.ndarray  # (B, n, 3)
    force_residual: np.ndarray  # (B,)
    moment_residual: np.ndarray  # (B,) unscaled [m^2]
    scaled_moment_residual: np.ndarray  # (B,)
    iterations: np.ndarray  # (B,) int
    converged: np.ndarray  # (B,) bool
    stalled: np.ndarray  # (B,) bool
    escapes: np.ndarray | None = None  # (B,) int: escapes taken per grasp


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
    :func:`optimize_contact_positions`). ``positions`` is (B, n, 3); start points are projected
    onto the surface first. Grasps leave the batch when converged or stalled (after up to
    ``max_escapes`` escapes each, as in :func:`optimize_contact_positions`)."""
    controller_obj = ContactPositionController(
        shape, controller, parametrization, tol=tol, **options
    )
    points, single = _as_grasps(positions)
    if single:
        points = points[None]
    _check_iterations(max_iterations, "max_iterations")
    stall_iterations, max_escapes = _stall_defaults(controller_obj, stall_iterations, max_escapes)
    _check_iterations(stall_iterations, "stall_iterations")
    max_escapes = _check_escapes(max_escapes)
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
        state_rows = controller_obj._state(current[rows], normals[rows])
        allow = escapes[rows] < max_escapes
        out, after = controller_obj._advance(state_rows, lam[rows].copy(), allow)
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
            controller_obj._escape_rows(sub_out, _take(after, k), np.arange(k.size), uphill=True)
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


def optimize_contact_positions(
    shape,
    positions,
    controller: str = "switching",
    parametrization: str = "pole_free",
    tol: float = 1e-12,
    max_iterations: int = 500,
    lift: str | None = None,
    stall_iterations: int | None = None,
    max_escapes: int | None = None,
    normals: str | None = None,
    max_separation: float | None = None,
    squeeze_only: bool = False,
    level=None,
    **options,
) -> PositionSolution:
    """Move the contacts ``positions`` (n, 3), n >= 2, on ``shape`` towards UFE.

    The loop calls :meth:`ContactPositionController.step` semantics (through ``step_batch``
    with one grasp) until converged, stalled or ``max_iterations`` steps. Start points off the
    surface are projected onto it first.

    Args:
        shape: a :class:`drake_grasp.geometry.shapes.Shape`.
        positions: (n, 3) initial contact positions in O.
        controller: ``"switching"`` (3.32-3.33), ``"force"`` (3.19), ``"moment"`` (3.28) or
            ``"null_space"`` (Platt et al. 2010).
        parametrization: ``"pole_free"`` (tangent basis + retraction) or ``"spherical"``
            (the thesis' Algorithms 1-2).
        tol: tolerance on eps_f and on eps_tau / L^2 (module docstring).
        max_iterations: maximum controller steps.
        lift: None, or ``"auto"`` to lift fingers when the grasp stalls above tolerance with
            >= 3 contacts (thesis 6.1.2): subsets with one finger fewer are searched first (then
            two fewer, down to two fingers), each started from the stalled positions; the first
            size with a converging subset wins, ties broken by fewest iterations.
        stall_iterations: steps without a decrease of eps_f + eps_tau~ that count as a stall
            (None: 60, or 20 on a mesh, where a decrease must be 1 %).
        max_escapes: escapes allowed per run (module docstring, "Escapes"; 0: none; None: 5,
            and 20 in a mesh's joint-step stage). A
            stall with the budget spent ends the run as before.
        **options: forwarded to :class:`ContactPositionController` (beta, max_backtracks,
            max_step_size, moment_jacobian, sphere_radius, spherical_step, force_step,
            escape).
        normals: on a :class:`~drake_grasp.geometry.mesh.MeshShape` with two contacts,
            ``"faces"`` (default: the mesh's own face normals and the cones of its edges and
            vertices, :mod:`drake_grasp.position.faceted`) or ``"smooth"`` (the controllers on
            the interpolated normal field only). Ignored on other shapes.
        max_separation: (``"faces"``) the largest distance between the two contacts [m],
            e.g. a hand's opening; equilibria farther apart are never chosen.
        squeeze_only: (``"faces"``) keep only squeezes (each outward normal pointing away
            from the other contact).
        level: (``"faces"``) ``(up, max_tilt_deg)``: keep only contact pairs whose line is
            within ``max_tilt_deg`` of the plane normal to ``up`` (3,) (a jaw closing
            horizontally; ``up`` in the shape's frame).

    Returns:
        A :class:`PositionSolution`. A stalled grasp with >= 3 contacts gets a
        ``lift_suggestion`` even without ``lift="auto"``.
    """
    if lift is not None:
        choose(lift, "lift", ("auto",))
    points, single = _as_grasps(positions)
    if not single:
        raise GraspInputError(f"positions must have shape (n, 3), got {points.shape}")
    _check_iterations(max_iterations, "max_iterations")
    model = "faces" if normals is None else choose(normals, "normals", ("faces", "smooth"))
    if max_separation is not None:
        max_separation = as_positive_float(max_separation, "max_separation")
    ctrl = ContactPositionController(shape, controller, parametrization, tol=tol, **options)
    on_mesh = hasattr(shape, "face_normals") and ctrl.interpolated
    two = points.shape[1] == 2
    if on_mesh and model == "faces" and two and ctrl.parametrization == "pole_free":
        # stage 1 is a short continuation: the polish and its remedies do the rest
        smooth = dict(
            controller=controller,
            tol=tol,
            max_iterations=min(max_iterations, _FACES_STAGE1_ITERATIONS),
            stall_iterations=stall_iterations,
            max_escapes=0 if max_escapes is None else max_escapes,
            **{"joint_step": False, **options},
        )

        def smooth_run(start):
            return optimize_contact_positions(shape, start, normals="smooth", **smooth)

        return solve_on_faces(
            shape,
            points[0],
            smooth_run,
            PositionSolution,
            controller=controller,
            tol=tol,
            max_separation=max_separation,
            squeeze_only=bool(squeeze_only),
            length=ctrl.length,
            level=_check_level(level),
        )
    max_escapes_arg = max_escapes
    stall_iterations, max_escapes = _stall_defaults(ctrl, stall_iterations, max_escapes)
    _check_iterations(stall_iterations, "stall_iterations")
    points = points[0]
    max_escapes = _check_escapes(max_escapes)
    run = _run_single(ctrl, points, max_iterations, stall_iterations, max_escapes)
    if (
        not run["converged"]
        and ctrl.interpolated
        and "joint_step" not in options
        and ctrl.parametrization == "pole_free"
    ):
        # a mesh's second stage: the joint Gauss-Newton steps from the same start
        # (module docstring, "Joint Gauss-Newton steps")
        joint = ContactPositionController(
            shape, controller, parametrization, tol=tol, joint_step=True, **options
        )
        escapes = _MESH_MAX_ESCAPES if max_escapes_arg is None else max_escapes
        second = _run_single(joint, points, max_iterations, stall_iterations, escapes)
        second["history"] = run["history"] + [
            (row[0] + run["iterations"], *row[1:]) for row in second["history"][1:]
        ]
        second["iterations"] += run["iterations"]
        run = second
    count = points.shape[0]
    active = tuple(range(count))
    solution = _solution(ctrl, run, active, lifted=())
    if on_mesh:
        from drake_grasp.geometry.normal_cones import face_angles_deg

        solution.face_angles_deg = tuple(
            float(a) for a in face_angles_deg(shape, solution.positions, solution.normals)
        )
    if not solution.stalled or count < 3:
        return solution
    suggestion, subset_run, subset = _search_lift(
        ctrl, run, max_iterations, stall_iterations, max_escapes
    )
    solution.lift_suggestion = suggestion
    if lift != "auto" or subset_run is None:
        return solution
    positions_all = run["positions"].copy()
    positions_all[list(subset)] = subset_run["positions"]
    normals_all = run["normals"].copy()
    normals_all[list(subset)] = subset_run["normals"]
    history = run["history"] + [
        (row[0] + run["iterations"], *row[1:]) for row in subset_run["history"][1:]
    ]
    lifted = tuple(i for i in range(count) if i not in subset)
    return PositionSolution(
        positions=positions_all,
        normals=normals_all,
        force_residual=subset_run["eps_f"],
        moment_residual=subset_run["eps_tau"] * ctrl.length**2,
        scaled_moment_residual=subset_run["eps_tau"],
        iterations=run["iterations"] + subset_run["iterations"],
        converged=subset_run["converged"],
        history_rows=history,
        stalled=subset_run["stalled"],
        lift_suggestion=suggestion,
        lifted=lifted,
        active=tuple(subset),
        controller=ctrl.controller,
        parametrization=ctrl.parametrization,
        length=ctrl.length,
    )


def _driver_escape(ctrl: ContactPositionController, out: dict, state: BatchState) -> bool:
    """Escape one grasp whose residual has not decreased for ``stall_iterations`` steps:
    updates ``out`` in place (as :meth:`ContactPositionController._advance` does) and says
    whether it escaped."""
    out["next_step"] = np.asarray(out["next_step"], dtype=float).copy()
    ctrl._escape_rows(out, state, np.array([0]), uphill=True)
    return bool(out["escape"][0])


def _run_single(
    ctrl: ContactPositionController, points, max_iterations, stall_iterations, max_escapes
):
    # ``points`` (n, 3) is already validated (a finite float array): skip the public checks
    count = points.shape[0]
    current = np.asarray(ctrl.shape.project(points), dtype=float).reshape(1, count, 3)
    state = ctrl.evaluate_batch(current)
    eps_f = float(state.eps_f[0])
    eps_tau = float(state.eps_tau[0])
    normals = state.normals[0]
    converged = bool(ctrl.converged_mask(state)[0])
    rows = [(0, "start", eps_f, eps_tau, 0.0, True, False, False, -1, "")]
    lam = np.array([ctrl.initial_step_size()])
    best = eps_f + eps_tau
    since_best = 0
    stalled = False
    iterations = 0
    escapes = 0
    while not converged and iterations < max_iterations:
        out, state = ctrl._advance(state, lam, _ESCAPE if escapes < max_escapes else _NO_ESCAPE)
        iterations += 1
        current = out["positions"]
        normals = out["normals"][0]
        eps_f = float(out["eps_f"][0])
        eps_tau = float(out["eps_tau"][0])
        lam = out["next_step"]
        converged = bool(out["converged"][0])
        accepted = bool(out["accepted"][0])
        escaped = bool(out["escape"][0])
        merit = eps_f + eps_tau
        if merit < best * (1.0 - ctrl.progress) or escaped:
            best, since_best = merit, 0
        else:
            since_best += 1
        if not converged and since_best >= stall_iterations and ctrl.escape:
            # no decrease for stall_iterations steps (a slow stall): escape from here too
            if escapes < max_escapes:
                escaped = _driver_escape(ctrl, out, state)
                if escaped:
                    state = ctrl._state(out["positions"], out["normals"])
                    current, normals = out["positions"], out["normals"][0]
                    eps_f, eps_tau = float(out["eps_f"][0]), float(out["eps_tau"][0])
                    lam, converged = out["next_step"], bool(out["converged"][0])
                    best, since_best = eps_f + eps_tau, 0
        escapes += escaped
        rows.append(
            (
                iterations,
                PHASE_NAMES[int(out["phase"][0])],
                eps_f,
                eps_tau,
                float(out["step"][0]),
                accepted,
                bool(out["alternation"][0]),
                escaped,
                int(out["escape_contact"][0]),
                _escape_kind_name(int(out["escape_kind"][0])),
            )
        )
        if not converged and ((not accepted and not escaped) or since_best >= stall_iterations):
            stalled = True
            break
    return {
        "positions": current[0],
        "normals": normals,
        "eps_f": eps_f,
        "eps_tau": eps_tau,
        "converged": converged,
        "stalled": stalled,
        "iterations": iterations,
        "history": rows,
    }


def _history_frame(rows, length: float) -> pd.DataFrame:
    columns = list(zip(*rows))
    scaled = np.array(columns[3], dtype=float)
    return pd.DataFrame(
        {
            "iteration": np.array(columns[0], dtype=int),
            "phase": np.array(columns[1], dtype=object),
            "force_residual": np.array(columns[2], dtype=float),
            "moment_residual": scaled * length**2,
            "scaled_moment_residual": scaled,
            "step": np.array(columns[4], dtype=float),
            "accepted": np.array(columns[5], dtype=bool),
            "alternation": np.array(columns[6], dtype=bool),
            "escape": np.array(columns[7], dtype=bool),
            "escape_contact": np.array(columns[8], dtype=int),
            "escape_kind": np.array(columns[9], dtype=object),
        }
    )


def _solution(ctrl, run, active, lifted) -> PositionSolution:
    return PositionSolution(
        positions=run["positions"],
        normals=run["normals"],
        force_residual=run["eps_f"],
        moment_residual=run["eps_tau"] * ctrl.length**2,
        scaled_moment_residual=run["eps_tau"],
        iterations=run["iterations"],
        converged=run["converged"],
        history_rows=run["history"],
        stalled=run["stalled"],
        lifted=lifted,
        active=active,
        controller=ctrl.controller,
        parametrization=ctrl.parametrization,
        length=ctrl.length,
    )


def _search_lift(ctrl, run, max_iterations, stall_iterations, max_escapes):
    """Subsets of the stalled contacts, largest first (6.1.2)."""
    from itertools import combinations

    count = run["positions"].shape[0]
    for size in range(count - 1, 1, -1):
        best = None
        for subset in combinations(range(count), size):
            sub_run = _run_single(
                ctrl,
                run["positions"][list(subset)],
                max_iterations,
                stall_iterations,
                max_escapes,
            )
            if sub_run["converged"] and (best is None or sub_run["iterations"] < best[0]):
                best = (sub_run["iterations"], subset, sub_run)
        if best is not None:
            _, subset, sub_run = best
            lifted = tuple(i for i in range(count) if i not in subset)
            suggestion = lifted[0] if len(lifted) == 1 else lifted
            return suggestion, sub_run, subset
    return None, None, None


# --------------------------------------------------------------------------------------------
# helpers
_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0


def _pinv_absolute(matrix: np.ndarray, cutoff: float) -> np.ndarray:
    """Batched pseudo-inverse dropping singular values below an ABSOLUTE cutoff (for the
    dimensionless J_tau: near a configuration where the moment cannot be changed, e.g. on a
    sphere where tau = -c x f, a relative cutoff would amplify round-off)."""
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    inverse = np.where(s > cutoff, 1.0 / np.where(s > cutoff, s, 1.0), 0.0)
    return np.einsum("...ji,...j,...kj->...ik", vt, inverse, u)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (np.cross costs ~10x more on small arrays)."""
    if a.size <= 192 and b.size <= 192:  # small: one einsum call beats nine ufunc calls
        return np.einsum("ijk,...j,...k->...i", _LEVI_CIVITA, a, b)
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _take(state: BatchState, rows: np.ndarray) -> BatchState:
    return BatchState(
        state.positions[rows],
        state.normals[rows],
        state.f[rows],
        state.tau[rows],
        state.eps_f[rows],
        state.eps_tau[rows],
    )


def _as_grasps(positions) -> tuple[np.ndarray, bool]:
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


def _positive_float(value, name: str) -> float:
    """:func:`as_positive_float` with a shortcut for a plain finite positive float (the
    defaults; ~10 us saved per check on the one-grasp path)."""
    if type(value) is float and 0.0 < value < math.inf:
        return value
    return as_positive_float(value, name)


_NO_ESCAPE = np.zeros(1, dtype=bool)
_ESCAPE = np.ones(1, dtype=bool)


def _escape_kind_name(code: int) -> str:
    return ESCAPE_KINDS[code] if code >= 0 else ""


def _stall_defaults(ctrl, stall_iterations, max_escapes) -> tuple:
    """The drivers' defaults: 60 steps and 5 escapes, or 20 and 20 with joint steps (meshes;
    module docstring, "Joint Gauss-Newton steps")."""
    if stall_iterations is None:
        stall_iterations = _MESH_STALL_ITERATIONS if ctrl.interpolated else _STALL_ITERATIONS
    if max_escapes is None:
        max_escapes = _MESH_MAX_ESCAPES if ctrl.joint_step else _MAX_ESCAPES
    return stall_iterations, max_escapes


def _check_level(level):
    if level is None:
        return None
    try:
        up, tilt = level
    except (TypeError, ValueError):
        raise GraspInputError(f"level must be (up, max_tilt_deg), got {level!r}") from None
    up = as_finite_array(up, "level up", shape=(3,))
    norm = float(np.linalg.norm(up))
    if norm == 0.0:
        raise GraspInputError("level up must be a non-zero vector")
    return up / norm, as_nonnegative_float(tilt, "level max_tilt_deg")


def _check_escapes(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise GraspInputError(f"max_escapes must be a non-negative integer, got {value!r}")
    return int(value)


def _check_iterations(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise GraspInputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
