"""ResidualGraspController: Platt's residual position controllers (thesis ch. 3) through a
parallel jaw.

One step of the position controllers (Algorithms 1-2, the switching controller 3.4) per period
on the object's shape model; the two contact targets become a parallel-jaw palm pose and
opening (:func:`gripper_command_from_targets`).

Frames (monogram notation): W world, O object, P palm; ``X_WO`` the object's pose in W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from drake_grasp._validation import as_finite_array, as_nonnegative_float
from drake_grasp.errors import GraspInputError
from drake_grasp.position.state import PHASE_NAMES


@dataclass(frozen=True)
class ParallelJawGeometry:
    """Where a parallel-jaw hand's fingertips are relative to its palm frame P.

    Attributes:
        p_PF: the midpoint F between the two fingertip contact points, in P [m]. The
            default (0, 0, -0.1) is a Franka-hand-like 10 cm from palm to pad centres; the
            scene must pass its gripper model's value.
        reference_yaw: the yaw [rad] near which the palm yaw is chosen among its 2 pi
            equivalents (continuity for a revolute yaw joint), and the yaw used when the
            two targets are vertically aligned.

    The closing axis is P's y axis (:attr:`closing_axis`): finger 1 (at +y of P) goes to the
    first target, finger 2 (at -y) to the second.
    """

    p_PF: tuple[float, float, float] = (0.0, 0.0, -0.1)
    reference_yaw: float = 0.0

    def __post_init__(self):
        p = as_finite_array(self.p_PF, "p_PF", (3,))
        object.__setattr__(self, "p_PF", tuple(float(v) for v in p))
        object.__setattr__(
            self, "reference_yaw", float(as_finite_array(self.reference_yaw, "reference_yaw", ()))
        )

    @property
    def closing_axis(self) -> np.ndarray:
        """The fingers close along P's y axis."""
        return np.array([0.0, 1.0, 0.0])


def _as_transform(X, name: str) -> RigidTransform:
    if isinstance(X, RigidTransform):
        return X
    matrix = as_finite_array(X, name, (4, 4))
    try:
        return RigidTransform(matrix)
    except Exception as exc:  # pydrake raises RuntimeError for a non-rigid matrix
        raise GraspInputError(f"{name} is not a rigid transform: {X!r}") from exc


def gripper_command_from_targets(
    X_WO, targets_O, geometry: ParallelJawGeometry | None = None
) -> tuple[np.ndarray, float]:
    """The palm pose [x, y, z, yaw] in W and the opening that put the fingertips on the two
    contact targets.

    With T1, T2 the targets in W (``X_WO`` applied to ``targets_O``) and d = T1 - T2:

        yaw     = atan2(d_y, d_x) - pi/2       (so P_y = R_z(yaw) e_y is along d's
                                                horizontal part; wrapped to within pi of
                                                ``geometry.reference_yaw``)
        p_WP    = (T1 + T2) / 2 - R_z(yaw) p_PF
        opening = |d|

    The palm has no roll or pitch: targets that are not at the same height are reached in
    yaw only (the fingertips close along the horizontal projection of d, centred on the
    midpoint), and vertically aligned targets keep ``reference_yaw``.

    Args:
        X_WO: the object's pose (RigidTransform or 4x4 matrix).
        targets_O: (2, 3) contact targets in O.
        geometry: the hand's :class:`ParallelJawGeometry` (default one if None).

    Returns:
        (pose, opening): pose = array [x, y, z, yaw] [m, rad], opening [m].
    """
    geometry = ParallelJawGeometry() if geometry is None else geometry
    if not isinstance(geometry, ParallelJawGeometry):
        raise GraspInputError(f"geometry must be a ParallelJawGeometry, got {geometry!r}")
    X = _as_transform(X_WO, "X_WO")
    targets = as_finite_array(targets_O, "targets_O", (2, 3))
    T1, T2 = (X.multiply(t) for t in targets)
    d = T1 - T2
    horizontal = math.hypot(d[0], d[1])
    if horizontal < 1e-9:
        yaw = geometry.reference_yaw
    else:
        yaw = math.atan2(d[1], d[0]) - 0.5 * math.pi
        yaw += 2.0 * math.pi * round((geometry.reference_yaw - yaw) / (2.0 * math.pi))
    R_WP = RotationMatrix.MakeZRotation(yaw).matrix()
    p_WP = 0.5 * (T1 + T2) - R_WP @ np.asarray(geometry.p_PF)
    return np.array([*p_WP, yaw]), float(np.linalg.norm(d))


class ResidualGraspController(LeafSystem):
    """Platt's residual grasp controllers (thesis ch. 3) acting through a parallel jaw.

    .. pydrake_system::

        name: ResidualGraspController
        input_ports:
        - object_pose
        output_ports:
        - contact_targets
        - gripper_pose
        - finger_opening
        - converged
        - residuals

    Discrete state: the two contact targets x = (p_1, p_2) on the object's shape model, in
    O (group ``contact_targets``, 6 numbers, projected onto the shape at construction) and
    ``[step_size, converged, force_residual, moment_residual, updates, phase]``. Every
    ``period`` seconds (first at t = ``period``) the update performs ONE step of a
    :class:`~drake_grasp.position.controller.ContactPositionController` (the descent of
    the unit frictionless force residual 3.1-3.2 and moment residual 3.3-3.4 of
    Algorithms 1-2, combined by the switching rule 3.32-3.33 by default), i.e. roughly
    ``p_i <- project(p_i - lambda grad_i eps)`` on the shape, and stores the new targets, the
    controller's next step size, residuals and phase; once converged it holds.

    The outputs follow the object: ``gripper_pose`` = [x, y, z, yaw] of the palm in W and
    ``finger_opening`` = [|T1 - T2|] from :func:`gripper_command_from_targets` with X_WO
    from ``object_pose`` (abstract RigidTransform), so the palm's pose controller moves
    the fingertips onto the current targets while the object moves. ``converged`` is
    [0] or [1]; ``residuals`` = [eps_f, eps_tau] after the last step (the moment residual
    unscaled, m^2; NaN before the first step). The targets evolve on the shape MODEL
    (thesis 3.5: perfect knowledge of the geometry, no touch sensing): the measured
    contacts are not an input. This keeps the controller deterministic and lets the hand
    lag behind the targets without corrupting them; a touch-based variant (Platt's
    original) would restart from the sensor's positions every step.

    Args:
        shape: the object's shape model (e.g. ``Box``), in O.
        initial_targets: (2, 3) initial contact targets in O.
        period: the update period [s].
        controller, parametrization: passed to ``ContactPositionController``.
        geometry: the hand's :class:`ParallelJawGeometry`.
        **controller_options: further keyword arguments of ``ContactPositionController``
            (``tol``, ``beta``, ...).
    """

    _STEP, _CONVERGED, _FORCE, _MOMENT, _UPDATES, _PHASE = range(6)

    def __init__(
        self,
        shape,
        initial_targets,
        period: float = 0.01,
        controller: str = "switching",
        parametrization: str = "pole_free",
        geometry: ParallelJawGeometry | None = None,
        **controller_options,
    ):
        LeafSystem.__init__(self)
        from drake_grasp.position.controller import ContactPositionController

        geometry = ParallelJawGeometry() if geometry is None else geometry
        if not isinstance(geometry, ParallelJawGeometry):
            raise GraspInputError(f"geometry must be a ParallelJawGeometry, got {geometry!r}")
        self.geometry = geometry
        period = as_nonnegative_float(period, "period")
        if period <= 0.0:
            raise GraspInputError(f"period must be > 0, got {period!r}")
        self.period = period
        try:
            self._controller = ContactPositionController(
                shape, controller=controller, parametrization=parametrization, **controller_options
            )
        except TypeError as exc:  # an unknown keyword option
            raise GraspInputError(
                f"bad ContactPositionController options {sorted(controller_options)}: {exc}"
            ) from exc
        targets = self._initial_targets(initial_targets, "initial_targets")
        self._targets_index = self.DeclareDiscreteState(targets.reshape(-1))
        self._info_index = self.DeclareDiscreteState(self._initial_info(targets))
        self.DeclarePeriodicDiscreteUpdateEvent(period, period, self.UpdateTargets)

        self._pose_port = self.DeclareAbstractInputPort(
            "object_pose", AbstractValue.Make(RigidTransform())
        )
        self._targets_port = self.DeclareStateOutputPort("contact_targets", self._targets_index)
        self._gripper_pose_port = self.DeclareVectorOutputPort(
            "gripper_pose", 4, self.CalcGripperPose
        )
        self._opening_port = self.DeclareVectorOutputPort(
            "finger_opening", 1, self.CalcFingerOpening
        )
        self._converged_port = self.DeclareVectorOutputPort("converged", 1, self.CalcConverged)
        self._residuals_port = self.DeclareVectorOutputPort("residuals", 2, self.CalcResiduals)

    @property
    def controller(self):
        """The ContactPositionController stepped by the updates."""
        return self._controller

    def _initial_targets(self, targets, name: str) -> np.ndarray:
        targets = as_finite_array(targets, name, (2, 3))
        return np.asarray(self._controller.project(targets), dtype=float).reshape(2, 3)

    def _initial_info(self, targets: np.ndarray) -> np.ndarray:
        step_size = float(self._controller.initial_step_size(targets))
        return np.array([step_size, 0.0, np.nan, np.nan, 0.0, -1.0])

    def get_object_pose_input_port(self):
        return self._pose_port

    def get_contact_targets_output_port(self):
        return self._targets_port

    def get_gripper_pose_output_port(self):
        return self._gripper_pose_port

    def get_finger_opening_output_port(self):
        return self._opening_port

    def get_converged_output_port(self):
        return self._converged_port

    def get_residuals_output_port(self):
        return self._residuals_port

    def targets(self, context) -> np.ndarray:
        """The current contact targets (2, 3) in O."""
        return context.get_discrete_state(self._targets_index).CopyToVector().reshape(2, 3)

    def num_updates(self, context) -> int:
        """How many controller steps have been taken."""
        return int(context.get_discrete_state(self._info_index).GetAtIndex(self._UPDATES))

    def phase(self, context) -> str | None:
        """The phase of the last step (``"force"``, ``"moment"``, ...; None before any)."""
        code = int(context.get_discrete_state(self._info_index).GetAtIndex(self._PHASE))
        return PHASE_NAMES[code] if 0 <= code < len(PHASE_NAMES) else None

    def SetTargets(self, context, targets) -> None:
        """Restart the controller from ``targets`` (2, 3) in O (projected onto the shape;
        step size, residuals and convergence re-initialised)."""
        targets = self._initial_targets(targets, "targets")
        context.SetDiscreteState(self._targets_index, targets.reshape(-1))
        context.SetDiscreteState(self._info_index, self._initial_info(targets))

    def UpdateTargets(self, context, discrete_state):
        info = context.get_discrete_state(self._info_index).CopyToVector()
        if info[self._CONVERGED] > 0.5:
            return
        step = self._controller.step(self.targets(context), float(info[self._STEP]))
        next_step = float(step.next_step_size)
        if not next_step > 0.0:  # no acceptable step: restart the line search next time
            next_step = float(self._controller.initial_step_size())
        info[self._STEP] = next_step
        info[self._CONVERGED] = 1.0 if step.converged else 0.0
        info[self._FORCE] = step.force_residual
        info[self._MOMENT] = step.moment_residual
        info[self._UPDATES] += 1
        info[self._PHASE] = PHASE_NAMES.index(step.phase) if step.phase in PHASE_NAMES else -1
        positions = np.asarray(step.positions, dtype=float).reshape(-1)
        discrete_state.get_mutable_vector(self._targets_index).SetFromVector(positions)
        discrete_state.get_mutable_vector(self._info_index).SetFromVector(info)

    def _command(self, context):
        X_WO = self._pose_port.Eval(context)
        return gripper_command_from_targets(X_WO, self.targets(context), self.geometry)

    def CalcGripperPose(self, context, output):
        output.SetFromVector(self._command(context)[0])

    def CalcFingerOpening(self, context, output):
        output.SetFromVector([self._command(context)[1]])

    def CalcConverged(self, context, output):
        info = context.get_discrete_state(self._info_index).CopyToVector()
        output.SetFromVector([info[self._CONVERGED]])

    def CalcResiduals(self, context, output):
        info = context.get_discrete_state(self._info_index).CopyToVector()
        output.SetFromVector(info[[self._FORCE, self._MOMENT]])
