"""The simulated scene: MultibodyPlant + SceneGraph + gripper command + optional systems.

The Diagram (issue 4, section 2)::

    palm_trajectory (TrajectorySource) ─┐
    ResidualGraspController ─gripper_pose─▶ MatrixGain ─┤ palm_switch ──▶ plant desired_state
                                                         (PortSwitch)     (palm PD, implicit in SAP)
    GripperCommand (finger position loop) ─┐
    squeeze (ConstantVectorSource) ────────┤ finger_switch ──▶ plant actuation (finger forces)
    GraspForceController ─finger_force─▶ MatrixGain ─┘ (PortSwitch)
    plant ──contact_results, state──▶ FingerContactSensor ─finger_contacts─▶ GraspForceController
    plant ──body_poses──▶ object_pose ──▶ GraspForceController, ResidualGraspController
    ObjectWrench (disturbances) ──▶ plant applied_spatial_force
    VectorLogSink(plant state), optional MeshcatVisualizer (recorded for an HTML replay)

Frames: W world (table top is z = 0), O object body frame (origin at the centre of mass),
P palm (y = closing axis, fingers along -z), F the midpoint between the two pad faces,
p_PF = (0, 0, -FINGER_LENGTH). The palm's joint coordinates are q_palm = [x, y, z, yaw] of P in W,
because the three carriages start at the world origin.

:class:`GripperDriver` sets the phase between ``AdvanceTo`` calls: the switches' selectors and the
squeeze live in the context (so Drake's caches are invalidated correctly), the palm segment in
the TrajectorySource. The per-step paths are C++ primitives; only the finger position loop
(approach, opening, regrasp) is Python. Finger force control is an actuation input along the
finger's opening axis: in steady state the squeeze on the object equals the command (the finger
joint damping acts only while the finger moves relative to the palm).
"""

import importlib.resources
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    PortSwitch,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_grasp._validation import (
    as_finite_array,
    as_nonnegative_float,
    as_positive_float,
    choose,
)
from drake_grasp.errors import GraspInputError

PACKAGE_NAME = "drake_grasp"
GRIPPER_URL = "package://drake_grasp/parallel_jaw_gripper.sdf"
TABLE_URL = "package://drake_grasp/table.sdf"
OBJECT_URLS = {
    "cube": "package://drake_grasp/cube.sdf",
    "hexagonal_prism": "package://drake_grasp/hexagonal_prism.sdf",
}
#: Rest pose X_WO [x, y, z, roll, pitch, yaw] of each object on the table top.
DEFAULT_OBJECT_POSES = {
    "cube": [0.0, 0.0, 0.0255, 0.0, 0.0, 0.0],
    "hexagonal_prism": [0.0, 0.0, 0.0505, np.pi / 2, 0.0, 0.0],
}
#: Distance from the palm origin to the pad-face midpoint F along -P_z (parallel_jaw_gripper.sdf).
FINGER_LENGTH = 0.10
#: Finger travel per finger: pad face from 0 to 0.04 m off the closing-axis midpoint.
FINGER_TRAVEL = 0.04
#: The gripper's joints in the order of its q (= its actuators' order).
PALM_JOINTS = ("palm_x", "palm_y", "palm_z", "palm_yaw")
FINGER_JOINTS = ("left_finger_joint", "right_finger_joint")
FINGER_BODIES = ("left_finger", "right_finger")

#: Finger modes of GripperDriver.set_fingers.
FINGER_POSITION, FINGER_FORCE, FINGER_FORCE_INPUT = 0, 1, 2
#: Knots per palm segment of the cubic Hermite interpolation of the minimum-jerk blend.
_SEGMENT_KNOTS = 41


def models_directory() -> Path:
    """Directory holding ``package.xml`` and the SDF models (source checkout or installed wheel)."""
    return Path(str(importlib.resources.files("drake_grasp.models")))


def configure_parser(parser: Parser) -> Parser:
    """Register package ``drake_grasp`` so ``package://drake_grasp/cube.sdf`` resolves.

    Works from a source checkout (``models/`` is mapped to ``drake_grasp.models``) and from an
    installed wheel, because the directory is found with ``importlib.resources``.
    """
    package_map = parser.package_map()
    directory = models_directory()
    if not (directory / "package.xml").is_file():
        raise GraspInputError(f"drake_grasp models not found: no package.xml in {directory}")
    if package_map.Contains(PACKAGE_NAME):
        if Path(package_map.GetPath(PACKAGE_NAME)).resolve() != directory.resolve():
            package_map.Remove(PACKAGE_NAME)
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(directory))
    return parser


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk blend sigma(s) = 10 s^3 - 15 s^4 + 6 s^5 and d sigma/ds, s clipped to [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


@dataclass
class SceneConfig:
    """Typed scene configuration (readable with ``pydrake.common.yaml.yaml_load_typed``).

    ``object_pose`` is X_WO as [x, y, z, roll, pitch, yaw] (m, rad); the default puts the object
    at rest on the table top (z = 0): the 5 cm cube with its centre at z = 0.0255 and the prism
    standing on an end cap (O's y axis vertical) with its centre at z = 0.0505 (the foot spheres
    stand 0.5 mm proud, see models/README_cube.md).
    """

    object: str = "cube"
    #: None = the object's rest pose on the table, DEFAULT_OBJECT_POSES[object].
    object_pose: list[float] | None = None
    time_step: float = 1e-3
    discrete_contact_approximation: str = "sap"
    gravity: float = 9.81
    #: Explicit PD on the pad opening while a finger is position-controlled [N/m, N s/m].
    finger_kp: float = 2000.0
    finger_kd: float = 20.0
    finger_max_force: float = 200.0
    log_period: float = 0.01
    meshcat: bool = False
    #: Add an ObjectWrench source on the plant's applied_spatial_force input (disturbances).
    object_wrench: bool = False

    def rest_pose(self) -> list[float]:
        """``object_pose`` or the object's default rest pose."""
        if self.object_pose is not None:
            return list(self.object_pose)
        return list(DEFAULT_OBJECT_POSES[self.object])

    def validated(self) -> "SceneConfig":
        """Return self after checking every field (GraspInputError names the bad value)."""
        choose(self.object, "object", OBJECT_URLS)
        if self.object_pose is not None:
            as_finite_array(self.object_pose, "object_pose", shape=(6,))
        as_positive_float(self.time_step, "time_step")
        choose(self.discrete_contact_approximation, "discrete_contact_approximation", {"sap"})
        for name in ("gravity", "finger_kp", "finger_kd", "finger_max_force"):
            as_nonnegative_float(getattr(self, name), name)
        as_positive_float(self.log_period, "log_period")
        return self


class GripperCommand(LeafSystem):
    """Position control of the two fingers' pad offsets (approach, opening, regrasp).

    .. pydrake_system::

        name: GripperCommand
        input_ports:
        - state
        - finger_opening (optional)
        output_ports:
        - actuation

    ``state`` is the gripper model instance's state [q (6), v (6)]; ``actuation`` its 6 actuator
    values: zero feed-forward for the palm and, per finger, the force along its opening axis
    u = clip(kp (q_d - q) - kd v, +-max_force), an explicit PD on the pad offset q (the finger
    joint's damping in the SDF adds implicit damping). The targets q_d are a numeric parameter;
    with ``follow_opening`` set, half the ``finger_opening`` input (the residual controller's
    separation of the contact targets) is added to each, so the pads hover ``q_d`` outside the
    targets. Force control (squeeze) bypasses this system: see :class:`GripperDriver`.
    """

    def __init__(self, kp: float, kd: float, max_force: float):
        super().__init__()
        self._kp, self._kd, self._max = float(kp), float(kd), float(max_force)
        # [q_d left, q_d right, follow_opening]; default: fingers held open.
        self.DeclareNumericParameter(BasicVector([FINGER_TRAVEL, FINGER_TRAVEL, 0.0]))
        self.state_input = self.DeclareVectorInputPort("state", 12)
        self.finger_opening_input = self.DeclareVectorInputPort("finger_opening", 1)
        self.actuation_output = self.DeclareVectorOutputPort("actuation", 6, self.CalcActuation)

    def set_targets(self, context, targets, follow_opening: bool = False) -> None:
        """Pad-offset targets q_d [m] for (left, right)."""
        value = [float(targets[0]), float(targets[1]), 1.0 if follow_opening else 0.0]
        context.get_mutable_numeric_parameter(0).SetFromVector(value)

    def CalcActuation(self, context, output) -> None:
        # Plain floats: this runs every time step (numpy on 2-vectors costs more than the math).
        q_left, q_right, follow = context.get_numeric_parameter(0).get_value().tolist()
        x = self.state_input.Eval(context).tolist()
        if follow:
            half = 0.5 * float(self.finger_opening_input.Eval(context)[0])
            q_left, q_right = q_left + half, q_right + half
        u = [0.0] * 6
        for i, target in ((4, q_left), (5, q_right)):
            force = self._kp * (target - x[i]) - self._kd * x[i + 6]
            u[i] = min(max(force, -self._max), self._max)
        output.SetFromVector(np.array(u))


class GripperDriver:
    """Sets what the gripper does, phase by phase, on a built scene (not a System).

    The per-step paths are Drake's C++ primitives so the trial runs at the plant's speed:

    * palm: a ``TrajectorySource`` (q_d and v_d of a minimum-jerk segment between two palm poses,
      cubic Hermite through 41 exact samples) or, in residual mode, the residual controller's
      ``gripper_pose`` through a ``MatrixGain`` (v_d = 0), selected by a ``PortSwitch`` feeding
      the plant's ``desired_state``;
    * fingers: :class:`GripperCommand` (position), a ``ConstantVectorSource`` (constant squeeze
      f: u = -f) or the force controller's ``finger_force`` through a ``MatrixGain`` (u = -f),
      selected by a ``PortSwitch`` feeding the plant's ``actuation``.

    Every method takes the ROOT (diagram) context. The switches' selectors and the constant
    source's value live in that context; the palm segment lives in the TrajectorySource (one
    simulation per scene).
    """

    def __init__(self, handles: dict):
        self._h = handles
        self._segment = (np.zeros(4), np.zeros(4), 0.0, 1.0)

    def _ctx(self, root, name: str):
        return self._h[name].GetMyMutableContextFromRoot(root)

    def _select(self, root, switch: str, port: str) -> None:
        system = self._h[switch]
        system.get_port_selector_input_port().FixValue(
            self._ctx(root, switch), system.GetInputPort(port).get_index()
        )

    def hold(self, root, palm=(0.0, 0.0, 0.0, 0.0), opening=FINGER_TRAVEL) -> None:
        """Hold the palm at ``palm`` and both pads at offset ``opening``: call this (or the
        setters below) on a fresh context before simulating, since the switches' selectors
        are unset until then."""
        self.set_palm_segment(root, palm, palm, 0.0, 1.0)
        self.set_fingers(root, FINGER_POSITION, (opening, opening))

    def set_palm_segment(self, root, start, end, t0: float, t1: float) -> None:
        """Palm follows sigma((t - t0) / (t1 - t0)) from ``start`` to ``end`` ([x, y, z, yaw]),
        sigma the minimum-jerk blend, then holds ``end``."""
        from pydrake.trajectories import PiecewisePolynomial

        start, end = np.asarray(start, float), np.asarray(end, float)
        t1 = max(float(t1), float(t0) + 1e-6)
        times = np.linspace(t0, t1, _SEGMENT_KNOTS)
        blend = np.array([min_jerk((t - t0) / (t1 - t0)) for t in times])
        q = np.zeros((6, len(times)))
        v = np.zeros((6, len(times)))
        q[:4] = start[:, None] + (end - start)[:, None] * blend[:, 0]
        v[:4] = (end - start)[:, None] * blend[:, 1] / (t1 - t0)
        trajectory = PiecewisePolynomial.CubicHermite(times, q, v)
        self._h["palm_trajectory"].UpdateTrajectory(trajectory)
        self._segment = (start, end, float(t0), t1)
        self._select(root, "palm_switch", "scripted")

    def set_palm_residual(self, root) -> None:
        """Palm follows the residual controller's ``gripper_pose``."""
        if "residual_gain" not in self._h:
            raise GraspInputError("the scene has no residual controller")
        self._select(root, "palm_switch", "residual")

    def palm_residual_active(self, root) -> bool:
        if "residual_gain" not in self._h:
            return False
        switch = self._h["palm_switch"]
        selector = switch.get_port_selector_input_port().Eval(self._ctx(root, "palm_switch"))
        return int(selector) == int(switch.GetInputPort("residual").get_index())

    def palm_reference(self, root) -> np.ndarray:
        """The palm's current desired joint positions [x, y, z, yaw]."""
        if self.palm_residual_active(root):
            residual = self._h["residual_controller"]
            port = residual.GetOutputPort("gripper_pose")
            return np.array(port.Eval(residual.GetMyContextFromRoot(root)))
        start, end, t0, t1 = self._segment
        sigma, _ = min_jerk((root.get_time() - t0) / (t1 - t0))
        return start + sigma * (end - start)

    def set_fingers(self, root, mode: int, values=(0.0, 0.0), follow_opening: bool = False):
        """FINGER_POSITION: pad offsets ``values`` [m] (plus half the residual controller's
        opening with ``follow_opening``); FINGER_FORCE: squeeze ``values`` [N] per finger, clipped
        to [0, max_force]; FINGER_FORCE_INPUT: the force controller's ``finger_force``."""
        if mode == FINGER_POSITION:
            command = self._h["command"]
            command.set_targets(self._ctx(root, "command"), values, follow_opening)
            self._select(root, "finger_switch", "position")
        elif mode == FINGER_FORCE:
            limit = self._h["max_force"]
            squeeze = [min(max(float(f), 0.0), limit) for f in values]
            source = self._h["squeeze"]
            source.get_mutable_source_value(self._ctx(root, "squeeze")).SetFromVector(
                [0.0, 0.0, 0.0, 0.0, -squeeze[0], -squeeze[1]]
            )
            self._select(root, "finger_switch", "force")
        elif mode == FINGER_FORCE_INPUT:
            if "force_gain" not in self._h:
                raise GraspInputError("the scene has no force controller")
            self._select(root, "finger_switch", "controller")
        else:
            raise GraspInputError(f"unknown finger mode {mode!r}")

    def commanded_forces(self, root) -> np.ndarray:
        """The squeeze per finger [N] the plant receives now (-u of the finger actuators)."""
        switch = self._h["finger_switch"]
        u = switch.get_output_port(0).Eval(switch.GetMyContextFromRoot(root))
        return -np.array(u[4:6], dtype=float)


@dataclass
class Scene:
    """Handles to a built scene. ``diagram`` is finalized; everything else points into it."""

    config: SceneConfig
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    gripper: object
    object_instance: object
    object_body: object
    finger_bodies: list
    command: GripperCommand
    driver: GripperDriver
    state_logger: object
    meshcat: Meshcat | None = None
    visualizer: object | None = None
    sensor: object = None
    force_controller: object | None = None
    residual_controller: object | None = None
    wrench: "ObjectWrench | None" = None


def object_pose_transform(pose6) -> RigidTransform:
    """X_WO from [x, y, z, roll, pitch, yaw]."""
    from pydrake.math import RollPitchYaw

    pose6 = np.asarray(pose6, dtype=float)
    return RigidTransform(RollPitchYaw(pose6[3:]), pose6[:3])


def build_scene(
    config: SceneConfig | None = None,
    *,
    force_controller_factory=None,
    residual_controller_factory=None,
    meshcat: Meshcat | None = None,
) -> Scene:
    """Build the grasp Diagram: plant (SAP, ``config.time_step``), SceneGraph, gripper command,
    the FingerContactSensor (drake_grasp.sim.systems), optional controllers, a
    state logger and optional Meshcat visualisation.

    ``force_controller_factory()`` / ``residual_controller_factory()`` return LeafSystems with
    the ports of the interface contract (GUIDE / issue 4); they are wired as: sensor
    ``finger_contacts`` -> force controller ``finger_contacts``; object pose -> ``object_pose``;
    force controller ``finger_force`` -> command ``finger_force``; residual controller
    ``gripper_pose`` / ``finger_opening`` -> command.
    """
    config = (config or SceneConfig()).validated()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step,
            discrete_contact_approximation=config.discrete_contact_approximation,
        ),
        builder,
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -config.gravity])
    parser = configure_parser(Parser(plant))
    (gripper,) = parser.AddModels(url=GRIPPER_URL)
    parser.AddModels(url=TABLE_URL)
    (object_instance,) = parser.AddModels(url=OBJECT_URLS[config.object])
    # The gripper stands for a gravity-compensated arm: its own weight is not the question.
    plant.mutable_gravity_field().set_enabled(gripper, False)
    plant.Finalize()
    object_body = plant.GetBodyByName(config.object, object_instance)
    plant.SetDefaultFloatingBaseBodyPose(object_body, object_pose_transform(config.rest_pose()))
    finger_bodies = [plant.GetBodyByName(name, gripper) for name in FINGER_BODIES]

    command = builder.AddSystem(
        GripperCommand(config.finger_kp, config.finger_kd, config.finger_max_force)
    )
    command.set_name("gripper_command")
    builder.Connect(plant.get_state_output_port(gripper), command.state_input)
    handles = {"command": command, "max_force": config.finger_max_force}
    handles["palm_trajectory"] = builder.AddNamedSystem(
        "palm_trajectory",
        TrajectorySource(
            PiecewisePolynomial(np.zeros((6, 1))),
            output_derivative_order=1,
            zero_derivatives_beyond_limits=True,
        ),
    )
    palm_switch = handles["palm_switch"] = builder.AddNamedSystem("palm_switch", PortSwitch(12))
    builder.Connect(
        handles["palm_trajectory"].get_output_port(), palm_switch.DeclareInputPort("scripted")
    )
    builder.Connect(palm_switch.get_output_port(0), plant.get_desired_state_input_port(gripper))
    finger_switch = handles["finger_switch"] = builder.AddNamedSystem(
        "finger_switch", PortSwitch(6)
    )
    builder.Connect(command.actuation_output, finger_switch.DeclareInputPort("position"))
    handles["squeeze"] = builder.AddNamedSystem("squeeze", ConstantVectorSource(np.zeros(6)))
    builder.Connect(handles["squeeze"].get_output_port(), finger_switch.DeclareInputPort("force"))
    builder.Connect(finger_switch.get_output_port(0), plant.get_actuation_input_port(gripper))

    pose_source = builder.AddSystem(_BodyPoseOutput(plant, object_body))
    pose_source.set_name("object_pose")
    builder.Connect(plant.get_body_poses_output_port(), pose_source.get_input_port(0))

    from drake_grasp.sim.systems import FingerContactSensor

    sensor = builder.AddSystem(
        FingerContactSensor(plant, object_body, [[body] for body in finger_bodies])
    )
    sensor.set_name("finger_contact_sensor")
    builder.Connect(plant.get_contact_results_output_port(), sensor.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("state"))

    force_controller = None
    if force_controller_factory is not None:
        force_controller = builder.AddSystem(force_controller_factory())
        force_controller.set_name("grasp_force_controller")
        builder.Connect(
            sensor.GetOutputPort("finger_contacts"),
            force_controller.GetInputPort("finger_contacts"),
        )
        builder.Connect(
            pose_source.get_output_port(0), force_controller.GetInputPort("object_pose")
        )
        # u = -f on the finger actuators (4, 5), zero on the palm.
        gain = np.zeros((6, 2))
        gain[4, 0] = gain[5, 1] = -1.0
        handles["force_gain"] = builder.AddNamedSystem("finger_force_gain", MatrixGain(gain))
        builder.Connect(
            force_controller.GetOutputPort("finger_force"), handles["force_gain"].get_input_port()
        )
        builder.Connect(
            handles["force_gain"].get_output_port(), finger_switch.DeclareInputPort("controller")
        )

    residual_controller = None
    if residual_controller_factory is not None:
        residual_controller = builder.AddSystem(residual_controller_factory())
        residual_controller.set_name("residual_grasp_controller")
        builder.Connect(
            pose_source.get_output_port(0), residual_controller.GetInputPort("object_pose")
        )
        # desired state = [pose (4), fingers (2, ignored), v = 0 (6)].
        handles["residual_gain"] = builder.AddNamedSystem(
            "gripper_pose_gain", MatrixGain(np.vstack([np.eye(4), np.zeros((8, 4))]))
        )
        builder.Connect(
            residual_controller.GetOutputPort("gripper_pose"),
            handles["residual_gain"].get_input_port(),
        )
        builder.Connect(
            handles["residual_gain"].get_output_port(), palm_switch.DeclareInputPort("residual")
        )
        builder.Connect(
            residual_controller.GetOutputPort("finger_opening"), command.finger_opening_input
        )
        handles["residual_controller"] = residual_controller

    wrench = None
    if config.object_wrench:
        wrench = builder.AddSystem(ObjectWrench(object_body))
        wrench.set_name("object_wrench")
        builder.Connect(wrench.get_output_port(0), plant.get_applied_spatial_force_input_port())

    state_logger = LogVectorOutput(plant.get_state_output_port(), builder, config.log_period)
    state_logger.set_name("state_logger")

    visualizer = None
    if config.meshcat or meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        meshcat = meshcat or Meshcat(MeshcatParams(host="localhost"))
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 32)
        )
    diagram = builder.Build()
    diagram.set_name("grasp_scene")
    driver = GripperDriver(handles)
    return Scene(
        config=config,
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        gripper=gripper,
        object_instance=object_instance,
        object_body=object_body,
        finger_bodies=finger_bodies,
        command=command,
        driver=driver,
        state_logger=state_logger,
        meshcat=meshcat,
        visualizer=visualizer,
        sensor=sensor,
        force_controller=force_controller,
        residual_controller=residual_controller,
        wrench=wrench,
    )


class ObjectWrench(LeafSystem):
    """A wrench [torque; force] in W on the object at its centre of mass (numeric parameter).

    .. pydrake_system::

        name: ObjectWrench
        output_ports:
        - applied_spatial_force
    """

    def __init__(self, body):
        super().__init__()
        from pydrake.multibody.math import SpatialForce
        from pydrake.multibody.plant import ExternallyAppliedSpatialForce

        self._body_index = body.index()
        self._SpatialForce, self._Applied = SpatialForce, ExternallyAppliedSpatialForce
        self.DeclareNumericParameter(BasicVector(np.zeros(6)))
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: Value([ExternallyAppliedSpatialForce()]),
            self.CalcWrench,
        )

    def set_wrench(self, context, torque, force) -> None:
        """Apply torque [N m] and force [N], both in W, at the centre of mass."""
        value = np.concatenate([np.asarray(torque, float), np.asarray(force, float)])
        context.get_mutable_numeric_parameter(0).SetFromVector(value)

    def CalcWrench(self, context, output) -> None:
        value = context.get_numeric_parameter(0).get_value()
        applied = self._Applied()
        applied.body_index = self._body_index
        applied.p_BoBq_B = np.zeros(3)
        applied.F_Bq_W = self._SpatialForce(value[:3], value[3:])
        output.set_value([applied])


class _BodyPoseOutput(LeafSystem):
    """Picks X_WB of one body out of the plant's ``body_poses`` output (abstract RigidTransform)."""

    def __init__(self, plant: MultibodyPlant, body):
        super().__init__()
        self._index = int(body.index())
        self.DeclareAbstractInputPort("body_poses", Value([RigidTransform()]))
        self.DeclareAbstractOutputPort("pose", lambda: Value(RigidTransform()), self.CalcPose)

    def CalcPose(self, context, output) -> None:
        output.set_value(self.get_input_port(0).Eval(context)[self._index])


def palm_pose_for_midpoint(p_WF, yaw: float) -> np.ndarray:
    """Palm joint coordinates [x, y, z, yaw] that put the pad midpoint F at ``p_WF``.

    p_WP = p_WF - R_WP p_PF with p_PF = (0, 0, -FINGER_LENGTH); yaw leaves the vertical fixed,
    so p_WP = p_WF + (0, 0, FINGER_LENGTH).
    """
    p_WF = np.asarray(p_WF, dtype=float)
    return np.array([p_WF[0], p_WF[1], p_WF[2] + FINGER_LENGTH, float(yaw)])


def palm_rotation(yaw: float) -> RotationMatrix:
    return RotationMatrix.MakeZRotation(float(yaw))
