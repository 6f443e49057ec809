"""Contact-force optimisation in Drake's MathematicalProgram (thesis chapter 4).

Given a grasp (contacts, friction mu, torsional friction gamma) and the external wrench
``w_ext`` acting on the object, find contact-frame force components ``f_c`` (2.24, 4.7) that

* balance the wrench, ``G f_c = -w_ext`` (2.29, first line of 4.16/4.21/4.25),
* lie in every contact's friction cone, and
* minimise a convex objective.

Conventions are those of :mod:`drake_grasp.mechanics.contact`: components are normal first,
``[f_n, f_t1, f_t2, tau_n]`` for a soft finger, ``[f_n, f_t1, f_t2]`` for a point contact with
friction and ``[f_n]`` for a frictionless contact, with ``f_n >= 0`` compressive.

The program (cones, objectives, scaling) is :class:`~drake_grasp.force.program.ForceProgram`;
this module solves it and checks every answer.

Accuracy: a solver's success flag is not trusted on its own. Every returned solution has
been checked to be within ``SOLUTION_TOLERANCE = 1e-6`` of the LOAD:
``max(|r_force|_inf, |r_torque|_inf / L_arm) <= 1e-6 W`` for ``r = G f_c + w_ext``, and every
cone violation (exact: :func:`~drake_grasp.mechanics.cones.cone_violation`; pyramid:
:func:`~drake_grasp.mechanics.cones.pyramid_violation`, ``-min(alpha)`` and
``||N T x - F W x||_inf``; torsion violations over L_arm) at most ``1e-6 W`` (a load below
2^-600 N is judged against 2^-600 N; no load at all against 1 N). The size of the forces does
not loosen it: a grasp whose forces must be 1e6 x its load is refused, not answered with a
residual of 1e-3 of the load. ``ForceSolution.relative_residual`` reports the ratio. A
Clarabel solve (default options) that fails the check or stops without a verdict is repeated
once with :data:`TIGHT_CLARABEL_OPTIONS`; a solver that still reports success on a solution
outside these bounds raises :class:`InaccurateSolutionError`. A solver that reports
infeasibility raises :class:`~drake_grasp.errors.InfeasibleGraspError`, after a check for the
quadratic objectives: the same constraints with the linear objective ``"normal_sum"`` must be
infeasible too (Clarabel can call a feasible QP infeasible when its forces are far above the
load); if that LP finds admissible forces, the QP is solved again in their units, and a second
failure is an InaccurateSolutionError, never "infeasible". Optimality is the solver's own (Clarabel:
relative duality gap 1e-8): the optimal value is that accurate, but forces the objective
barely penalises can sit ~1e-4 N inside a bound they touch at the exact optimum (tighten
``tol_gap_abs`` / ``tol_gap_rel`` through ``solver_options`` if that matters).

A GraspForceOptimizer holds one program and one result object: it is not thread-safe; use
one per thread.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from operator import add as _add
from typing import Any

import numpy as np
from pydrake.solvers import (
    SolutionResult,
    SolverOptions,
)

from drake_grasp._validation import (
    MAX_FRICTION,
    MAX_TORSIONAL_FRICTION,
    as_bounded_float,
    as_finite_array,
    as_wrench,
)
from drake_grasp.errors import GraspInputError, InaccurateSolutionError, InfeasibleGraspError
from drake_grasp.force.program import ForceProgram
from drake_grasp.mechanics.contact import ContactModel
from drake_grasp.mechanics.grasp import Grasp

__all__ = ["SOLUTION_TOLERANCE", "ForceSolution", "GraspForceOptimizer", "optimize_grasp_forces"]

#: Relative/absolute tolerance of the post-solve check (see the module docstring).
SOLUTION_TOLERANCE = 1e-6

#: Clarabel's tolerances (defaults 1e-8; tol_ktratio 1e-6) for the one repeat of a solve whose
#: answer fails the check or that stops without a verdict: a grasp whose forces are 100-1000 x
#: its load needs about 1e-9 of the solution's size to be within 1e-6 of the load.
TIGHT_CLARABEL_OPTIONS = {
    "tol_feas": 1e-12,
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_ktratio": 1e-10,
}

MIN_ARM = 2.0**-30  # about 1e-9 m
MIN_FORCE_UNIT = 2.0**-600  # F L stays a normal float for every L
#: Lever arms [m] solved in m; outside this window lengths are rescaled by powers of two.
#: Forces are always solved in units of the load: in N, Clarabel calls a feasible QP
#: infeasible when a 682 N load needs forces of 240 x its size (tests/test_fuzz_invariants.py).
_LENGTHS = (2.0**-7, 2.0**3)

_SOLUTION_FOUND = SolutionResult.kSolutionFound
_FLOAT64 = np.dtype(np.float64)  # the canonical float64 dtype (fast identity check)
_perf_counter = time.perf_counter

_INFEASIBLE_RESULTS = (
    SolutionResult.kInfeasibleConstraints,
    SolutionResult.kInfeasibleOrUnbounded,
)


@dataclass
class ForceSolution:
    """Optimal contact forces for one grasp.

    Attributes:
        forces: one component array per contact (normal first, see the module docstring).
        normal_forces: f_n of every contact, shape (n_c,).
        objective_value: the optimal cost (0.5 f^T f + 1^T f, 0.5 f^T f or sum f_n).
        solution_result: the solver's ``pydrake.solvers.SolutionResult``.
        solver_name: the Drake solver's name (e.g. ``"Clarabel"``).
        solve_time_s: wall-clock time of the solver call (Drake's ``Solve``) [s].
        x: the whole decision vector: ``f_c`` (lorentz) or ``[f_c; alpha_c]`` (pyramid).
        alpha: the pyramid edge weights alpha_c (4.8), ``None`` for the exact cone.
        equality_residual: ``||G f_c + w_ext||_inf`` [N, N m].
        cone_residual: the largest friction-cone / torsion violation over the contacts (0
            when inside; for the pyramid also alpha's negativity and ``N T x - F W x``).
        cone: ``"lorentz"`` or ``"pyramid"``.
        objective: ``"seed"``, ``"l2"`` or ``"normal_sum"``.
        edges: s for the pyramid, ``None`` for the exact cone.
        relative_residual: the larger of the equilibrium and cone residuals relative to the
            load, torques over the moment arm (see the module docstring); at most
            ``SOLUTION_TOLERANCE`` (1e-6) for every returned solution.
    """

    forces: list[np.ndarray]
    normal_forces: np.ndarray
    objective_value: float
    solution_result: SolutionResult
    solver_name: str
    solve_time_s: float
    x: np.ndarray
    alpha: np.ndarray | None = None
    equality_residual: float = 0.0
    cone_residual: float = 0.0
    cone: str = "lorentz"
    objective: str = "seed"
    edges: int | None = field(default=None)
    relative_residual: float = 0.0

    @property
    def stacked_forces(self) -> np.ndarray:
        """f_c (2.24), the per-contact components stacked."""
        return np.concatenate(self.forces)


class GraspForceOptimizer(ForceProgram):
    """The force-optimisation program built once and re-solved for many grasps.

    The MathematicalProgram (variables, one Lorentz cone per frictional contact or the
    pyramid equalities, torsion inequalities, equilibrium equality and cost) is created in
    ``__init__`` for a fixed contact structure; :meth:`solve` only rewrites coefficients with
    ``UpdateCoefficients``: the grasp matrix and wrench in the equality binding every call,
    mu (in the Lorentz ``A`` matrices / the pyramid's F) and gamma (in the torsion
    inequalities) only when they change. The Drake solver object, its SolverOptions and the
    MathematicalProgramResult are kept and reused. See the module docstring for the maths.

    Args:
        num_contacts: n_c.
        model: one ContactModel for every contact, or a sequence of n_c models.
        cone: ``"lorentz"`` (exact, 4.16) or ``"pyramid"`` (linearised, 4.21/4.25).
        edges: s, the pyramid edge count (>= 3; validated even for the Lorentz cone).
        objective: ``"seed"`` (4.14/4.15), ``"l2"`` or ``"normal_sum"``.
        solver: a name in :data:`SOLVERS`. An unknown, unavailable or unlicensed solver, or
            one that cannot take the program (OSQP, Clp and CSDP take no Lorentz cones; CSDP
            no quadratic cost), raises GraspInputError with Drake's explanation.
        solver_options: optional ``{option_name: value}`` (int, float or str values)
            passed to that solver, e.g. ``{"eps_abs": 1e-9, "eps_rel": 1e-9}`` for SCS or
            ``{"max_iter": 50}`` for Clarabel. Names or values the solver rejects raise
            GraspInputError here (checked on a one-variable LP), not at the first solve.

    Example (two soft fingers, gravity on a 2 kg object)::

        optimizer = GraspForceOptimizer(2, objective="l2")
        for grasp in grasps:
            solution = optimizer.solve(grasp, [0, 0, -19.62, 0, 0, 0])
    """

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
        super().__init__(num_contacts, model, cone, edges, objective, solver, solver_options)
        # A second try for answers that fail the accuracy check (Clarabel, default options).
        self._tight_options = None
        if self.solver_key == "clarabel" and not solver_options:
            self._tight_options = SolverOptions()
            for key, value in TIGHT_CLARABEL_OPTIONS.items():
                self._tight_options.SetOption(self._solver.solver_id(), key, value)
        self._feasibility_checker: GraspForceOptimizer | None = None

    def _check_grasp(self, grasp) -> None:
        if not isinstance(grasp, Grasp):
            raise GraspInputError(f"grasp must be a drake_grasp.Grasp, got {grasp!r}")
        if grasp.num_contacts != self.num_contacts:
            raise GraspInputError(
                f"grasp has {grasp.num_contacts} contacts but the optimizer was built for "
                f"num_contacts={self.num_contacts}"
            )
        if grasp.models != self.models:
            raise GraspInputError(
                f"grasp contact models {[m.value for m in grasp.models]} differ from the "
                f"optimizer's {[m.value for m in self.models]}"
            )

    def solve(self, grasp: Grasp, external_wrench) -> ForceSolution:
        """Optimal contact forces for ``grasp`` under ``external_wrench`` = [force; torque].

        The wrench acts on the object at its centre of mass, expressed in O (gravity is
        ``[0, 0, -m g, 0, 0, 0]``). Raises InfeasibleGraspError when no admissible forces
        exist, InaccurateSolutionError when the solver's answer fails the residual check and
        GraspInputError on malformed input or a grasp of another structure.
        """
        # Fast path: a Grasp of this structure (the models tuple is cached on the Grasp, and
        # equal models imply equal contact counts); anything else gets the full check.
        if type(grasp) is not Grasp or grasp._models != self.models:
            self._check_grasp(grasp)
        w = external_wrench
        if not (
            type(w) is np.ndarray
            and w.dtype is _FLOAT64
            and w.shape == (6,)
            and w.tobytes() == self._wrench_key
        ):
            self._set_wrench(as_wrench(w))
        return self._solve(grasp.grasp_matrix(), grasp.friction, grasp.torsional_friction)

    def solve_matrix(
        self, grasp_matrix, external_wrench, friction: float, torsional_friction: float = 0.0
    ) -> ForceSolution:
        """Like :meth:`solve` with the grasp matrix G (6 x l, 2.22) given directly."""
        g_matrix = grasp_matrix
        if not (
            type(g_matrix) is np.ndarray
            and g_matrix.shape == (6, self.num_components)
            and g_matrix.dtype == np.float64
            and math.isfinite(g_matrix.sum())
        ):
            g_matrix = as_finite_array(grasp_matrix, "grasp_matrix", (6, self.num_components))
        self._set_wrench(as_wrench(external_wrench))
        mu = _as_coefficient(friction, "friction", MAX_FRICTION)
        gamma = _as_coefficient(torsional_friction, "torsional_friction", MAX_TORSIONAL_FRICTION)
        return self._solve(g_matrix, mu, gamma)

    def _solve(
        self, g_matrix, mu: float, gamma: float, force_unit: float | None = None, options=None
    ) -> ForceSolution:
        """Solve for the wrench last given to :meth:`_set_wrench` (in the force unit
        ``force_unit`` [N] when given, else the load's), with ``options`` (default: the
        optimizer's). A solve that fails the accuracy check, or stops without a verdict, is
        repeated once with :data:`TIGHT_CLARABEL_OPTIONS` when those apply."""
        if options is None:
            options = self._options
            retry = self._tight_options
        else:
            retry = None
        if mu != self._mu or gamma != self._gamma:
            self._update_friction(mu, gamma)
        wrench = self._wrench
        # Length unit: the largest lever-arm entry of G (torque rows of the force columns),
        # kept at 1 m inside a window where Clarabel's own equilibration suffices; force unit:
        # the load, always. Both powers of two, so a batch of similar grasps keeps one
        # scaling (no coefficient updates).
        arms = self._lever_arms(g_matrix[3:].ravel().tolist())
        arm = max(max(arms), -min(arms))
        if arm < MIN_ARM:  # contacts (nearly) at the centre of mass: no length to scale by
            arm = MIN_ARM
        length = 1.0 if _LENGTHS[0] <= arm <= _LENGTHS[1] else _power_of_two(arm)
        # The load of the accuracy check: the wrench with its torque over the largest moment
        # arm of a unit contact force (the longest torque column of a force component).
        k = self._num_force_columns
        moment_arm = max(map(math.hypot, arms[:k], arms[k : 2 * k], arms[2 * k :]))
        if moment_arm < MIN_ARM:
            moment_arm = MIN_ARM
        load = self._force_load
        if self._torque_load > load * moment_arm:
            load = self._torque_load / moment_arm
        if force_unit is not None:
            force = force_unit
        elif load == 0.0:
            force = 1.0
        else:  # a subnormal load must not make F L underflow to 0 (a NaN row aborts Drake)
            force = _power_of_two(load) if load > MIN_FORCE_UNIT else MIN_FORCE_UNIT
        if self._scale_key != (force, length) or self._scaled_for != self._wrench_key:
            self._scale(force, length)
            self._scaled_for = self._wrench_key
        scaled_g = g_matrix * self._g_factor if length != 1.0 else g_matrix
        self._equilibrium.UpdateCoefficients(scaled_g, self._minus_scaled_wrench)
        result = self._result
        start = _perf_counter()
        self._solver.Solve(self._prog, None, options, result)
        solve_time = _perf_counter() - start
        success = result.is_success()
        if not success and result.get_solution_result() not in _INFEASIBLE_RESULTS:
            # An interior-point run that stalls (Clarabel: InsufficientProgress; how often:
            # docs/force_optimization.md, "The maths") is retried once with the force unit
            # doubled: a different path to the same optimum.
            force *= 2.0
            self._scale(force, length)
            self._equilibrium.UpdateCoefficients(scaled_g, self._minus_scaled_wrench)
            start = _perf_counter()
            self._solver.Solve(self._prog, None, options, result)
            solve_time += _perf_counter() - start
            success = result.is_success()
        if not success:
            status = result.get_solution_result()
            if status in _INFEASIBLE_RESULTS:
                if self.objective != "normal_sum" and force_unit is None:
                    return self._recheck_infeasible(g_matrix, mu, gamma)
                raise InfeasibleGraspError(
                    f"the grasp is infeasible: no contact forces within the friction cones "
                    f"(mu={mu}, gamma={gamma}, cone={self.cone!r}) resist the external wrench "
                    f"{wrench.tolist()} ({self.solver_name}: {status.name})",
                    external_wrench=wrench.copy(),
                    solution_result=status,
                )
            if retry is not None:
                return self._solve(g_matrix, mu, gamma, force_unit, retry)
            raise InaccurateSolutionError(
                f"{self.solver_name} returned {status.name} for the external wrench "
                f"{wrench.tolist()}: no verified solution",
                external_wrench=wrench.copy(),
                solution_result=status,
            )
        y = result.get_x_val()  # scaled, ordered [f_c; alpha_c]
        n = self.num_components
        x = y if force == 1.0 and length == 1.0 else y * self._x_scale
        f = x[:n]
        # The check (see the module docstring): |G f + w| in N and N m (the scaled rows times
        # powers of two: exact), torques and torsions over the moment arm, relative to the load.
        rows = list(map(_add, scaled_g.dot(y[:n]).tolist(), self._scaled_wrench_list))
        residual = list(map(_abs_mul, rows, self._row_scale_list))
        equality_residual = max(residual)
        relative = max(max(residual[:3]), max(residual[3:]) / moment_arm)
        forces, torsions = self._violations(x, mu, gamma)
        cone_residual = forces if forces > torsions else torsions
        if forces > relative:
            relative = forces
        if torsions > relative * moment_arm:
            relative = torsions / moment_arm
        # The reference: the load (below the smallest force unit, that unit; no load: 1 N).
        relative /= (load if load > MIN_FORCE_UNIT else MIN_FORCE_UNIT) if load > 0.0 else 1.0
        if not relative <= SOLUTION_TOLERANCE:
            if retry is not None:
                return self._solve(g_matrix, mu, gamma, force_unit, retry)
            raise InaccurateSolutionError(
                f"{self.solver_name} reported success for the external wrench "
                f"{wrench.tolist()} but its solution violates the constraints by "
                f"{relative:.3g} of the load (tolerance {SOLUTION_TOLERANCE:g}; equilibrium "
                f"residual {equality_residual:.3g}, cone residual {cone_residual:.3g}, "
                f"largest force {float(np.abs(f).max()):.3g} N against a load of {load:.3g} "
                "N): the grasp needs forces too large against its load to be solved to that "
                "accuracy, or the solver's tolerances are too loose (solver_options)",
                external_wrench=wrench.copy(),
                solution_result=SolutionResult.kSolutionFound,
                equality_residual=equality_residual,
                cone_residual=cone_residual,
            )
        pyramid = self._is_pyramid
        return ForceSolution(
            [f[s] for s in self._slices],  # views of x, a fresh array per solve
            f[self._normal_index],
            result.get_optimal_cost() * self._cost_factor,
            _SOLUTION_FOUND,
            self.solver_name,
            solve_time,
            x,
            x[n:] if pyramid else None,
            equality_residual,
            cone_residual,
            self.cone,
            self.objective,
            self.edges if pyramid else None,
            relative,
        )

    def _recheck_infeasible(self, g_matrix, mu: float, gamma: float) -> ForceSolution:
        """Confirm a quadratic objective's infeasibility claim with the feasibility LP.

        Clarabel can report a feasible QP infeasible when its optimum needs forces far above
        the load (seen in the fuzz at 1e4 to 1e6 x the load, with the force unit at the load;
        at 240 x with the force unit at 1 N). The same
        constraints with the linear objective ``normal_sum`` decide feasibility: infeasible
        there too raises InfeasibleGraspError; a verified solution there is a witness that
        the QP is feasible, and the QP is solved again with the force unit at that
        solution's size; should it still fail, InaccurateSolutionError (never a wrong
        "infeasible").
        """
        checker = self._feasibility_checker
        if checker is None:
            checker = self._feasibility_checker = GraspForceOptimizer(
                self.num_contacts,
                self.models,
                cone=self.cone,
                edges=self.edges,
                objective="normal_sum",
                solver=self.solver_key,
                solver_options=self._solver_options,
            )
        checker._set_wrench(self._wrench)
        witness = checker._solve(g_matrix, mu, gamma)  # raises when infeasible there too
        size = float(np.abs(witness.stacked_forces).max())
        unit = _power_of_two(size) if size > MIN_FORCE_UNIT else MIN_FORCE_UNIT
        try:
            return self._solve(g_matrix, mu, gamma, force_unit=unit)
        except InfeasibleGraspError as exc:
            raise InaccurateSolutionError(
                f"{self.solver_name} reports the {self.objective!r} program infeasible for the "
                f"external wrench {self._wrench.tolist()}, but admissible forces exist (the "
                f"'normal_sum' program found some of up to {size:.3g} N): no verified optimum",
                external_wrench=self._wrench.copy(),
                solution_result=exc.solution_result,
            ) from exc

    def _cone_residual(self, x: np.ndarray, mu: float, gamma: float, f_list=None) -> float:
        """The largest constraint violation of x (0 if feasible).

        The same number as the maximum of :func:`~drake_grasp.mechanics.cones.cone_violation`
        (exact cone) or :func:`~drake_grasp.mechanics.cones.pyramid_violation` (pyramid) over
        the contacts (the tests check this), plus, for the pyramid, ``-min(alpha)`` and
        ``||N T x - F W x||_inf``.
        """
        forces, torsions = self._violations(x, mu, gamma, f_list)
        return forces if forces > torsions else torsions

    def _violations(self, x: np.ndarray, mu: float, gamma: float, f_list=None):
        """(largest violation of a force bound [N], largest violation of a torsion bound
        [N m]) of x, each 0 when none is violated (see :meth:`_cone_residual`). Written with
        Python floats for the handful of components of a grasp (numpy's per-call overhead
        dominates at this size); ``if v > worst: worst = v`` is ``worst = max(worst, v)``
        without the call."""
        fl = x[: self.num_components].tolist() if f_list is None else f_list
        worst = torsion = 0.0
        if not self._is_pyramid:
            # One pass over the contacts: f_n >= 0, the Lorentz cone, the torsion bound.
            hypot = math.hypot
            for i, kind in self._contact_checks:
                f_n = fl[i]
                v = -f_n
                if v > worst:
                    worst = v
                if kind:
                    v = hypot(fl[i + 1], fl[i + 2]) - mu * f_n
                    if v > worst:
                        worst = v
                    if kind == 2:
                        v = abs(fl[i + 3]) - gamma * f_n
                        if v > torsion:
                            torsion = v
            return worst, torsion
        f = x[: self.num_components]
        for i in self._normal_index_list:
            v = -fl[i]
            if v > worst:
                worst = v
        if len(self._fric_n):
            tangent_pairs = np.vstack([f[self._fric_t1], f[self._fric_t2]])
            tangential = (self._facets @ tangent_pairs).max(axis=0)
            bound = mu * self._inradius * f[self._fric_n]
            worst = max(worst, float((tangential - bound).max()))
        for i in self._soft_n_list:
            v = abs(fl[i + 3]) - gamma * fl[i]
            if v > torsion:
                torsion = v
        if self._pyramid is not None:
            alpha = x[self.num_components :]
            worst = max(worst, -float(alpha.min()))
            gap = self._n_matrix @ f - self._f_matrix @ alpha
            worst = max(worst, float(np.abs(gap).max()))
        return worst, torsion


def _abs_mul(a: float, b: float) -> float:
    return abs(a) * b


def _power_of_two(value: float) -> float:
    """The power of two 2^e with value <= 2^e < 2 value (value > 0, finite)."""
    mantissa, exponent = math.frexp(value)
    return math.ldexp(1.0, exponent - 1) if mantissa == 0.5 else math.ldexp(1.0, exponent)


def _as_coefficient(value, name: str, upper: float) -> float:
    """A finite float in [0, upper] (fast path for Python floats)."""
    if type(value) is float and 0.0 <= value <= upper:
        return value
    return as_bounded_float(value, name, upper)


def optimize_grasp_forces(
    grasp: Grasp,
    external_wrench,
    cone: str = "lorentz",
    edges: int = 32,
    objective: str = "seed",
    solver: str = "clarabel",
    solver_options: Mapping[str, Any] | None = None,
) -> ForceSolution:
    """Optimal contact forces for one grasp (thesis chapter 4): build, then solve once.

    A thin wrapper around :class:`GraspForceOptimizer` (so the two cannot diverge); for many
    grasps build the optimizer once and call its ``solve``. See the module docstring for the
    formulations (4.16, 4.21, 4.25), objectives (4.13-4.15) and the accuracy check.

    Args:
        grasp: the grasp (contacts, friction, torsional friction, centre of mass).
        external_wrench: w_ext = [force; torque] on the object at its centre of mass, in O;
            the contacts must supply ``G f_c = -w_ext``.
        cone: ``"lorentz"`` or ``"pyramid"``.
        edges: pyramid edge count s >= 3.
        objective: ``"seed"``, ``"l2"`` or ``"normal_sum"``.
        solver: a name in :data:`SOLVERS` (default Clarabel).
        solver_options: optional options for that solver.

    Raises:
        GraspInputError: malformed input (names the value).
        InfeasibleGraspError: no admissible contact forces exist (carries the wrench and the
            SolutionResult).
        InaccurateSolutionError: the solver's answer failed the residual check.
    """
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp must be a drake_grasp.Grasp, got {grasp!r}")
    wrench = as_finite_array(external_wrench, "external_wrench", (6,))
    optimizer = GraspForceOptimizer(
        grasp.num_contacts,
        model=grasp.models,
        cone=cone,
        edges=edges,
        objective=objective,
        solver=solver,
        solver_options=solver_options,
    )
    return optimizer.solve(grasp, wrench)
