"""GripperDriver: sets what the gripper does, phase by phase, on a built scene (not a System).

The per-step paths are Drake's C++ primitives so a trial runs at the plant's speed:

* palm: a ``TrajectorySource`` (``palm_trajectory``: q_d and v_d of a minimum-jerk segment
  between two palm poses, cubic Hermite through 41 exact samples) or, in residual mode, the
  residual controller's ``gripper_pose`` through a ``MatrixGain`` (v_d = 0), selected by the
  ``PortSwitch`` ``palm_switch`` feeding the plant's ``desired_state``;
* fingers: :class:`~drake_grasp.sim.gripper_command.GripperCommand` (position), the
  ``ConstantVectorSource`` ``squeeze`` (constant squeeze f: u = -f) or the force controller's
  ``finger_force`` through a ``MatrixGain`` (u = -f), selected by ``finger_switch`` feeding
  the plant's ``actuation``.

The driver reaches every system by its name in the diagram (the names above), the one way the
scene's parts are found. Every method takes the ROOT (diagram) context: the switches'
selectors and the squeeze live there (so Drake's caches are invalidated correctly); the palm
segment lives in the TrajectorySource.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import GraspInputError

#: Finger modes of :meth:`GripperDriver.set_fingers`.
FINGER_POSITION, FINGER_FORCE, FINGER_FORCE_INPUT = 0, 1, 2
#: Knots per palm segment of the cubic Hermite interpolation of the minimum-jerk blend.
_SEGMENT_KNOTS = 41


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk blend sigma(s) = 10 s^3 - 15 s^4 + 6 s^5 and d sigma/ds, s clipped to [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


class GripperDriver:
    """Palm segments and finger modes of one scene (see the module docstring).

    Args:
        diagram: the scene's Diagram.
        hand: its hand description (finger count, force limit).
        finger_actuators: per finger, its row in the gripper instance's actuation.
        num_actuators: the gripper instance's actuator count.
        palm_actuators: the rows of the carriage's six joints ([x, y, z, yaw, pitch, roll],
            :mod:`~drake_grasp.sim.palm_carriage`) in actuation and desired-state order.
    """

    def __init__(self, diagram, hand, finger_actuators, num_actuators: int, palm_actuators):
        self._diagram = diagram
        self._hand = hand
        self._rows = [int(r) for r in finger_actuators]
        self._signs = hand.signs()
        self._nu = int(num_actuators)
        self._palm = [int(r) for r in palm_actuators]
        self._segment = (np.zeros(6), np.zeros(6), 0.0, 1.0)

    def _system(self, name: str):
        return self._diagram.GetSubsystemByName(name)

    def has(self, name: str) -> bool:
        return self._diagram.HasSubsystemNamed(name)

    def _ctx(self, root, name: str):
        return self._system(name).GetMyMutableContextFromRoot(root)

    def _select(self, root, switch: str, port: str) -> None:
        system = self._system(switch)
        system.get_port_selector_input_port().FixValue(
            self._ctx(root, switch), system.GetInputPort(port).get_index()
        )

    def hold(self, root, palm=(0.0,) * 6, opening=None) -> None:
        """Hold the palm at ``palm`` and every pad at offset ``opening`` (default the full
        travel): call this (or the setters below) on a fresh context before simulating, since
        the switches' selectors are unset until then."""
        opening = self._hand.finger_travel if opening is None else opening
        self.set_palm_segment(root, palm, palm, 0.0, 1.0)
        self.set_fingers(root, FINGER_POSITION, (opening,) * self._hand.num_fingers)

    def set_palm_segment(self, root, start, end, t0: float, t1: float) -> None:
        """Palm follows sigma((t - t0) / (t1 - t0)) from ``start`` to ``end`` (carriage
        coordinates [x, y, z, yaw, pitch, roll]; a 4-vector [x, y, z, yaw] leaves pitch and
        roll at 0), sigma the minimum-jerk blend, then holds ``end``."""
        from pydrake.trajectories import PiecewisePolynomial

        start, end = _palm6(start), _palm6(end)
        t1 = max(float(t1), float(t0) + 1e-6)
        times = np.linspace(t0, t1, _SEGMENT_KNOTS)
        blend = np.array([min_jerk((t - t0) / (t1 - t0)) for t in times])
        q = np.zeros((self._nu, len(times)))
        v = np.zeros((self._nu, len(times)))
        q[self._palm] = start[:, None] + (end - start)[:, None] * blend[:, 0]
        v[self._palm] = (end - start)[:, None] * blend[:, 1] / (t1 - t0)
        trajectory = PiecewisePolynomial.CubicHermite(times, q, v)
        self._system("palm_trajectory").UpdateTrajectory(trajectory)
        self._segment = (start, end, float(t0), t1)
        self._select(root, "palm_switch", "scripted")

    def set_palm_samples(self, root, times, q, v) -> None:
        """Palm follows the cubic Hermite curve through carriage coordinates ``q`` (6 x T) with
        velocities ``v`` at ``times`` (T), then holds the last sample."""
        from pydrake.trajectories import PiecewisePolynomial

        times = np.asarray(times, dtype=float)
        q_all = np.zeros((self._nu, len(times)))
        v_all = np.zeros((self._nu, len(times)))
        q_all[self._palm], v_all[self._palm] = np.asarray(q, float), np.asarray(v, float)
        self._system("palm_trajectory").UpdateTrajectory(
            PiecewisePolynomial.CubicHermite(times, q_all, v_all)
        )
        end = np.asarray(q, dtype=float)[:, -1]
        self._segment = (end, end, float(times[0]), float(times[-1]))
        self._select(root, "palm_switch", "scripted")

    def set_palm_residual(self, root) -> None:
        """Palm follows the residual controller's ``gripper_pose``."""
        if not self.has("residual_grasp_controller"):
            raise GraspInputError("the scene has no residual controller")
        self._select(root, "palm_switch", "residual")

    def palm_residual_active(self, root) -> bool:
        if not self.has("residual_grasp_controller"):
            return False
        switch = self._system("palm_switch")
        selector = switch.get_port_selector_input_port().Eval(self._ctx(root, "palm_switch"))
        return int(selector) == int(switch.GetInputPort("residual").get_index())

    def palm_reference(self, root) -> np.ndarray:
        """The palm's current desired carriage coordinates [x, y, z, yaw, pitch, roll]."""
        if self.palm_residual_active(root):
            residual = self._system("residual_grasp_controller")
            port = residual.GetOutputPort("gripper_pose")
            return _palm6(port.Eval(residual.GetMyContextFromRoot(root)))
        start, end, t0, t1 = self._segment
        sigma, _ = min_jerk((root.get_time() - t0) / (t1 - t0))
        return start + sigma * (end - start)

    def set_fingers(self, root, mode: int, values=(), follow_opening: bool = False):
        """FINGER_POSITION: pad offsets ``values`` [m] (plus half the residual controller's
        opening with ``follow_opening``); FINGER_FORCE: squeeze ``values`` [N] per finger
        (GraspInputError above the hand's force limit: never clipped silently);
        FINGER_FORCE_INPUT: the force controller's ``finger_force``."""
        if mode == FINGER_POSITION:
            command = self._system("gripper_command")
            command.set_targets(self._ctx(root, "gripper_command"), values, follow_opening)
            self._select(root, "finger_switch", "position")
        elif mode == FINGER_FORCE:
            if len(values) != len(self._rows):
                raise GraspInputError(f"expected {len(self._rows)} squeeze forces, got {values}")
            u = np.zeros(self._nu)
            for row, force, sign in zip(self._rows, values, self._signs):
                u[row] = -sign * self._hand.check_squeeze(force)
            source = self._system("squeeze")
            source.get_mutable_source_value(self._ctx(root, "squeeze")).SetFromVector(u)
            self._select(root, "finger_switch", "force")
        elif mode == FINGER_FORCE_INPUT:
            if not self.has("grasp_force_controller"):
                raise GraspInputError("the scene has no force controller")
            self._select(root, "finger_switch", "controller")
        else:
            raise GraspInputError(f"unknown finger mode {mode!r}")

    def observe(self, root) -> None:
        """Called at every log step (a driver that watches its commands records them)."""

    def commanded_forces(self, root) -> np.ndarray:
        """The squeeze per finger [N] the plant receives now (-u of the finger actuators)."""
        switch = self._system("finger_switch")
        u = switch.get_output_port(0).Eval(switch.GetMyContextFromRoot(root))
        return -np.array([s * u[row] for row, s in zip(self._rows, self._signs)], dtype=float)


def _palm6(pose) -> np.ndarray:
    """Carriage coordinates from [x, y, z, yaw] (pitch = roll = 0) or the six of them."""
    pose = np.asarray(pose, dtype=float).reshape(-1)
    return pose if len(pose) == 6 else np.concatenate([pose, np.zeros(6 - len(pose))])


@dataclass
class DriverParts:
    """What a hand's ``add_driver`` leaves in a scene: the rows of its fingers in the hand
    instance's q and actuation (empty for a hand without prismatic fingers) and ``make``, the
    driver of the built diagram."""

    finger_positions: list
    finger_actuators: list
    make: object

    def driver(self, diagram):
        return self.make(diagram)


def add_prismatic_driver(parts, hand) -> DriverParts:
    """The finger side of a prismatic hand's scene (module docstring): ``gripper_command``,
    ``squeeze`` and, with their factories, the force controller and the residual controller,
    switched by ``finger_switch`` into the hand instance's actuation."""
    from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, PortSwitch

    from drake_grasp.sim.gripper_command import GripperCommand
    from drake_grasp.sim.plant_rows import actuator_row, position_row

    builder, plant, gripper, config = parts.builder, parts.plant, parts.gripper, parts.config
    nu, palm_actuators = parts.num_actuators, parts.palm_actuators
    finger_positions = [position_row(parts.position_names, j) for j in hand.finger_joints]
    finger_actuators = [actuator_row(plant, gripper, joint) for joint in hand.finger_joints]
    signs = hand.signs()
    command = builder.AddNamedSystem(
        "gripper_command",
        GripperCommand(
            config.finger_kp,
            config.finger_kd,
            hand.max_force,
            finger_positions,
            finger_actuators,
            len(parts.position_names),
            nu,
            hand.finger_travel,
            signs,
        ),
    )
    builder.Connect(plant.get_state_output_port(gripper), command.state_input)
    finger_switch = builder.AddNamedSystem("finger_switch", PortSwitch(nu))
    builder.Connect(command.actuation_output, finger_switch.DeclareInputPort("position"))
    squeeze = builder.AddNamedSystem("squeeze", ConstantVectorSource(np.zeros(nu)))
    builder.Connect(squeeze.get_output_port(), finger_switch.DeclareInputPort("force"))
    builder.Connect(finger_switch.get_output_port(0), plant.get_actuation_input_port(gripper))
    object_pose = parts.sensor.GetOutputPort("object_pose")

    if parts.force_controller_factory is not None:
        force_controller = builder.AddNamedSystem(
            "grasp_force_controller", parts.force_controller_factory()
        )
        builder.Connect(
            parts.sensor.GetOutputPort("finger_contacts"),
            force_controller.GetInputPort("finger_contacts"),
        )
        builder.Connect(object_pose, force_controller.GetInputPort("object_pose"))
        gain = np.zeros((nu, hand.num_fingers))  # u = -f on the finger actuators
        for finger, row in enumerate(finger_actuators):
            gain[row, finger] = -signs[finger]
        force_gain = builder.AddNamedSystem("finger_force_gain", MatrixGain(gain))
        builder.Connect(force_controller.GetOutputPort("finger_force"), force_gain.get_input_port())
        builder.Connect(force_gain.get_output_port(), finger_switch.DeclareInputPort("controller"))

    if parts.residual_controller_factory is not None:
        residual = builder.AddNamedSystem(
            "residual_grasp_controller", parts.residual_controller_factory()
        )
        builder.Connect(object_pose, residual.GetInputPort("object_pose"))
        # desired state (actuator order) = palm [x, y, z, yaw], the rest (ignored) and v = 0.
        selector = np.zeros((2 * nu, 4))
        for k, row in enumerate(palm_actuators[:4]):
            selector[row, k] = 1.0
        pose_gain = builder.AddNamedSystem("gripper_pose_gain", MatrixGain(selector))
        builder.Connect(residual.GetOutputPort("gripper_pose"), pose_gain.get_input_port())
        builder.Connect(pose_gain.get_output_port(), parts.palm_switch.DeclareInputPort("residual"))
        builder.Connect(residual.GetOutputPort("finger_opening"), command.finger_opening_input)

    def make(diagram):
        return GripperDriver(diagram, hand, finger_actuators, nu, palm_actuators)

    return DriverParts(finger_positions, finger_actuators, make)
