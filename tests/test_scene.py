"""The scene Diagram and the GripperCommand system, tested alone (FixValue / Eval)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.model_io.packages import configure_parser, models_directory
from drake_grasp.sim.scene import (
    FINGER_FORCE,
    FINGER_FORCE_INPUT,
    FINGER_POSITION,
    GripperCommand,
    SceneConfig,
    min_jerk,
)
from drake_grasp.trials import build_scene, resolve, validated


def test_configure_parser_registers_the_models_once():
    plant = MultibodyPlant(0.001)
    parser = Parser(plant)
    configure_parser(parser)
    configure_parser(parser)  # idempotent
    assert parser.package_map().GetPath("drake_grasp") == str(models_directory())
    assert (models_directory() / "package.xml").is_file()
    parser.AddModels(url="package://drake_grasp/cube.sdf")
    assert plant.HasBodyNamed("cube")


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 1.0))
def test_min_jerk_is_a_symmetric_monotone_blend(s):
    sigma, dsigma = min_jerk(s)
    assert 0.0 <= sigma <= 1.0 and dsigma >= 0.0
    assert min_jerk(1.0 - s)[0] == pytest.approx(1.0 - sigma, abs=1e-12)
    h = 1e-6
    if h < s < 1 - h:  # derivative by central differences
        fd = (min_jerk(s + h)[0] - min_jerk(s - h)[0]) / (2 * h)
        assert dsigma == pytest.approx(fd, rel=1e-5, abs=1e-7)


def test_min_jerk_end_values_and_peak_speed():
    assert min_jerk(0.0) == (0.0, 0.0) and min_jerk(1.0) == (1.0, 0.0)
    assert min_jerk(-1.0) == (0.0, 0.0) and min_jerk(2.0) == (1.0, 0.0)
    assert min_jerk(0.5) == (0.5, 1.875)  # 30/16 at mid-time, by hand


@pytest.fixture()
def command():
    system = GripperCommand(kp=2000.0, kd=20.0, max_force=200.0)
    context = system.CreateDefaultContext()
    return system, context


def test_finger_position_control(command):
    system, context = command
    x = np.zeros(12)
    x[4], x[5], x[10], x[11] = 0.03, 0.01, 0.1, -0.2
    system.state_input.FixValue(context, x)
    # Default: held open at the full travel.
    np.testing.assert_allclose(
        system.actuation_output.Eval(context)[4:], [2000 * 0.01 - 2.0, 2000 * 0.03 + 4.0]
    )
    system.set_targets(context, (0.035, 0.02))
    u = system.actuation_output.Eval(context)
    np.testing.assert_allclose(u[:4], 0.0)
    # u = kp (q_d - q) - kd v
    np.testing.assert_allclose(u[4:], [2000 * 0.005 - 20 * 0.1, 2000 * 0.01 + 20 * 0.2])
    system.set_targets(context, (1.0, -1.0))  # saturates at +-max_force
    np.testing.assert_allclose(system.actuation_output.Eval(context)[4:], [200.0, -200.0])


def test_finger_targets_follow_the_residual_opening(command):
    system, context = command
    x = np.zeros(12)
    x[4] = x[5] = 0.02
    system.state_input.FixValue(context, x)
    system.finger_opening_input.FixValue(context, [0.05])
    system.set_targets(context, (0.01, 0.01), follow_opening=True)
    u = system.actuation_output.Eval(context)
    np.testing.assert_allclose(u[4:], 2000.0 * (0.025 + 0.01 - 0.02))


@pytest.fixture(scope="module")
def driven():
    """A scene with a stand-in force controller and residual controller (C++ primitives with
    the contract's ports) so the driver's switches can be checked without the real ones."""
    from pydrake.common.value import Value
    from pydrake.math import RigidTransform
    from pydrake.systems.framework import LeafSystem

    class FakeForce(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractInputPort("finger_contacts", Value([]))
            self.DeclareAbstractInputPort("object_pose", Value(RigidTransform()))
            self.DeclareVectorOutputPort("finger_force", 2, lambda c, o: o.SetFromVector([7, 9]))

    class FakeResidual(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractInputPort("object_pose", Value(RigidTransform()))
            self.DeclareVectorOutputPort(
                "gripper_pose", 4, lambda c, o: o.SetFromVector([0.1, 0.2, 0.3, 0.4])
            )
            self.DeclareVectorOutputPort("finger_opening", 1, lambda c, o: o.SetFromVector([0.05]))

    scene = build_scene(
        SceneConfig(), force_controller_factory=FakeForce, residual_controller_factory=FakeResidual
    )
    return scene, scene.diagram.CreateDefaultContext()


def plant_inputs(scene, root):
    plant_context = scene.plant.GetMyContextFromRoot(root)
    desired = scene.plant.get_desired_state_input_port(scene.gripper).Eval(plant_context)
    actuation = scene.plant.get_actuation_input_port(scene.gripper).Eval(plant_context)
    return np.array(desired), np.array(actuation)


def test_driver_palm_segment_reaches_the_plant(driven):
    scene, root = driven
    rows = np.array(scene.palm_actuators[:4])
    nu = scene.plant.num_actuated_dofs(scene.gripper)
    start, end = np.array([0.0, 0.0, 0.1, 0.0]), np.array([0.1, -0.2, 0.3, 1.0])
    scene.driver.set_palm_segment(root, start, end, 1.0, 3.0)
    scene.driver.set_fingers(root, FINGER_POSITION, (0.04, 0.04))
    for t, expected, rate in [
        (0.5, start, 0.0),
        (2.0, 0.5 * (start + end), 1.875 / 2),
        (5.0, end, 0.0),
    ]:
        root.SetTime(t)
        desired, _ = plant_inputs(scene, root)
        np.testing.assert_allclose(desired[rows], expected, atol=1e-9)
        np.testing.assert_allclose(desired[nu + rows], rate * (end - start), atol=1e-6)
        reference = scene.driver.palm_reference(root)
        np.testing.assert_allclose(reference, [*expected, 0.0, 0.0], atol=1e-12)
    # Between knots the cubic Hermite interpolation follows the minimum-jerk blend closely.
    root.SetTime(1.0 + 2.0 * 0.3141)
    desired, _ = plant_inputs(scene, root)
    sigma = min_jerk(0.3141)[0]
    np.testing.assert_allclose(desired[rows], start + sigma * (end - start), atol=1e-6)


def test_driver_finger_modes_reach_the_plant(driven):
    scene, root = driven
    scene.driver.hold(root)
    with pytest.raises(GraspInputError, match="limit 200 N"):  # refused, never clipped
        scene.driver.set_fingers(root, FINGER_FORCE, (31.5, 250.0))
    scene.driver.set_fingers(root, FINGER_FORCE, (31.5, 200.0))
    _, actuation = plant_inputs(scene, root)
    fingers = scene.finger_actuators

    def only_fingers(values):
        expected = np.zeros(len(actuation))
        expected[fingers] = values
        return expected

    np.testing.assert_allclose(actuation, only_fingers([-31.5, -200.0]))
    np.testing.assert_allclose(scene.driver.commanded_forces(root), [31.5, 200.0])
    scene.driver.set_fingers(root, FINGER_FORCE_INPUT)
    np.testing.assert_allclose(plant_inputs(scene, root)[1], only_fingers([-7.0, -9.0]))
    scene.driver.set_fingers(root, FINGER_POSITION, (0.01, 0.01), follow_opening=True)
    q = scene.plant.GetPositions(scene.plant.GetMyContextFromRoot(root), scene.gripper)
    np.testing.assert_allclose(
        plant_inputs(scene, root)[1][fingers], 2000.0 * (0.035 - q[scene.finger_positions])
    )
    with pytest.raises(GraspInputError, match="finger mode"):
        scene.driver.set_fingers(root, 7)


def test_driver_residual_mode_reaches_the_plant(driven):
    scene, root = driven
    scene.driver.hold(root)
    assert not scene.driver.palm_residual_active(root)
    scene.driver.set_palm_residual(root)
    assert scene.driver.palm_residual_active(root)
    desired, _ = plant_inputs(scene, root)
    nu = scene.plant.num_actuated_dofs(scene.gripper)
    np.testing.assert_allclose(desired[scene.palm_actuators[:4]], [0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(desired[scene.palm_actuators[4:]], 0.0)
    np.testing.assert_allclose(desired[nu:], 0.0)
    np.testing.assert_allclose(scene.driver.palm_reference(root), [0.1, 0.2, 0.3, 0.4, 0, 0])


def test_driver_without_controllers_refuses_their_modes():
    scene = build_scene(SceneConfig())
    root = scene.diagram.CreateDefaultContext()
    with pytest.raises(GraspInputError, match="force controller"):
        scene.driver.set_fingers(root, FINGER_FORCE_INPUT)
    with pytest.raises(GraspInputError, match="residual controller"):
        scene.driver.set_palm_residual(root)


def test_palm_pose_agrees_with_the_systems_geometry():
    from drake_grasp.sim.residual_controller import (
        ParallelJawGeometry,
        gripper_command_from_targets,
    )

    X_WO = RigidTransform(RollPitchYaw(0.0, 0.0, 0.3), [0.1, -0.05, 0.0255])
    targets = np.array([[0.004, 0.025, 0.003], [0.004, -0.025, 0.003]])
    pose, opening = gripper_command_from_targets(
        X_WO, targets, ParallelJawGeometry(p_PF=load_hand().p_PF)
    )
    midpoint = X_WO @ targets.mean(axis=0)
    np.testing.assert_allclose(
        load_hand().palm_pose_for_midpoint(midpoint, pose[3]), [*pose, 0.0, 0.0], atol=1e-12
    )
    assert pose[3] == pytest.approx(0.3)
    assert opening == pytest.approx(0.05)


def test_scene_diagram_settings():
    scene = build_scene(SceneConfig(time_step=2e-3))
    plant = scene.plant
    assert plant.time_step() == 2e-3
    assert plant.get_discrete_contact_approximation().name == "kSap"
    assert not plant.gravity_field().is_enabled(scene.gripper)
    assert plant.gravity_field().is_enabled(scene.object_instance)
    assert scene.sensor is not None and scene.sensor.num_fingers == 2
    context = scene.diagram.CreateDefaultContext()
    X_WO = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(context), scene.object_body)
    np.testing.assert_allclose(X_WO.translation(), [0.0, 0.0, 0.0255])


def test_object_wrench_reaches_the_plant():
    scene = build_scene(SceneConfig(object_wrench=True))
    context = scene.diagram.CreateDefaultContext()
    scene.wrench.set_wrench(
        scene.wrench.GetMyMutableContextFromRoot(context), [0, 0, 0.1], [1, 2, 3]
    )
    (applied,) = scene.plant.get_applied_spatial_force_input_port().Eval(
        scene.plant.GetMyContextFromRoot(context)
    )
    assert applied.body_index == scene.object_body.index()
    np.testing.assert_allclose(applied.F_Bq_W.translational(), [1, 2, 3])
    np.testing.assert_allclose(applied.F_Bq_W.rotational(), [0, 0, 0.1])


def test_scene_config_reads_from_yaml_and_validates():
    config = yaml_load_typed(
        schema=SceneConfig,
        data="object: hexagonal_prism\ntime_step: 0.0005\nobject_pose: [0, 0, 0.06, 0, 0, 1]\n",
    )
    assert config.object == "hexagonal_prism" and config.time_step == 0.0005
    assert validated(config).rest_pose(*resolve(config)) == [0, 0, 0.06, 0, 0, 1]
    prism = SceneConfig(object="hexagonal_prism")
    assert prism.rest_pose(*resolve(prism))[2] == pytest.approx(0.0505)


@pytest.mark.parametrize(
    ("changes", "word"),
    [
        ({"object": "mug"}, "mug"),
        ({"time_step": 0.0}, "time_step"),
        ({"object_pose": [0, 0, 0]}, "object_pose"),
        ({"discrete_contact_approximation": "tamsi"}, "tamsi"),
        ({"finger_kp": -1.0}, "finger_kp"),
    ],
)
def test_bad_scene_configs_raise_naming_the_value(changes, word):
    with pytest.raises(GraspInputError, match=word):
        build_scene(SceneConfig(**changes))


@pytest.mark.slow
def test_meshcat_replay_is_standalone_html():
    from pydrake.systems.analysis import Simulator

    scene = build_scene(SceneConfig(meshcat=True))
    assert scene.meshcat is not None
    simulator = Simulator(scene.diagram)
    scene.driver.hold(simulator.get_mutable_context(), (0.0, 0.3, 0.3, 0.0))
    scene.visualizer.StartRecording()
    simulator.AdvanceTo(0.05)
    scene.visualizer.StopRecording()
    scene.visualizer.PublishRecording()
    html = scene.meshcat.StaticHtml()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert "cube" in html
