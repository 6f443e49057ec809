"""The force-optimisation program of a fixed contact structure (thesis chapter 4): its
variables, cones, torsion bounds, equilibrium and cost in Drake's MathematicalProgram, and the
coefficient updates that re-pose it for a grasp.
:class:`~drake_grasp.force.optimizer.GraspForceOptimizer` solves it and checks the answer
(:mod:`drake_grasp.force.optimizer` for the problem and the conventions).

Cones (``cone=``)
-----------------
``"lorentz"`` (the exact cone, 4.16), for every contact with friction one
``AddLorentzConeConstraint`` on ``z = A_i f_i``, ``A_i = diag(mu, 1, 1)`` acting on
``(f_n, f_t1, f_t2)``, i.e. ``mu f_n >= ||(f_t1, f_t2)||`` (2.3), plus ``f_n >= 0`` for every
contact. The thesis writes the cone as ``f_t1^2 + f_t2^2 <= mu^2 f_n^2`` (4.16): that set is
a DOUBLE cone (it also admits pulling forces, ``f_n <= 0``); it is the separate line
``x_{i,1} >= 0`` that removes the lower nappe. The second-order-cone form used here is the
upper nappe already, and ``f_n >= 0`` is kept explicitly so the formulation stays correct
for ``mu = 0`` (where ``mu f_n >= 0`` would say nothing about ``f_n``).

``"pyramid"`` (the linearised cone, 4.21 for point contacts, 4.25 for soft fingers), with
``x = [f_c; alpha_c]`` and the filter matrices of :func:`pyramid_filter_matrices`:

    G T x = -w_ext,   N T x = F W x,   W x >= 0,   x_{i,1} >= 0,

``F = blockdiag(F_c, ..., F_c)`` (4.10) built from the s INSCRIBED edge vectors of
:func:`drake_grasp.mechanics.cones.pyramid_edges` (2.5). ``T x = f_c`` (4.19) selects the force
block of x, so ``G T x = -w_ext`` is bound to that block directly (the same constraint without
multiplying zeros). Frictionless contacts have no edges: they contribute no rows to N and
no alpha block (the thesis defines N_ci only for soft fingers and point contacts, 4.23).

Soft fingers, in both cones, add the torsional bound ``|tau_n| <= gamma f_n`` (2.4, 4.12) as
the two linear inequalities ``gamma f_n - tau_n >= 0`` and ``gamma f_n + tau_n >= 0`` (4.22).

Objectives (``objective=``), always over the FORCE components f_c only (alpha has weight 0,
4.15):

* ``"seed"``: the thesis objective ``0.5 f_c^T f_c + 1^T f_c`` (4.13-4.15). Note that its
  linear term also acts on the tangential and torsional components, so it rewards negative
  ``f_t1, f_t2, tau_n`` and the optimum depends on the (arbitrary) tangent frame: on the
  centred cube grasp it drives tau_n to -1 N m on both fingers. It is kept as the thesis
  wrote it; ``"l2"`` is the frame-invariant choice.
* ``"l2"``: ``0.5 f_c^T f_c`` (minimum-norm forces, invariant to the tangent frame with the
  exact cone).
* ``"normal_sum"``: ``sum_i f_n,i`` (a linear program / SOCP; the total squeezing force).

Scaling: the program is solved in a force unit F, the power of two above the load
``W = max(|force|_inf, |torque|_inf / L_arm)`` (L_arm, the moment arm: the longest torque
column ``||G[3:, j]||`` of a force component), and, outside ``2^-7 m <= arm <= 2^3 m``, a
length unit L (the power of two above the largest lever-arm entry of G): forces and alpha in
F, torsion in F L, equilibrium rows divided by F and F L, gamma / L in the torsion bound, the
cost divided by a positive constant (same optimum). Results are returned in N and N m. Powers
of two keep this exact; with the force unit at the load, the solution's size in the program is
the ratio of the forces to the load (see ``docs/force_optimization.md``).
"""

from __future__ import annotations

import operator
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg
from pydrake.solvers import (
    ClarabelSolver,
    ClpSolver,
    CsdpSolver,
    GurobiSolver,
    IpoptSolver,
    MathematicalProgram,
    MathematicalProgramResult,
    MosekSolver,
    NloptSolver,
    OsqpSolver,
    ScsSolver,
    SnoptSolver,
    SolverOptions,
)

from drake_grasp._validation import (
    choose,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.cones import (
    check_edges,
    pyramid_matrix,
)
from drake_grasp.mechanics.contact import ContactModel, _as_model

__all__ = [
    "CONES",
    "OBJECTIVES",
    "SOLVERS",
    "ForceProgram",
    "lorentz_cone_matrix",
    "pyramid_filter_matrices",
]

CONES = ("lorentz", "pyramid")
OBJECTIVES = ("seed", "l2", "normal_sum")

#: Solver names accepted by ``solver=`` and the Drake solver classes they map to.
SOLVERS = {
    "clarabel": ClarabelSolver,
    "scs": ScsSolver,
    "mosek": MosekSolver,
    "gurobi": GurobiSolver,
    "osqp": OsqpSolver,
    "ipopt": IpoptSolver,
    "snopt": SnoptSolver,
    "nlopt": NloptSolver,
    "clp": ClpSolver,
    "csdp": CsdpSolver,
}


def lorentz_cone_matrix(friction: float) -> np.ndarray:
    """A = diag(mu, 1, 1): ``A [f_n, f_t1, f_t2]`` in the Lorentz cone iff mu f_n >= ||f_t||."""
    return np.diag([float(friction), 1.0, 1.0])


def _as_models(model, num_contacts: int) -> tuple[ContactModel, ...]:
    if isinstance(model, ContactModel | str):
        return (_as_model(model),) * num_contacts
    if not isinstance(model, Sequence):
        raise GraspInputError(f"model must be a ContactModel or a sequence of them, got {model!r}")
    models = tuple(_as_model(m) for m in model)
    if len(models) != num_contacts:
        raise GraspInputError(
            f"model lists {len(models)} contact models for num_contacts={num_contacts}: {model!r}"
        )
    return models


def pyramid_filter_matrices(
    models: Sequence[ContactModel] | ContactModel, edges: int, num_contacts: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filter matrices T (4.17), W (4.18) and N (4.23, 4.24) of the linearised problem.

    With l the number of force components and n_f the number of contacts WITH friction (all
    contacts in the thesis), x = [f_c; alpha_c] has l + n_f s entries and

    * ``T = [I_l, 0]`` in R^{l x (l + n_f s)}, ``T x = f_c`` (4.19);
    * ``W = [0, I_{n_f s}]`` in R^{n_f s x (l + n_f s)}, ``W x = alpha_c`` (4.20);
    * ``N = blockdiag(N_c1, ...)`` in R^{3 n_f x l} picks ``(f_n, f_t1, f_t2)`` of each
      contact with friction: ``N_ci = [I_3, 0]`` (3 x 4) for a soft finger, ``I_3`` for a
      point contact (4.23). A frictionless contact contributes a zero 0 x 1 block (no rows:
      it has no pyramid).

    Args:
        models: the contact models (or one model with ``num_contacts``).
        edges: s, the pyramid edge count (>= 3).
        num_contacts: needed only when ``models`` is a single ContactModel.
    """
    s = check_edges(edges)
    if isinstance(models, ContactModel | str):
        if num_contacts is None:
            raise GraspInputError("num_contacts is required when models is a single model")
        models = _as_models(models, int(num_contacts))
    else:
        models = tuple(_as_model(m) for m in models)
    if not models:
        raise GraspInputError("pyramid_filter_matrices needs at least one contact model")
    l_total = sum(m.num_components for m in models)
    blocks = []
    for m in models:
        if m is ContactModel.FRICTIONLESS:
            blocks.append(np.zeros((0, 1)))
        else:
            blocks.append(np.eye(3, m.num_components))
    n_matrix = scipy.linalg.block_diag(*blocks)
    n_alpha = s * n_matrix.shape[0] // 3
    t_matrix = np.hstack([np.eye(l_total), np.zeros((l_total, n_alpha))])
    w_matrix = np.hstack([np.zeros((n_alpha, l_total)), np.eye(n_alpha)])
    return t_matrix, w_matrix, n_matrix


def _make_solver(name: str):
    solver_name = choose(name, "solver", SOLVERS)
    solver = SOLVERS[solver_name]()
    if not solver.available():
        raise GraspInputError(
            f"solver {name!r} ({solver.SolverName()}) is not available in this Drake build"
        )
    if not solver.enabled():
        raise GraspInputError(
            f"solver {name!r} ({solver.SolverName()}) is not enabled (missing license or "
            "environment variable, see Drake's documentation)"
        )
    return solver


class ForceProgram:
    """The MathematicalProgram of :class:`~drake_grasp.force.optimizer.GraspForceOptimizer`
    (its arguments), built once for ``num_contacts`` contacts of the given models; its
    coefficients (mu, gamma, the wrench, the units of the scaling) are updated in place."""

    def __init__(
        self,
        num_contacts: int,
        model: ContactModel | Sequence[ContactModel] = ContactModel.SOFT_FINGER,
        cone: str = "lorentz",
        edges: int = 32,
        objective: str = "seed",
        solver: str = "clarabel",
        solver_options: Mapping[str, Any] | None = None,
    ):
        if (
            isinstance(num_contacts, bool)
            or not isinstance(num_contacts, int | np.integer)
            or num_contacts < 1
        ):
            raise GraspInputError(f"num_contacts must be an integer >= 1, got {num_contacts!r}")
        self.num_contacts = int(num_contacts)
        self.models = _as_models(model, self.num_contacts)
        self.cone = choose(cone, "cone", CONES)
        self._is_pyramid = self.cone == "pyramid"
        self.edges = check_edges(edges)
        self.objective = choose(objective, "objective", OBJECTIVES)
        self.solver_key = choose(solver, "solver", SOLVERS)
        self._solver = _make_solver(self.solver_key)
        self.solver_name = self._solver.SolverName()
        self._options = SolverOptions()
        for key, value in dict(solver_options or {}).items():
            if not isinstance(key, str):
                raise GraspInputError(f"solver option names must be strings, got {key!r}")
            if isinstance(value, bool) or not isinstance(value, int | float | str):
                raise GraspInputError(
                    f"solver option {key!r} must be an int, float or str, got {value!r}"
                )
            self._options.SetOption(self._solver.solver_id(), key, value)
        if solver_options:
            self._check_options(dict(solver_options))
        self._result = MathematicalProgramResult()
        self._solver_options = dict(solver_options or {})

        # Structure of f_c.
        sizes = [m.num_components for m in self.models]
        self.num_components = int(sum(sizes))
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        self._slices = [slice(int(a), int(a) + n) for a, n in zip(starts, sizes)]
        self._normal_index = starts.copy()
        self._friction_contacts = [
            i for i, m in enumerate(self.models) if m is not ContactModel.FRICTIONLESS
        ]
        self._soft_contacts = [
            i for i, m in enumerate(self.models) if m is ContactModel.SOFT_FINGER
        ]
        # Index arrays for the vectorised residual check.
        fric_starts = starts[self._friction_contacts]
        soft_starts = starts[self._soft_contacts]
        self._fric_n, self._fric_t1, self._fric_t2 = fric_starts, fric_starts + 1, fric_starts + 2
        self._soft_n, self._soft_tau = soft_starts, soft_starts + 3
        self._normal_index_list = [int(i) for i in starts]
        self._fric_n_list = [int(i) for i in fric_starts]
        self._soft_n_list = [int(i) for i in soft_starts]
        # (start, 0 frictionless / 1 point with friction / 2 soft finger) per contact, for the
        # exact cone's one-pass residual check.
        kinds = {ContactModel.FRICTIONLESS: 0, ContactModel.POINT_WITH_FRICTION: 1}
        self._contact_checks = [
            (int(i), kinds.get(m, 2)) for i, m in zip(starts, self.models, strict=True)
        ]
        # Facet normals m_j (angles 2 pi (j - 1/2) / s) of the inscribed pyramid, as in
        # friction_cone.pyramid_violation, and its inradius factor cos(pi / s).
        mid = 2.0 * np.pi * (np.arange(self.edges) + 0.5) / self.edges
        self._facets = np.column_stack([np.cos(mid), np.sin(mid)])
        self._inradius = float(np.cos(np.pi / self.edges))
        self._mu: float | None = None
        self._wrench_key: bytes | None = None  # see _set_wrench
        self._gamma: float | None = None
        # Scaling (see _scale): columns of G that carry a force (their torque rows hold the
        # lever arms), and the torsion components (scaled by force x length).
        force_columns = [
            int(j)
            for i, m in zip(starts, self.models)
            for j in range(i, i + min(3, m.num_components))
        ]
        # The torque-row entries of the force columns (3 or more), from G[3:].ravel().tolist().
        self._lever_arms = operator.itemgetter(
            *[r * self.num_components + c for r in range(3) for c in force_columns]
        )
        self._torsion_index = soft_starts + 3
        self._num_force_columns = len(force_columns)
        self._scale_key: tuple[float, float] | None = None  # (force scale, length scale)
        self._scaled_for: bytes | None = None  # the wrench the scaled right-hand side is for
        self._length = 1.0
        self._build()

    # ------------------------------------------------------------------ construction
    def _check_options(self, options: dict) -> None:
        """Solve a one-variable LP with the options, so that a name or value the solver
        rejects raises GraspInputError here (Drake raises RuntimeError only at Solve)."""
        probe = MathematicalProgram()
        x = probe.NewContinuousVariables(1, "x")
        probe.AddBoundingBoxConstraint(0.0, 1.0, x)
        probe.AddLinearCost(np.ones(1), 0.0, x)
        try:
            self._solver.Solve(probe, None, self._options)
        except RuntimeError as exc:
            raise GraspInputError(
                f"solver_options {options!r} rejected by {self.solver_name}: {exc}"
            ) from exc

    def _build(self) -> None:
        prog = MathematicalProgram()
        l_total = self.num_components
        f = prog.NewContinuousVariables(l_total, "f")
        self._f = f
        n_f = len(self._friction_contacts)
        placeholder_mu, placeholder_gamma = 1.0, 1.0
        if self.cone == "pyramid" and n_f:
            alpha = prog.NewContinuousVariables(n_f * self.edges, "alpha")
        else:
            alpha = np.empty(0, dtype=object)
        self._alpha = alpha
        self._num_x = l_total + len(alpha)

        # Equilibrium G T x = -w_ext (2.29), with placeholder coefficients.
        placeholder_g = np.zeros((6, l_total))
        placeholder_g[:, : min(6, l_total)] = np.eye(6, min(6, l_total))
        self._equilibrium = prog.AddLinearEqualityConstraint(
            placeholder_g, np.zeros(6), f
        ).evaluator()

        # f_n >= 0 for every contact (x_{i,1} >= 0 in 4.16/4.21/4.25).
        prog.AddBoundingBoxConstraint(
            np.zeros(self.num_contacts), np.full(self.num_contacts, np.inf), f[self._normal_index]
        )

        # Friction cones.
        self._lorentz = []
        self._pyramid = None
        if self.cone == "lorentz":
            for i in self._friction_contacts:
                start = self._slices[i].start
                self._lorentz.append(
                    prog.AddLorentzConeConstraint(
                        lorentz_cone_matrix(placeholder_mu), np.zeros(3), f[start : start + 3]
                    ).evaluator()
                )
        elif n_f:
            # N T x - F W x = 0 (4.21/4.25), bound to (f_c, alpha_c): [N, -F].
            t_matrix, w_matrix, n_matrix = pyramid_filter_matrices(self.models, self.edges)
            self._t_matrix, self._w_matrix, self._n_matrix = t_matrix, w_matrix, n_matrix
            self._pyramid = prog.AddLinearEqualityConstraint(
                self._pyramid_equality(placeholder_mu),
                np.zeros(3 * n_f),
                np.concatenate([f, alpha]),
            ).evaluator()
            # W x >= 0 (4.6, 4.9).
            prog.AddBoundingBoxConstraint(np.zeros(len(alpha)), np.full(len(alpha), np.inf), alpha)

        # Soft-finger torsion (4.22): gamma f_n - tau_n >= 0 and gamma f_n + tau_n >= 0.
        self._torsion = None
        if self._soft_contacts:
            n_s = len(self._soft_contacts)
            torsion_vars = []
            for i in self._soft_contacts:
                start = self._slices[i].start
                torsion_vars.extend([f[start], f[start + 3]])
            self._torsion = prog.AddLinearConstraint(
                self._torsion_matrix(placeholder_gamma),
                np.zeros(2 * n_s),
                np.full(2 * n_s, np.inf),
                np.array(torsion_vars),
            ).evaluator()

        # Cost over the force components only (alpha weight 0, 4.15).
        self._cost = None
        if self.objective == "seed":
            self._cost = prog.AddQuadraticCost(
                np.eye(l_total), np.ones(l_total), f, is_convex=True
            ).evaluator()
        elif self.objective == "l2":
            self._cost = prog.AddQuadraticCost(
                np.eye(l_total), np.zeros(l_total), f, is_convex=True
            ).evaluator()
        else:
            prog.AddLinearCost(np.ones(self.num_contacts), 0.0, f[self._normal_index])

        if not self._solver.AreProgramAttributesSatisfied(prog):
            raise GraspInputError(
                f"solver {self.solver_key!r} cannot solve the cone={self.cone!r}, "
                f"objective={self.objective!r} program: "
                + self._solver.ExplainUnsatisfiedProgramAttributes(prog)
            )
        self._prog = prog

    def _pyramid_equality(self, mu: float) -> np.ndarray:
        """[N, -F] so that [N, -F] [f_c; alpha_c] = N T x - F W x (F kept for the check)."""
        self._f_matrix = pyramid_matrix(mu, self.edges, len(self._friction_contacts))
        return np.hstack([self._n_matrix, -self._f_matrix])

    def _torsion_matrix(self, gamma: float) -> np.ndarray:
        n_s = len(self._soft_contacts)
        matrix = np.zeros((2 * n_s, 2 * n_s))
        rows = np.arange(2 * n_s)
        matrix[rows, rows - rows % 2] = gamma  # gamma f_n in both rows of each contact
        matrix[rows, rows - rows % 2 + 1] = np.tile([-1.0, 1.0], n_s)  # -tau_n, +tau_n
        return matrix

    @property
    def prog(self) -> MathematicalProgram:
        """The underlying MathematicalProgram (for inspection; do not add to it). Its
        coefficients are in the scaled units of the last solve (see the module docstring)."""
        return self._prog

    @property
    def filter_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, W, N) of the pyramid formulation (only for ``cone="pyramid"``)."""
        if self.cone != "pyramid":
            raise GraspInputError("filter matrices exist only for cone='pyramid'")
        return pyramid_filter_matrices(self.models, self.edges)

    def _set_wrench(self, wrench: np.ndarray) -> None:
        """Keep a checked wrench with its negation and Python floats.

        :meth:`solve` skips the check and this set-up when the next wrench has the same bytes
        (the usual case: one wrench, many grasps); a bitwise comparison, so ``-0.0`` and
        ``0.0`` stay distinct and an in-place change of the caller's array is seen.
        """
        self._wrench = wrench.copy()
        self._minus_wrench = -wrench
        self._wrench_list = wrench.tolist()
        self._wrench_key = wrench.tobytes()
        wl = self._wrench_list
        self._force_load = max(abs(wl[0]), abs(wl[1]), abs(wl[2]))
        self._torque_load = max(abs(wl[3]), abs(wl[4]), abs(wl[5]))

    def _update_friction(self, mu: float, gamma: float) -> None:
        if mu != self._mu:
            if self.cone == "lorentz":
                a_matrix = lorentz_cone_matrix(mu)
                zero = np.zeros(3)
                for constraint in self._lorentz:
                    constraint.UpdateCoefficients(a_matrix, zero)
            elif self._pyramid is not None:
                self._pyramid.UpdateCoefficients(
                    self._pyramid_equality(mu), np.zeros(3 * len(self._friction_contacts))
                )
            self._mu = mu
        if gamma != self._gamma:
            self._update_torsion(gamma, self._length)
            self._gamma = gamma

    def _update_torsion(self, gamma: float, length: float) -> None:
        # In scaled units tau_n = F L y_tau and f_n = F y_n: |y_tau| <= (gamma / L) y_n.
        if self._torsion is not None:
            n_rows = 2 * len(self._soft_contacts)
            self._torsion.UpdateCoefficients(
                self._torsion_matrix(gamma / length), np.zeros(n_rows), np.full(n_rows, np.inf)
            )

    def _scale(self, force: float, length: float) -> None:
        """Rescale the program to forces in units of ``force`` [N] and lengths in ``length`` [m].

        Both are powers of two (exact in floating point). The decision variables become
        ``y = D^-1 x``, ``D`` = ``force`` on every force component and alpha, ``force *
        length`` on every torsion component; the equilibrium rows are divided by ``force``
        (force rows) and ``force * length`` (torque rows); the torsion bound uses
        ``gamma / length``; the cost is the original one divided by a positive constant, so
        that its largest coefficient is about 1 (the optimum is unchanged).
        """
        self._scale_key = (force, length)
        if length != self._length:
            self._length = length
            if self._gamma is not None:
                self._update_torsion(self._gamma, length)
        n = self.num_components
        unit = np.ones(self._num_x)
        unit[self._torsion_index] = length
        self._x_scale = force * unit  # x = x_scale * y
        self._row_scale = np.array([force] * 3 + [force * length] * 3)
        self._row_scale_list = self._row_scale.tolist()
        # G scaled: torque rows / L, torsion columns * L (exact: L is a power of two).
        self._g_factor = np.ones((6, n))
        self._g_factor[3:] /= length
        self._g_factor[:, self._torsion_index] *= length
        self._minus_scaled_wrench = self._minus_wrench / self._row_scale
        self._scaled_wrench_list = (-self._minus_scaled_wrench).tolist()
        e = unit[:n]
        if self.objective == "seed":
            # J(D y) = 0.5 F^2 y'E^2 y + F 1'E y; divided by F max(F, 1).
            self._cost_factor = force * max(force, 1.0)
            self._cost.UpdateCoefficients(
                np.diag(force * force / self._cost_factor * e * e), force / self._cost_factor * e
            )
        elif self.objective == "l2":
            self._cost_factor = force * force  # J(D y) = 0.5 F^2 y'E^2 y
            self._cost.UpdateCoefficients(np.diag(e * e), np.zeros(n))
        else:
            self._cost_factor = force  # sum f_n = F sum y_n
