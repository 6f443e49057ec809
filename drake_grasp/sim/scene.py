"""The simulated scene: a MultibodyPlant with the hand, the table and the object, built from data.

The scene is data: a :class:`SceneConfig` (typed, readable from YAML with
``pydrake.common.yaml.yaml_load_typed``) names the object (:func:`drake_grasp.load_object`)
and the hand (a spec: :func:`build_scene` is given the resolved hand, which
:func:`drake_grasp.hands.load_hand` returns above ``sim/``); :func:`model_directives` turns
them into Drake ``ModelDirectives`` (the hand, the table, the object at its rest pose) that
``ProcessModelDirectives`` loads, as Drake's ``hardware_sim`` and RussTedrake/manipulation's
``station.py`` do. The object description is the one source of the physics: its mass
(:meth:`Scene.apply_parameters` sets it in the context, inertia scaled with it) and its
friction coefficient, which :func:`set_contact_friction` writes on the object's AND the
fingers' collision geometries, so Drake's combination 2 mu1 mu2 / (mu1 + mu2) of the pair is
exactly the description's mu.

The hand's base is driven by the six-joint palm carriage (:mod:`~drake_grasp.sim.palm_carriage`)
whatever the hand; its fingers by the systems its :meth:`~drake_grasp.hands.base.Hand.add_driver`
adds (a prismatic hand's below, :func:`~drake_grasp.sim.gripper_driver.add_prismatic_driver`;
a fingertip hand's J^T f torque controller,
:func:`~drake_grasp.sim.fingertip_driver.add_fingertip_driver`), which also returns the scene's
driver. A hand without self-collisions (``Hand.self_collisions``) has every pair within it
filtered.

The Diagram (every system named; the drivers and callers reach them by name,
:meth:`Scene.system`)::

    palm_trajectory (TrajectorySource) ─┐                                      [every hand]
    residual_grasp_controller ─gripper_pose─▶ gripper_pose_gain ─┤ palm_switch ─▶ desired_state
    gripper_command (finger position loop) ─┐                          [a prismatic hand]
    squeeze (ConstantVectorSource) ─────────┤ finger_switch ─▶ plant actuation (finger forces)
    grasp_force_controller ─finger_force─▶ finger_force_gain ─┘
    plant ─contact_results, state─▶ finger_contact_sensor ─finger_contacts─▶ grasp_force_controller
                                    finger_contact_sensor ─object_pose─▶ both controllers
    object_wrench (disturbances) ─▶ plant applied_spatial_force
    state_logger, optional MeshcatVisualizer (recorded for an HTML replay)

Frames: W world (table top is z = 0), O object body frame (origin at the centre of mass), P
palm, F the pad-face midpoint (:mod:`drake_grasp.hands.parallel_jaw`).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    LogVectorOutput,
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
from drake_grasp.mechanics.wrenches import GRAVITY
from drake_grasp.model_io.packages import configure_parser
from drake_grasp.sim.contracts import Hand
from drake_grasp.sim.gripper_command import GripperCommand
from drake_grasp.sim.gripper_driver import (
    FINGER_FORCE,
    FINGER_FORCE_INPUT,
    FINGER_POSITION,
    GripperDriver,
    min_jerk,
)
from drake_grasp.sim.object_spec import ObjectSpec
from drake_grasp.sim.object_wrench import ObjectWrench
from drake_grasp.sim.palm_carriage import PALM_JOINTS, add_palm_carriage
from drake_grasp.sim.plant_rows import actuator_row, position_row

__all__ = [
    "FINGER_FORCE",
    "FINGER_FORCE_INPUT",
    "FINGER_POSITION",
    "TABLE_URL",
    "GripperCommand",
    "GripperDriver",
    "ObjectWrench",
    "Scene",
    "SceneConfig",
    "build_scene",
    "min_jerk",
    "model_directives",
    "object_pose_transform",
]

TABLE_URL = "package://drake_grasp/table.sdf"
#: The scene kinds: with the table, or the object alone in the air.
SCENE_KINDS = ("table", "free")


def object_pose_transform(pose6) -> RigidTransform:
    """X_WO from [x, y, z, roll, pitch, yaw]."""
    pose6 = np.asarray(pose6, dtype=float)
    return RigidTransform(RollPitchYaw(pose6[3:]), pose6[:3])


@dataclass
class SceneConfig(ObjectSpec):
    """Typed scene configuration (readable with ``pydrake.common.yaml.yaml_load_typed``).

    The object, its overrides and the hand are the :class:`ObjectSpec` fields. ``object_pose``
    is X_WO as [x, y, z, roll, pitch, yaw] (m, rad), None for the object's rest pose on the
    table top (z = 0).
    """

    object_pose: list[float] | None = None
    #: ``"table"``: the object rests on the table; ``"free"``: no table, the object is held in
    #: place (its floating joint locked) until the fingers have closed (docs/simulation.md).
    kind: str = "table"
    time_step: float = 1e-3
    discrete_contact_approximation: str = "sap"
    gravity: float = GRAVITY
    #: Explicit PD on the pad opening while a finger is position-controlled [N/m, N s/m].
    finger_kp: float = 2000.0
    finger_kd: float = 20.0
    log_period: float = 0.01
    meshcat: bool = False
    #: Add an ObjectWrench source on the plant's applied_spatial_force input (disturbances).
    object_wrench: bool = False

    def rest_pose(self, hand: Hand, rest_opening: float) -> list[float]:
        """``object_pose`` or the object's rest pose (``hand`` and ``rest_opening`` as for
        :meth:`grasp_object`)."""
        if self.object_pose is not None:
            return list(self.object_pose)
        return list(self.grasp_object(hand, rest_opening).rest_pose)

    def validated(self, hand: Hand, rest_opening: float) -> "SceneConfig":
        """Return self after checking every field (GraspInputError names the bad value).
        ``hand``: the resolved hand ``self.hand`` names; ``rest_opening`` as for
        :meth:`grasp_object`."""
        self.grasp_object(hand, rest_opening)
        if self.object_pose is not None:
            as_finite_array(self.object_pose, "object_pose", shape=(6,))
        as_positive_float(self.time_step, "time_step")
        choose(self.discrete_contact_approximation, "discrete_contact_approximation", {"sap"})
        choose(self.kind, "scene", set(SCENE_KINDS))
        for name in ("gravity", "finger_kp", "finger_kd"):
            as_nonnegative_float(getattr(self, name), name)
        as_positive_float(self.log_period, "log_period")
        return self


def model_directives(grasp_object, hand, object_pose=None, kind: str = "table"):
    """The scene's models as Drake ``ModelDirectives``: the hand (instance ``hand``), the
    table (``table``, in the table scene) and the object (``object``) with its default
    free-body pose."""
    from pydrake.common.schema import Rotation, Transform
    from pydrake.multibody.parsing import AddModel, ModelDirective, ModelDirectives

    pose = np.asarray(grasp_object.rest_pose if object_pose is None else object_pose, float)
    X = Transform()
    X.translation = pose[:3]
    X.rotation = Rotation(RollPitchYaw(pose[3:]))
    table = [ModelDirective(add_model=AddModel(name="table", file=TABLE_URL))]
    return ModelDirectives(
        directives=[
            ModelDirective(add_model=AddModel(name="hand", file=hand.model_url)),
            *(table if kind == "table" else []),
            ModelDirective(
                add_model=AddModel(
                    name="object",
                    file=grasp_object.model_url,
                    default_free_body_pose={grasp_object.body_name: X},
                )
            ),
        ]
    )


def set_contact_friction(plant: MultibodyPlant, scene_graph, bodies, mu: float) -> None:
    """Replace mu (static and dynamic) on every collision geometry of ``bodies``."""
    from pydrake.geometry import ProximityProperties, RoleAssign
    from pydrake.multibody.plant import CoulombFriction

    inspector = scene_graph.model_inspector()
    for body in bodies:
        for geometry_id in plant.GetCollisionGeometriesForBody(body):
            properties = ProximityProperties(inspector.GetProximityProperties(geometry_id))
            friction = CoulombFriction(mu, mu)
            if properties.HasProperty("material", "coulomb_friction"):
                properties.UpdateProperty("material", "coulomb_friction", friction)
            else:
                properties.AddProperty("material", "coulomb_friction", friction)
            scene_graph.AssignRole(
                plant.get_source_id(), geometry_id, properties, RoleAssign.kReplace
            )


#: The resolution hint [m] of an object made rigid hydroelastic for compliant pads (used by
#: Drake only for curved primitives: spheres, cylinders, capsules, ellipsoids).
RIGID_RESOLUTION_HINT = 2e-3


def set_rigid_hydroelastic(plant: MultibodyPlant, scene_graph, bodies) -> None:
    """Make every collision geometry of ``bodies`` rigid hydroelastic (unless it declares
    hydroelastic properties itself): a compliant hydroelastic pad then meets it in a pressure
    patch instead of falling back to point contact (Drake's ``hydroelastic_with_fallback``,
    the plant's default contact model)."""
    from pydrake.geometry import AddRigidHydroelasticProperties, ProximityProperties, RoleAssign

    inspector = scene_graph.model_inspector()
    for body in bodies:
        for geometry_id in plant.GetCollisionGeometriesForBody(body):
            properties = ProximityProperties(inspector.GetProximityProperties(geometry_id))
            if properties.HasGroup("hydroelastic"):
                continue
            AddRigidHydroelasticProperties(RIGID_RESOLUTION_HINT, properties)
            scene_graph.AssignRole(
                plant.get_source_id(), geometry_id, properties, RoleAssign.kReplace
            )


@dataclass
class SceneParts:
    """A scene being built, as a hand's :meth:`~drake_grasp.hands.base.Hand.add_driver` sees
    it: the plant is finalized, the palm's ``palm_switch`` (input ``scripted``) feeds the hand
    instance's desired state, the contact sensor is connected; the hand adds its command
    systems and connects the instance's actuation."""

    builder: DiagramBuilder
    plant: MultibodyPlant
    config: SceneConfig
    gripper: object
    position_names: list
    num_actuators: int
    palm_actuators: list
    palm_switch: object
    sensor: object
    force_controller_factory: object = None
    residual_controller_factory: object = None


@dataclass
class Scene:
    """A built scene. ``diagram`` is finalized; the rest points into it. Systems are found by
    name (:meth:`system`); the ``sensor`` / controller / ``wrench`` properties are shortcuts."""

    config: SceneConfig
    grasp_object: object
    hand: object
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    gripper: object
    object_instance: object
    object_body: object
    finger_bodies: list
    finger_positions: list[int]
    driver: GripperDriver
    #: The carriage's joints' indices in the hand instance's q ([x, y, z, yaw, pitch, roll]).
    palm_positions: list[int]
    #: The object's floating joint (locked while the free scene's fingers close).
    object_joint: object
    #: Rows of the carriage's and the fingers' actuators in the hand instance's actuation
    #: (and of their q_d in its desired state, [q_d; v_d] in actuator order).
    palm_actuators: list[int]
    finger_actuators: list[int]
    meshcat: Meshcat | None = None
    visualizer: object | None = None

    def system(self, name: str):
        """The diagram's subsystem ``name``, or None if the scene has none."""
        if not self.diagram.HasSubsystemNamed(name):
            return None
        return self.diagram.GetSubsystemByName(name)

    @property
    def sensor(self):
        return self.system("finger_contact_sensor")

    @property
    def force_controller(self):
        return self.system("grasp_force_controller")

    @property
    def residual_controller(self):
        return self.system("residual_grasp_controller")

    @property
    def wrench(self):
        return self.system("object_wrench")

    @property
    def state_logger(self):
        return self.system("state_logger")

    def apply_parameters(self, root) -> None:
        """Set the object description's mass in ``root`` (the plant's mass parameter: the
        unit inertia is kept, so the inertia scales with the mass)."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root)
        self.object_body.SetMass(plant_context, self.grasp_object.mass)


def build_scene(
    config: SceneConfig | None = None,
    *,
    force_controller_factory=None,
    residual_controller_factory=None,
    meshcat: Meshcat | None = None,
    hand: Hand,
    rest_opening: float,
) -> Scene:
    """Build the grasp Diagram (module docstring) for ``config``.

    ``force_controller_factory()`` / ``residual_controller_factory()`` return LeafSystems with
    the ports of :class:`~drake_grasp.sim.force_controller.GraspForceController`
    (``finger_contacts``, ``object_pose`` in; ``finger_force`` out) and
    :class:`~drake_grasp.sim.residual_controller.ResidualGraspController` (``object_pose`` in;
    ``gripper_pose``, ``finger_opening`` out). ``hand``: the resolved hand ``config.hand``
    names; ``rest_opening`` as for :meth:`SceneConfig.grasp_object` (a caller with a hand
    spec only: :func:`drake_grasp.trials.build_scene`).
    """
    from drake_grasp.sim.contact_sensor import FingerContactSensor

    config = config or SceneConfig()
    config = config.validated(hand, rest_opening)
    grasp_object = config.grasp_object(hand, rest_opening)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step,
            discrete_contact_approximation=config.discrete_contact_approximation,
        ),
        builder,
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -config.gravity])
    from pydrake.multibody.parsing import ProcessModelDirectives

    parser = configure_parser(Parser(plant))
    ProcessModelDirectives(
        model_directives(grasp_object, hand, config.object_pose, config.kind), parser
    )
    gripper = plant.GetModelInstanceByName("hand")
    add_palm_carriage(
        plant, gripper, plant.GetBodyByName(hand.base_body, gripper), hand.top_down_rotation()
    )
    object_instance = plant.GetModelInstanceByName("object")
    # The hand stands for a gravity-compensated arm: its own weight is not the question.
    plant.mutable_gravity_field().set_enabled(gripper, False)
    object_body = plant.GetBodyByName(grasp_object.body_name, object_instance)
    finger_bodies = [plant.GetBodyByName(name, gripper) for name in hand.finger_bodies]
    friction_bodies = [plant.GetBodyByName(name, gripper) for name in hand.friction_bodies()]
    set_contact_friction(plant, scene_graph, [object_body, *friction_bodies], grasp_object.friction)
    if hand.hydroelastic_pads():
        set_rigid_hydroelastic(plant, scene_graph, [object_body])
    if not hand.self_collisions:
        _filter_self_collisions(plant, scene_graph, gripper)
    plant.Finalize()

    position_names = plant.GetPositionNames(gripper, add_model_instance_prefix=False)
    actuator_names = plant.GetActuatorNames(gripper, add_model_instance_prefix=False)
    palm_positions = [position_row(position_names, joint) for joint in PALM_JOINTS]
    palm_actuators = [actuator_row(plant, gripper, joint) for joint in PALM_JOINTS]
    nu = len(actuator_names)

    palm_trajectory = builder.AddNamedSystem(
        "palm_trajectory",
        TrajectorySource(
            PiecewisePolynomial(np.zeros((nu, 1))),
            output_derivative_order=1,
            zero_derivatives_beyond_limits=True,
        ),
    )
    palm_switch = builder.AddNamedSystem("palm_switch", PortSwitch(2 * nu))
    builder.Connect(palm_trajectory.get_output_port(), palm_switch.DeclareInputPort("scripted"))
    builder.Connect(palm_switch.get_output_port(0), plant.get_desired_state_input_port(gripper))

    groups = [
        [plant.GetBodyByName(n, gripper) for n in group] for group in hand.contact_body_groups()
    ]
    sensor = builder.AddNamedSystem(
        "finger_contact_sensor", FingerContactSensor(plant, object_body, groups)
    )
    builder.Connect(plant.get_contact_results_output_port(), sensor.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("state"))
    parts = SceneParts(
        builder=builder,
        plant=plant,
        config=config,
        gripper=gripper,
        position_names=position_names,
        num_actuators=nu,
        palm_actuators=palm_actuators,
        palm_switch=palm_switch,
        sensor=sensor,
        force_controller_factory=force_controller_factory,
        residual_controller_factory=residual_controller_factory,
    )
    driver_parts = hand.add_driver(parts)

    if config.object_wrench:
        wrench = builder.AddNamedSystem("object_wrench", ObjectWrench(object_body))
        builder.Connect(wrench.get_output_port(0), plant.get_applied_spatial_force_input_port())

    logger = LogVectorOutput(plant.get_state_output_port(), builder, config.log_period)
    logger.set_name("state_logger")

    visualizer = None
    if config.meshcat or meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        meshcat = meshcat or shared_meshcat()
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 32)
        )
    diagram = builder.Build()
    diagram.set_name("grasp_scene")
    return Scene(
        config=config,
        grasp_object=grasp_object,
        hand=hand,
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        gripper=gripper,
        object_instance=object_instance,
        object_body=object_body,
        finger_bodies=finger_bodies,
        finger_positions=list(driver_parts.finger_positions),
        driver=driver_parts.driver(diagram),
        palm_positions=palm_positions,
        object_joint=_floating_joint(plant, object_body),
        palm_actuators=palm_actuators,
        finger_actuators=list(driver_parts.finger_actuators),
        meshcat=meshcat,
        visualizer=visualizer,
    )


def _filter_self_collisions(plant, scene_graph, instance) -> None:
    """Exclude every collision pair within ``instance``'s bodies."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    geometries = GeometrySet()
    for index in plant.GetBodyIndices(instance):
        geometries.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def _floating_joint(plant, body):
    """The joint that makes ``body`` free (Drake adds one per free body at Finalize)."""
    for index in plant.GetJointIndices(body.model_instance()):
        joint = plant.get_joint(index)
        if joint.child_body().index() == body.index() and joint.num_velocities() == 6:
            return joint
    return None


_MESHCAT: Meshcat | None = None


def shared_meshcat() -> Meshcat:
    """One Meshcat server per process, bound to loopback (Meshcat starts offline), reused by
    every scene that visualises: a batch with ``--meshcat`` opens one listening socket per
    worker, not one per trial. Each scene's visualiser deletes what it drew when a new one
    starts recording."""
    global _MESHCAT
    if _MESHCAT is None:
        _MESHCAT = Meshcat(MeshcatParams(host="localhost"))
    else:
        _MESHCAT.Delete()
    return _MESHCAT
