"""GraspForceController: the force optimisation of thesis chapter 4 (4.14-4.25) in the loop.

Re-solves the minimal contact forces for the measured contacts at a fixed rate and commands
the minimal normal force per finger times ``1 + margin``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_grasp._validation import as_finite_array, as_nonnegative_float
from drake_grasp.errors import GraspInputError, InaccurateSolutionError, InfeasibleGraspError
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.mechanics.wrenches import GRAVITY, gravity_wrench
from drake_grasp.sim.contact_sensor import FingerContact


class GraspForceController(LeafSystem):
    """Minimal finger normal forces for the measured grasp, times ``1 + margin``.

    .. pydrake_system::

        name: GraspForceController
        input_ports:
        - finger_contacts
        - object_pose
        - external_wrench (optional)
        output_ports:
        - finger_force
        - optimal_force
        - solve_ok

    Every ``period`` seconds (a periodic discrete update, the first at t = ``period``) the
    measured contacts (``finger_contacts``, the abstract ``list[FingerContact]`` of
    :class:`~drake_grasp.sim.contact_sensor.FingerContactSensor`) give the grasp
    (:meth:`grasp`, hence the grasp matrix G of 2.14, 2.22) of their positions and outward
    normals, and the external wrench on the object at its centre of mass,
    in O, is

        w_ext = [m R_OW g_W ; 0] + w_extra,    g_W = (0, 0, -gravity),

    with R_OW from ``object_pose`` (abstract RigidTransform X_WO) and ``w_extra`` the optional
    ``external_wrench`` input (6, [force; torque] in O at the centre of mass; zero when not
    connected). A :class:`~drake_grasp.force.optimizer.GraspForceOptimizer`, built once in
    the constructor (not one program per update), solves the force optimisation 4.25
    (soft fingers, exact Lorentz cones by default) for ``G f = -w_ext``; the command is

        finger_force_i = clip((1 + margin) f*_n,i, min_force, max_force),

    the safety factor of the thesis' discussion (ch. 6: the optimum lies on the cone
    boundary, so a real hand needs a margin). ``optimal_force`` is f*_n itself and
    ``solve_ok`` is [1] after a successful solve, [0] otherwise.

    The command is discrete state: if a finger is not in contact, or the optimiser raises
    :class:`~drake_grasp.errors.InfeasibleGraspError` (or the measured contacts are
    degenerate), the LAST GOOD command is held and ``solve_ok`` drops to 0. Before the first
    successful solve the command is ``initial_force``.

    Args:
        num_fingers: the number of fingers (contacts) n_c.
        object_mass: m [kg].
        friction: mu of the contacts.
        torsional_friction: gamma [m] of the soft-finger model (4.22); with gamma = 0 and
            ``model=None`` the point-with-friction model is used.
        margin: the relative safety margin (0.08 commands 1.08 f*).
        period: the update period [s].
        gravity: |g| [m/s^2], along -z of W.
        cone, edges, objective, solver: passed to ``GraspForceOptimizer`` (exact cone
            "lorentz" or linearised "pyramid" with ``edges`` edges; objective "l2" by
            default: 0.5 x^T x is strictly convex so the optimum is unique, and for a
            two-finger antipodal grasp its normal forces are the minimal m g / (2 mu);
            "seed" is the thesis' 0.5 x^T x + 1^T x of 4.14-4.15, "normal_sum" sum f_n).
        min_force, max_force: the command's bounds [N].
        initial_force: the command before the first solve, a scalar or one per finger;
            default the bound m g (1 + margin) / (n_c mu) of n_c fingers carrying the
            weight by friction alone (exact for a horizontal antipodal grasp), clipped.
        center_of_mass: p_O,com, where gravity acts and torques are taken (default origin).
        model: the contact model (default soft finger if gamma > 0, else point with friction).
    """

    def __init__(
        self,
        num_fingers: int,
        object_mass: float,
        friction: float,
        torsional_friction: float = 0.0,
        margin: float = 0.08,
        period: float = 0.01,
        gravity: float = GRAVITY,
        cone: str = "lorentz",
        edges: int = 32,
        min_force: float = 0.0,
        max_force: float = 200.0,
        initial_force=None,
        objective: str = "l2",
        solver: str = "clarabel",
        center_of_mass=(0.0, 0.0, 0.0),
        model: ContactModel | None = None,
    ):
        LeafSystem.__init__(self)
        from drake_grasp.force.optimizer import GraspForceOptimizer

        # Failures that hold the last good command: no admissible forces, degenerate
        # readings, and a solver answer that fails the optimiser's residual check.
        self._solve_failures = (InfeasibleGraspError, GraspInputError, InaccurateSolutionError)

        if isinstance(num_fingers, bool) or not isinstance(num_fingers, (int, np.integer)):
            raise GraspInputError(f"num_fingers must be an integer, got {num_fingers!r}")
        if num_fingers < 1:
            raise GraspInputError(f"num_fingers must be >= 1, got {num_fingers!r}")
        self.num_fingers = n = int(num_fingers)
        self._mass = as_nonnegative_float(object_mass, "object_mass")
        self._friction = as_nonnegative_float(friction, "friction")
        self._torsional_friction = as_nonnegative_float(torsional_friction, "torsional_friction")
        self._margin = as_nonnegative_float(margin, "margin")
        self._gravity = as_nonnegative_float(gravity, "gravity")
        period = as_nonnegative_float(period, "period")
        if period <= 0.0:
            raise GraspInputError(f"period must be > 0, got {period!r}")
        self.period = period
        self._min_force = as_nonnegative_float(min_force, "min_force")
        self._max_force = as_nonnegative_float(max_force, "max_force")
        if self._max_force < self._min_force:
            raise GraspInputError(
                f"max_force must be >= min_force, got {max_force!r} < {min_force!r}"
            )
        self._center_of_mass = as_finite_array(center_of_mass, "center_of_mass", (3,))
        if model is None:
            model = (
                ContactModel.SOFT_FINGER
                if self._torsional_friction > 0.0
                else ContactModel.POINT_WITH_FRICTION
            )
        self._model = Contact(np.zeros(3), (1.0, 0.0, 0.0), model).model  # validates
        self._optimizer = GraspForceOptimizer(
            num_contacts=n,
            model=self._model,
            cone=cone,
            edges=edges,
            objective=objective,
            solver=solver,
        )
        if initial_force is None:
            weight = self._mass * self._gravity
            bound = weight / (n * self._friction) if self._friction > 0 else self._max_force
            initial = np.full(n, bound * (1.0 + self._margin))
        else:
            initial = as_finite_array(initial_force, "initial_force")
            if initial.ndim > 1 or initial.size not in (1, n):
                raise GraspInputError(
                    f"initial_force must be a scalar or {n} values, got {initial_force!r}"
                )
            initial = np.broadcast_to(initial.reshape(-1), (n,)).astype(float)
        initial = np.clip(initial, self._min_force, self._max_force)
        self.initial_force = initial
        self.num_solves = 0  # diagnostics, counted over the life of the system
        self.num_failures = 0

        self._contacts_port = self.DeclareAbstractInputPort(
            "finger_contacts", AbstractValue.Make([FingerContact.none()] * n)
        )
        self._pose_port = self.DeclareAbstractInputPort(
            "object_pose", AbstractValue.Make(RigidTransform())
        )
        self._wrench_port = self.DeclareVectorInputPort("external_wrench", 6)
        self._command_index = self.DeclareDiscreteState(initial)
        self._optimal_index = self.DeclareDiscreteState(np.full(n, np.nan))
        self._ok_index = self.DeclareDiscreteState(np.zeros(1))
        self.DeclarePeriodicDiscreteUpdateEvent(period, period, self.UpdateForceCommand)
        self._command_port = self.DeclareStateOutputPort("finger_force", self._command_index)
        self._optimal_port = self.DeclareStateOutputPort("optimal_force", self._optimal_index)
        self._ok_port = self.DeclareStateOutputPort("solve_ok", self._ok_index)

    def get_finger_contacts_input_port(self):
        return self._contacts_port

    def get_object_pose_input_port(self):
        return self._pose_port

    def get_external_wrench_input_port(self):
        return self._wrench_port

    def get_finger_force_output_port(self):
        return self._command_port

    def get_optimal_force_output_port(self):
        return self._optimal_port

    def get_solve_ok_output_port(self):
        return self._ok_port

    def external_wrench(self, X_WO: RigidTransform, extra=None) -> np.ndarray:
        """w_ext = [m R_OW g_W; 0] (+ ``extra``), the wrench on the object at its centre of
        mass, in O (the right-hand side of 4.25 is -w_ext)."""
        wrench = gravity_wrench(self._mass, X_WO.rotation().matrix(), self._gravity)
        if extra is not None:
            wrench += as_finite_array(extra, "external_wrench", (6,))
        return wrench

    def _check_readings(self, contacts: Sequence[FingerContact]) -> None:
        if len(contacts) != self.num_fingers:
            raise GraspInputError(
                f"expected {self.num_fingers} finger contacts, got {len(contacts)}"
            )
        missing = [i for i, c in enumerate(contacts) if not c.in_contact]
        if missing:
            raise GraspInputError(f"fingers {missing} are not in contact")

    def grasp(self, contacts: Sequence[FingerContact]) -> Grasp:
        """The :class:`~drake_grasp.mechanics.grasp.Grasp` of these readings (all fingers in
        contact)."""
        self._check_readings(contacts)
        return Grasp(
            [c.to_contact(self._model) for c in contacts],
            self._friction,
            self._torsional_friction,
            self._center_of_mass,
        )

    def solve(self, contacts: Sequence[FingerContact], X_WO: RigidTransform, extra=None):
        """One solve of 4.25 for these readings: the ForceSolution (raises
        InfeasibleGraspError when no admissible forces exist, GraspInputError for readings
        that are not all in contact or are degenerate)."""
        return self._optimizer.solve(self.grasp(contacts), self.external_wrench(X_WO, extra))

    def UpdateForceCommand(self, context, discrete_state):
        contacts = self._contacts_port.Eval(context)
        X_WO = self._pose_port.Eval(context)
        extra = self._wrench_port.Eval(context) if self._wrench_port.HasValue(context) else None
        self.num_solves += 1
        try:
            solution = self.solve(contacts, X_WO, extra)
        except self._solve_failures:
            self.num_failures += 1
            discrete_state.get_mutable_vector(self._ok_index).SetFromVector([0.0])
            return
        optimal = np.asarray(solution.normal_forces, dtype=float)
        command = np.clip((1.0 + self._margin) * optimal, self._min_force, self._max_force)
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)
        discrete_state.get_mutable_vector(self._optimal_index).SetFromVector(optimal)
        discrete_state.get_mutable_vector(self._ok_index).SetFromVector([1.0])
