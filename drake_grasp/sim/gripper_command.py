"""GripperCommand: position control of the fingers' pad offsets (approach, opening, regrasp)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class GripperCommand(LeafSystem):
    """An explicit PD on each finger's pad offset, as finger actuation.

    .. pydrake_system::

        name: GripperCommand
        input_ports:
        - state
        - finger_opening (optional)
        output_ports:
        - actuation

    ``state`` is the gripper model instance's state [q, v] (``num_positions`` each);
    ``actuation`` its actuator values: zero for the palm (its PD lives in the plant) and, for
    finger i, the force along its opening axis u = clip(kp (q_d - q) - kd v, +-max_force) at
    actuator row ``finger_actuators[i]``, with q the finger's joint coordinate (the pad
    offset) at ``finger_positions[i]`` of the instance's q. The targets q_d are a numeric
    parameter; with ``follow_opening`` set, half the ``finger_opening`` input (the residual
    controller's separation of the contact targets) is added to each, so the pads hover q_d
    outside the targets. Force control (squeeze) bypasses this system
    (:class:`~drake_grasp.sim.gripper_driver.GripperDriver`).

    Args:
        kp, kd: PD gains [N/m, N s/m].
        max_force: the finger force limit [N].
        finger_positions: per finger, its index in the instance's q (default (4, 5), the
            parallel jaw's).
        finger_actuators: per finger, its row in ``actuation`` (default the same).
        num_positions, num_actuators: the instance's sizes (default 6, 6).
        open_offset: the initial targets [m] (fingers held open).
        finger_signs: per finger, +1 if its joint coordinate grows as it opens, -1 if it
            shrinks: the pad offset is sign * q and the force along the opening axis is
            applied as sign * u (default all +1).
    """

    def __init__(
        self,
        kp: float,
        kd: float,
        max_force: float,
        finger_positions=(4, 5),
        finger_actuators=(4, 5),
        num_positions: int = 6,
        num_actuators: int = 6,
        open_offset: float = 0.04,
        finger_signs=None,
    ):
        super().__init__()
        self._kp, self._kd, self._max = float(kp), float(kd), float(max_force)
        self._q_index = [int(i) for i in finger_positions]
        self._u_index = [int(i) for i in finger_actuators]
        self._nq, self._nu = int(num_positions), int(num_actuators)
        fingers = len(self._q_index)
        self._sign = [1.0] * fingers if finger_signs is None else [float(v) for v in finger_signs]
        # [q_d per finger, follow_opening]; default: fingers held open.
        self.DeclareNumericParameter(BasicVector([float(open_offset)] * fingers + [0.0]))
        self.state_input = self.DeclareVectorInputPort("state", 2 * self._nq)
        self.finger_opening_input = self.DeclareVectorInputPort("finger_opening", 1)
        self.actuation_output = self.DeclareVectorOutputPort(
            "actuation", self._nu, self.CalcActuation
        )

    def set_targets(self, context, targets, follow_opening: bool = False) -> None:
        """Pad-offset targets q_d [m], one per finger."""
        value = [float(t) for t in targets] + [1.0 if follow_opening else 0.0]
        context.get_mutable_numeric_parameter(0).SetFromVector(value)

    def CalcActuation(self, context, output) -> None:
        *targets, follow = context.get_numeric_parameter(0).get_value().tolist()
        x = self.state_input.Eval(context)
        if follow:
            half = 0.5 * float(self.finger_opening_input.Eval(context)[0])
            targets = [t + half for t in targets]
        u = np.zeros(self._nu)
        for target, i, row, sign in zip(targets, self._q_index, self._u_index, self._sign):
            offset, rate = sign * x[i], sign * x[self._nq + i]
            force = self._kp * (target - offset) - self._kd * rate
            u[row] = sign * min(max(force, -self._max), self._max)
        output.SetFromVector(u)
