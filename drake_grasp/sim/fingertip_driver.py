"""The command side of a fingertip hand's scene (the Allegro) and the driver that sets it.

:func:`add_fingertip_driver` adds, to a scene being built
(:class:`~drake_grasp.sim.scene.SceneParts`)::

    posture_trajectory (TrajectorySource, q_d) ──┐
    force_trajectory (TrajectorySource, f_W) ───┤ fingertip_torque_controller ─▶ plant hand
    plant state ────────────────────────────────┘                                actuation

beside the palm's ``palm_trajectory`` that every scene has; :class:`FingertipDriver` is the
scene's driver: the palm segments of :class:`~drake_grasp.sim.gripper_driver.GripperDriver`
plus the posture and force trajectories and the contact points of the torque controller
(:mod:`drake_grasp.sim.fingertip_torque_controller`). Every system is found by its name.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_grasp.errors import GraspInputError
from drake_grasp.sim.gripper_driver import DriverParts, GripperDriver
from drake_grasp.sim.palm_carriage import PALM_JOINTS

CONTROLLER = "fingertip_torque_controller"


def add_fingertip_driver(parts, hand) -> DriverParts:
    """Add the torque controller and its two sources (module docstring) for the contact
    fingers ``hand.grasp_fingers``."""
    from drake_grasp.sim.fingertip_torque_controller import FingertipTorqueController

    builder, plant, gripper = parts.builder, parts.plant, parts.gripper
    fingers = hand.contact_fingers
    controller = builder.AddNamedSystem(
        CONTROLLER, FingertipTorqueController(plant, hand, fingers, gripper)
    )
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("state"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port(gripper))
    n_joints = len(hand.joint_names)
    posture = builder.AddNamedSystem(
        "posture_trajectory", TrajectorySource(PiecewisePolynomial(np.zeros((n_joints, 1))))
    )
    builder.Connect(posture.get_output_port(), controller.GetInputPort("posture"))
    forces = builder.AddNamedSystem(
        "force_trajectory", TrajectorySource(PiecewisePolynomial(np.zeros((3 * len(fingers), 1))))
    )
    builder.Connect(forces.get_output_port(), controller.GetInputPort("fingertip_forces"))
    hand_q = [plant.GetJointByName(n, gripper).position_start() for n in hand.joint_names]
    palm_q = [plant.GetJointByName(n, gripper).position_start() for n in PALM_JOINTS]

    def make(diagram):
        return FingertipDriver(
            diagram, hand, parts.num_actuators, parts.palm_actuators, hand_q, palm_q
        )

    return DriverParts([], [], make)


class FingertipDriver(GripperDriver):
    """Palm segments (as every hand's) and the fingertip hand's posture, forces and contact
    points. ``hand_q`` / ``palm_q``: the rows of the hand's joints (``hand.joint_names``
    order) and of the carriage's six joints in the plant's q."""

    def __init__(self, diagram, hand, num_actuators: int, palm_actuators, hand_q, palm_q):
        super().__init__(diagram, hand, [], num_actuators, palm_actuators)
        self.fingers = hand.contact_fingers
        self.hand_q = np.asarray(hand_q, dtype=int)
        self.palm_q = np.asarray(palm_q, dtype=int)
        #: Per finger, the unit direction (in W) along which its normal force is counted.
        self._push_W = np.zeros((len(self.fingers), 3))
        #: Per hand joint, whether its torque was clipped at a log step since the closing set
        #: this array (None: not watched).
        self.binding = None

    @property
    def controller(self):
        return self._system(CONTROLLER)

    def hold(self, root, palm=(0.0,) * 6, opening=None) -> None:
        """Hold the palm at ``palm`` (the fingers follow their posture and force sources)."""
        del opening
        self.set_palm_segment(root, palm, palm, 0.0, 1.0)

    def set_fingers(self, root, mode: int, values=(), follow_opening: bool = False):
        raise GraspInputError(
            f"the {self._hand.name} hand's fingers follow a posture and fingertip forces, "
            "not prismatic finger modes"
        )

    def set_posture(self, times, postures) -> None:
        """q_d of the hand's joints: a shape-preserving cubic through ``postures`` (one
        column per time), at rest at both ends."""
        self._system("posture_trajectory").UpdateTrajectory(
            PiecewisePolynomial.CubicShapePreserving(
                np.asarray(times, float), np.column_stack(postures), zero_end_point_derivatives=True
            )
        )

    def set_forces(self, times, forces_W, push_W) -> None:
        """f_i (in W, 3 per contact finger) piecewise linear through ``forces_W`` (one n x 3
        array per time); ``push_W`` (n x 3, unit) the directions along which each finger's
        commanded normal force is reported (:meth:`commanded_forces`)."""
        values = np.column_stack([np.asarray(f, float).reshape(-1) for f in forces_W])
        self._system("force_trajectory").UpdateTrajectory(
            PiecewisePolynomial.FirstOrderHold(np.asarray(times, float), values)
        )
        self._push_W = np.asarray(push_W, dtype=float).reshape(-1, 3)

    def set_contact_points(self, root, points_B) -> None:
        """The contact points p_B_iC_i the controller holds (n x 3, in the distal bodies)."""
        controller = self.controller
        controller.set_contact_points(controller.GetMyMutableContextFromRoot(root), points_B)

    def commanded_forces(self, root) -> np.ndarray:
        """The commanded force of each finger along its push direction [N] now."""
        source = self._system("force_trajectory")
        f = source.get_output_port().Eval(source.GetMyContextFromRoot(root)).reshape(-1, 3)
        return np.einsum("ij,ij->i", f, self._push_W)

    def observe(self, root) -> None:
        if self.binding is not None:
            self.binding |= self.torque_limit_binding(root)

    def torque_limit_binding(self, root) -> np.ndarray:
        """Per hand joint, whether its unclipped torque exceeds its limit now."""
        controller = self.controller
        port = controller.GetOutputPort("torque_limit_binding")
        return np.asarray(port.Eval(controller.GetMyContextFromRoot(root))) > 0.5
