"""Tests of the LeafSystems in drake_grasp.sim.

Each system is tested alone (CreateDefaultContext / FixValue / Eval, Drake's
authoring_leaf_systems tutorial); the contact sensor also on tiny simulated plants (a 2 kg box
resting on four small spheres) where static equilibrium gives the expected forces by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, ContactResults, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import ContactModel
from drake_grasp.sim.contact_sensor import FingerContact, FingerContactSensor
from drake_grasp.sim.residual_controller import ParallelJawGeometry, gripper_command_from_targets

MASS = 2.0
G = 9.81
HALF = 0.025  # half edge of the 5 cm box
A = 0.015  # the supporting spheres sit at (+-A, +-A) in W
SPHERES = [(A, A), (A, -A), (-A, A), (-A, -A)]  # finger 0 = spheres 0, 1 (x = +A)


def _proximity(hydro: bool, compliant: bool) -> str:
    friction = "<drake:mu_static>0.5</drake:mu_static><drake:mu_dynamic>0.5</drake:mu_dynamic>"
    if not hydro:
        return f"<drake:proximity_properties>{friction}</drake:proximity_properties>"
    kind = (
        "<drake:compliant_hydroelastic/><drake:mesh_resolution_hint>0.005"
        "</drake:mesh_resolution_hint><drake:hydroelastic_modulus>1e6</drake:hydroelastic_modulus>"
        "<drake:hunt_crossley_dissipation>10</drake:hunt_crossley_dissipation>"
        if compliant
        else "<drake:rigid_hydroelastic/>"
    )
    return f"<drake:proximity_properties>{kind}{friction}</drake:proximity_properties>"


def _support_sdf(hydro: bool, box_first: bool) -> str:
    inertia = MASS * (2 * HALF) ** 2 / 6
    box = f"""<link name="box"><pose>0 0 {HALF + 0.005} 0 0 0</pose>
      <inertial><mass>{MASS}</mass><inertia><ixx>{inertia}</ixx><iyy>{inertia}</iyy>
      <izz>{inertia}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>
      <collision name="c"><geometry><box><size>{2 * HALF} {2 * HALF} {2 * HALF}</size></box>
      </geometry>{_proximity(hydro, compliant=False)}</collision></link>"""
    spheres = "".join(
        f"""<link name="s{i}"><pose>{x} {y} 0 0 0 0</pose>
        <collision name="c"><geometry><sphere><radius>0.005</radius></sphere></geometry>
        {_proximity(hydro, compliant=True)}</collision></link>
        <joint name="w{i}" type="fixed"><parent>world</parent><child>s{i}</child></joint>"""
        for i, (x, y) in enumerate(SPHERES)
    )
    links = box + spheres if box_first else spheres + box
    return (
        '<?xml version="1.0"?><sdf version="1.7" xmlns:drake="http://drake.mit.edu">'
        f'<model name="support">{links}</model></sdf>'
    )


def _support_scene(hydro=False, box_first=True, yaw=0.0, gravity=(0.0, 0.0, -G)):
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback" if hydro else "point",
    )
    plant, _ = AddMultibodyPlant(config, builder)
    Parser(plant).AddModelsFromString(_support_sdf(hydro, box_first), "sdf")
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(gravity, float))
    plant.Finalize()
    box = plant.GetBodyByName("box")
    fingers = [[plant.GetBodyByName(f"s{i}") for i in pair] for pair in ((0, 1), (2, 3))]
    sensor = builder.AddSystem(FingerContactSensor(plant, box, fingers))
    builder.Connect(
        plant.get_contact_results_output_port(), sensor.get_contact_results_input_port()
    )
    builder.Connect(plant.get_state_output_port(), sensor.get_state_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetFreeBodyPose(
        plant.GetMyContextFromRoot(context),
        box,
        RigidTransform(RotationMatrix.MakeZRotation(yaw), [0.0, 0.0, HALF + 0.005]),
    )
    return plant, box, sensor, simulator


def _settle(hydro=False, box_first=True, yaw=0.0, gravity=(0.0, 0.0, -G), duration=0.3):
    plant, box, sensor, simulator = _support_scene(hydro, box_first, yaw, gravity)
    simulator.AdvanceTo(duration)
    root = simulator.get_context()
    sensor_context = sensor.GetMyContextFromRoot(root)
    X_WO = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(root), box)
    readings = sensor.get_finger_contacts_output_port().Eval(sensor_context)
    forces = sensor.get_finger_normal_forces_output_port().Eval(sensor_context)
    pose = sensor.get_object_pose_output_port().Eval(sensor_context)
    return X_WO, readings, forces, pose


def _expected_positions_O(X_WO):
    """Finger i's two spheres carry equal forces by symmetry in y, so its force-weighted
    contact point is at W (+-A, 0, bottom face); mapped into O."""
    points_W = np.array([[A, 0.0, 0.005], [-A, 0.0, 0.005]])
    return np.array([X_WO.inverse().multiply(p) for p in points_W])


# ---------------------------------------------------------------------------- FingerContactSensor


@pytest.mark.slow
@pytest.mark.parametrize("box_first", [True, False])
def test_sensor_static_box_tilted_gravity(box_first):
    """A box at rest on four spheres under a tilted gravity g = (gx, 0, -G): the fingers'
    forces on the box sum to -m g; torque balance about the centre of mass gives the split
    N0 - N1 = h m gx / A (h = HALF, the lever of the friction force) and N0 + N1 = m G.
    Both body orders exercise both sign branches (object as body A or B)."""
    gx = 0.15 * G
    yaw = 0.5
    X_WO, readings, forces, pose = _settle(box_first=box_first, yaw=yaw, gravity=(gx, 0.0, -G))
    R_OW = X_WO.rotation().inverse().matrix()
    assert [r.in_contact for r in readings] == [True, True]
    assert [r.num_points for r in readings] == [2, 2]
    total_O = readings[0].force + readings[1].force
    np.testing.assert_allclose(total_O, -MASS * R_OW @ [gx, 0.0, -G], atol=0.02)
    n0 = (MASS * G + HALF * MASS * gx / A) / 2
    n1 = (MASS * G - HALF * MASS * gx / A) / 2
    np.testing.assert_allclose(forces, [n0, n1], rtol=0.01)
    np.testing.assert_allclose([r.normal_force for r in readings], forces)
    for reading, expected in zip(readings, _expected_positions_O(X_WO)):
        np.testing.assert_allclose(reading.normal, R_OW @ [0.0, 0.0, -1.0], atol=1e-3)
        np.testing.assert_allclose(reading.position, expected, atol=2e-4)
        # decomposition: F = -f_n n + f_t with f_t orthogonal to n
        assert abs(reading.tangential_force @ reading.normal) < 1e-9
        np.testing.assert_allclose(
            reading.force, -reading.normal_force * reading.normal + reading.tangential_force
        )
    tangential = readings[0].tangential_force + readings[1].tangential_force
    np.testing.assert_allclose(tangential, -MASS * R_OW @ [gx, 0.0, 0.0], atol=0.02)
    # the individual points: finger i's two spheres at W (x_i, +-A, 0.005), each carrying
    # half the finger's normal force (symmetry in y), normals R_OW (0, 0, -1)
    X_OW = X_WO.inverse()
    for reading, x, n_finger in zip(readings, (A, -A), (n0, n1)):
        points = reading.points
        assert len(points) == 2
        order = np.argsort(points.positions @ (R_OW @ [0.0, 1.0, 0.0]))
        expected = np.array([X_OW.multiply([x, y, 0.005]) for y in (-A, A)])
        np.testing.assert_allclose(points.positions[order], expected, atol=2e-4)
        np.testing.assert_allclose(points.normals, [R_OW @ [0.0, 0.0, -1.0]] * 2, atol=1e-3)
        np.testing.assert_allclose(points.normal_forces, [n_finger / 2] * 2, rtol=0.01)
        np.testing.assert_allclose(points.normal_forces.sum(), reading.normal_force, rtol=1e-6)
        np.testing.assert_allclose(points.forces.sum(axis=0), reading.force, atol=1e-9)
        # the summary point is the normal-force-weighted mean of the points
        np.testing.assert_allclose(
            points.normal_forces @ points.positions / points.normal_forces.sum(),
            reading.position,
            atol=1e-12,
        )
        contacts = points.to_contacts()
        assert [c.model for c in contacts] == [ContactModel.POINT_WITH_FRICTION] * 2
        assert points.to_contacts(min_force=n_finger) == []
    np.testing.assert_allclose(pose.GetAsMatrix4(), X_WO.GetAsMatrix4(), atol=1e-12)
    # the box is not rotated out of its yaw: O's z stays vertical
    np.testing.assert_allclose(RollPitchYaw(X_WO.rotation()).vector(), [0, 0, yaw], atol=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("box_first", [True, False])
def test_sensor_hydroelastic_contacts(box_first):
    """The same scene with compliant hydroelastic spheres: the readings come from
    hydroelastic_contact_info (no point pairs), with the same static answer. The body order
    makes the box geometry M (body A) or N (body B): both sign branches."""
    plant, box, sensor, simulator = _support_scene(hydro=True, box_first=box_first, yaw=-0.3)
    simulator.AdvanceTo(0.2)
    root = simulator.get_context()
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(root))
    assert results.num_hydroelastic_contacts() == 4
    assert results.num_point_pair_contacts() == 0
    X_WO = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(root), box)
    readings = sensor.get_finger_contacts_output_port().Eval(sensor.GetMyContextFromRoot(root))
    R_OW = X_WO.rotation().inverse().matrix()
    np.testing.assert_allclose([r.normal_force for r in readings], [MASS * G / 2] * 2, rtol=0.01)
    for reading, expected in zip(readings, _expected_positions_O(X_WO)):
        assert reading.in_contact and reading.num_points == 2
        np.testing.assert_allclose(reading.normal, R_OW @ [0.0, 0.0, -1.0], atol=1e-6)
        np.testing.assert_allclose(reading.position[:2], expected[:2], atol=1e-4)
        assert abs(reading.position[2] + HALF) < 1e-3  # on the bottom face, within the pad
        np.testing.assert_allclose(reading.tangential_force, 0.0, atol=1e-3)
        assert len(reading.points) == 2  # one row per hydroelastic surface
        np.testing.assert_allclose(reading.points.normal_forces, [MASS * G / 4] * 2, rtol=0.01)
        np.testing.assert_allclose(reading.points.normals, [R_OW @ [0.0, 0.0, -1.0]] * 2, atol=1e-6)


@pytest.fixture(scope="module")
def bare_plant():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    Parser(plant).AddModelsFromString(_support_sdf(False, True), "sdf")
    plant.Finalize()
    return plant


def test_sensor_alone_fixvalue(bare_plant):
    """CreateDefaultContext / FixValue / Eval: empty ContactResults give no contact, and the
    object pose comes from the fixed state vector."""
    plant = bare_plant
    box = plant.GetBodyByName("box")
    fingers = [[plant.GetBodyByName("s0"), plant.GetBodyByName("s1")], [plant.GetBodyByName("s2")]]
    sensor = FingerContactSensor(plant, box, fingers)
    assert sensor.num_fingers == 2
    assert sensor.get_input_port(0).get_name() == "contact_results"
    assert sensor.get_input_port(1).get_name() == "state"
    context = sensor.CreateDefaultContext()
    X_WO = RigidTransform(RollPitchYaw(0.1, -0.2, 0.7), [0.3, -0.1, 0.2])
    plant_context = plant.CreateDefaultContext()
    plant.SetFreeBodyPose(plant_context, box, X_WO)
    sensor.get_state_input_port().FixValue(context, plant.GetPositionsAndVelocities(plant_context))
    sensor.get_contact_results_input_port().FixValue(context, AbstractValue.Make(ContactResults()))
    pose = sensor.get_object_pose_output_port().Eval(context)
    np.testing.assert_allclose(pose.GetAsMatrix4(), X_WO.GetAsMatrix4(), atol=1e-12)
    readings = sensor.get_finger_contacts_output_port().Eval(context)
    assert len(readings) == 2
    assert all(not r.in_contact and r.num_points == 0 for r in readings)
    assert all(np.isnan(r.position).all() and r.normal_force == 0.0 for r in readings)
    np.testing.assert_array_equal(
        sensor.get_finger_normal_forces_output_port().Eval(context), [0.0, 0.0]
    )
    with pytest.raises(GraspInputError, match="not in contact"):
        readings[0].to_contact()


def test_sensor_rejects_bad_bodies(bare_plant):
    plant = bare_plant
    box = plant.GetBodyByName("box")
    s0, s1 = plant.GetBodyByName("s0"), plant.GetBodyByName("s1")
    with pytest.raises(GraspInputError, match="object body"):
        FingerContactSensor(plant, box, [[s0], [box]])
    with pytest.raises(GraspInputError, match="shares a body"):
        FingerContactSensor(plant, box, [[s0, s1], [s1]])
    with pytest.raises(GraspInputError, match=r"finger_bodies\[1\] is empty"):
        FingerContactSensor(plant, box, [[s0], []])
    with pytest.raises(GraspInputError, match="finger_bodies"):
        FingerContactSensor(plant, box, "s0")
    with pytest.raises(GraspInputError, match="force_threshold"):
        FingerContactSensor(plant, box, [[s0]], force_threshold=-1.0)
    from pydrake.multibody.plant import MultibodyPlant

    with pytest.raises(GraspInputError, match="finalized"):
        FingerContactSensor(MultibodyPlant(1e-3), box, [[s0]])


def test_finger_contact_to_contact():
    reading = FingerContact(
        np.array([0.0, 0.025, 0.0]),
        np.array([0.0, 1.0, 0.0]),
        30.0,
        np.zeros(3),
        np.array([0.0, -30.0, 0.0]),
        True,
        3,
    )
    contact = reading.to_contact()
    np.testing.assert_allclose(contact.normal, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(contact.position, [0.0, 0.025, 0.0])
    assert len(reading.points) == 0  # constructed without points: empty, (0, 3) shaped
    assert reading.points.positions.shape == (0, 3)
    assert len(FingerContact.none().points) == 0


# ---------------------------------------------------------------------------- gripper command


def test_gripper_command_hand_derived():
    """Object at (0.5, 0.2, 0.1) yawed 30 deg, targets on its +-y faces: d = T1 - T2 is
    0.05 (-sin 30, cos 30, 0), so yaw = atan2(cos 30, -sin 30) - 90 deg = 30 deg and the palm
    is at the midpoint minus R_z(30) (0, 0, -0.1) = (0.5, 0.2, 0.2)."""
    X_WO = RigidTransform(RotationMatrix.MakeZRotation(math.radians(30)), [0.5, 0.2, 0.1])
    pose, opening = gripper_command_from_targets(X_WO, [[0, HALF, 0], [0, -HALF, 0]])
    np.testing.assert_allclose(pose, [0.5, 0.2, 0.2, math.radians(30)], atol=1e-12)
    assert opening == pytest.approx(0.05)
    # swapping the targets turns the palm by pi (finger 1 always goes to the first target)
    pose_swapped, _ = gripper_command_from_targets(X_WO, [[0, -HALF, 0], [0, HALF, 0]])
    assert pose_swapped[3] == pytest.approx(math.radians(30) - math.pi)
    # a 4x4 matrix is accepted as well
    pose_matrix, _ = gripper_command_from_targets(
        X_WO.GetAsMatrix4(), [[0, HALF, 0], [0, -HALF, 0]]
    )
    np.testing.assert_allclose(pose_matrix, pose)


def _fingertips_W(pose, opening, geometry):
    R_WP = RotationMatrix.MakeZRotation(pose[3]).matrix()
    p_PF = np.asarray(geometry.p_PF)
    half = 0.5 * opening * geometry.closing_axis
    return pose[:3] + R_WP @ (p_PF + half), pose[:3] + R_WP @ (p_PF - half)


angles = st.floats(-math.pi, math.pi)
coords = st.floats(-0.1, 0.1)


@settings(max_examples=40, deadline=None)
@given(
    yaw=angles,
    ref=st.floats(-10.0, 10.0),
    p=st.tuples(coords, coords, coords),
    t1=st.tuples(coords, coords),
    t2=st.tuples(coords, coords),
    z=coords,
    dz=st.floats(-0.05, 0.05),
)
def test_gripper_command_puts_fingertips_on_targets(yaw, ref, p, t1, t2, z, dz):
    """Property: for targets at equal height in W the fingertips land exactly on them; for
    targets at different heights the fingertips' midpoint is the targets' midpoint and they
    close along the horizontal projection of T1 - T2. The yaw is within pi of the reference."""
    if math.hypot(t1[0] - t2[0], t1[1] - t2[1]) < 1e-3:
        return
    X_WO = RigidTransform(RotationMatrix.MakeZRotation(yaw), p)
    geometry = ParallelJawGeometry(p_PF=(0.01, -0.02, -0.09), reference_yaw=ref)
    targets = np.array([[*t1, z], [*t2, z]])
    pose, opening = gripper_command_from_targets(X_WO, targets, geometry)
    assert abs(pose[3] - ref) <= math.pi + 1e-9
    T = np.array([X_WO.multiply(t) for t in targets])
    F1, F2 = _fingertips_W(pose, opening, geometry)
    np.testing.assert_allclose(F1, T[0], atol=1e-12)
    np.testing.assert_allclose(F2, T[1], atol=1e-12)
    # off the horizontal plane
    targets[1, 2] += dz
    pose, opening = gripper_command_from_targets(X_WO, targets, geometry)
    T = np.array([X_WO.multiply(t) for t in targets])
    F1, F2 = _fingertips_W(pose, opening, geometry)
    np.testing.assert_allclose(0.5 * (F1 + F2), T.mean(axis=0), atol=1e-12)
    assert opening == pytest.approx(np.linalg.norm(T[0] - T[1]))
    d = T[0] - T[1]
    np.testing.assert_allclose(
        (F1 - F2)[:2] / np.linalg.norm((F1 - F2)[:2]), d[:2] / np.linalg.norm(d[:2]), atol=1e-9
    )


def test_gripper_command_vertical_targets_and_bad_input():
    geometry = ParallelJawGeometry(reference_yaw=0.4)
    pose, opening = gripper_command_from_targets(
        RigidTransform(), [[0, 0, HALF], [0, 0, -HALF]], geometry
    )
    assert pose[3] == 0.4
    assert opening == pytest.approx(0.05)
    np.testing.assert_allclose(pose[:3], [0, 0, 0.1])
    with pytest.raises(GraspInputError, match="targets_O"):
        gripper_command_from_targets(RigidTransform(), np.zeros((3, 3)))
    with pytest.raises(GraspInputError, match="targets_O"):
        gripper_command_from_targets(RigidTransform(), [[0, 0, np.nan], [0, 0, 0]])
    with pytest.raises(GraspInputError, match="X_WO"):
        gripper_command_from_targets(np.eye(3), np.zeros((2, 3)))
    with pytest.raises(GraspInputError, match="geometry"):
        gripper_command_from_targets(RigidTransform(), np.zeros((2, 3)), geometry="franka")
    with pytest.raises(GraspInputError, match="p_PF"):
        ParallelJawGeometry(p_PF=(0.0, 0.0))


# --------------------------------------------------------------------------- GraspForceController

MU, GAMMA = 0.33, 0.2
F_STAR = MASS * G / (2 * MU)  # 29.727 N: two fingers carry the weight by friction alone


def _reading(position, normal, in_contact=True):
    position, normal = np.asarray(position, float), np.asarray(normal, float)
    return FingerContact(position, normal, 30.0, np.zeros(3), -30.0 * normal, in_contact, 3)


def _antipodal(in_contact=(True, True)):
    return [
        _reading([0.0, HALF, 0.0], [0.0, 1.0, 0.0], in_contact[0]),
        _reading([0.0, -HALF, 0.0], [0.0, -1.0, 0.0], in_contact[1]),
    ]


def _force_controller(**kwargs):
    from drake_grasp.sim.force_controller import GraspForceController

    options = dict(num_fingers=2, object_mass=MASS, friction=MU, torsional_friction=GAMMA)
    options.update(kwargs)
    return GraspForceController(**options)


def _run_force_controller(controller, contacts, X_WO=None, duration=None, extra=None):
    """Fix the inputs, simulate the controller alone for ``duration`` (default one period)."""
    context = controller.CreateDefaultContext()
    controller.get_finger_contacts_input_port().FixValue(context, AbstractValue.Make(contacts))
    controller.get_object_pose_input_port().FixValue(
        context, AbstractValue.Make(RigidTransform() if X_WO is None else X_WO)
    )
    if extra is not None:
        controller.get_external_wrench_input_port().FixValue(context, np.asarray(extra, float))
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(1.0001 * controller.period if duration is None else duration)
    return simulator, context


def _outputs(controller, context):
    return (
        controller.get_finger_force_output_port().Eval(context),
        controller.get_optimal_force_output_port().Eval(context),
        controller.get_solve_ok_output_port().Eval(context)[0],
    )


@pytest.mark.parametrize("objective", ["l2", "seed", "normal_sum"])
def test_force_controller_antipodal_hand_derived(objective):
    """Centred antipodal grasp of the 2 kg cube, gravity along -z of O: f* = m g / (2 mu)
    per finger (torque balance fixes each finger's friction at m g / 2, and every objective
    then minimises f_n onto the cone boundary); the command is 1.08 f* after the first
    periodic update, initial_force before."""
    controller = _force_controller(initial_force=5.0, period=0.01, objective=objective)
    assert [controller.get_input_port(i).get_name() for i in range(3)] == [
        "finger_contacts",
        "object_pose",
        "external_wrench",
    ]
    simulator, context = _run_force_controller(controller, _antipodal(), duration=0.005)
    command, optimal, ok = _outputs(controller, context)
    np.testing.assert_array_equal(command, [5.0, 5.0])
    assert ok == 0.0 and np.isnan(optimal).all()
    simulator.AdvanceTo(0.0101)
    command, optimal, ok = _outputs(controller, context)
    np.testing.assert_allclose(optimal, [F_STAR, F_STAR], rtol=1e-5)
    np.testing.assert_allclose(command, 1.08 * optimal, rtol=1e-12)
    assert ok == 1.0
    simulator.AdvanceTo(0.0501)
    assert controller.num_solves == 5  # one solve per period


@pytest.mark.parametrize(("angle", "factor"), [(0.0, 1.0), (math.pi / 32, math.cos(math.pi / 32))])
def test_force_controller_pyramid_edges(angle, factor):
    """The 32-edge pyramid (4.21) is inscribed in the cone with edges every pi/16 from t1.
    On the +-y faces t1 = x and t2 = +-z, so vertical friction lies along an edge and the
    pyramid is exact (f*); rotating the object by pi/32 about y puts it midway between two
    edges, where the pyramid's reach is mu cos(pi/32) f_n: f* / cos(pi/32). The exact cone
    does not care."""
    X_WO = RigidTransform(RotationMatrix.MakeYRotation(angle), [0.0, 0.0, 0.0])
    pyramid = _force_controller(initial_force=1.0, cone="pyramid", edges=32)
    _, context = _run_force_controller(pyramid, _antipodal(), X_WO)
    np.testing.assert_allclose(_outputs(pyramid, context)[1], [F_STAR / factor] * 2, rtol=1e-5)
    lorentz = _force_controller(initial_force=1.0)
    _, context = _run_force_controller(lorentz, _antipodal(), X_WO)
    np.testing.assert_allclose(_outputs(lorentz, context)[1], [F_STAR] * 2, rtol=1e-5)


def test_force_controller_default_initial_force():
    controller = _force_controller()
    np.testing.assert_allclose(controller.initial_force, [1.08 * F_STAR] * 2)
    context = controller.CreateDefaultContext()
    np.testing.assert_allclose(
        controller.get_finger_force_output_port().Eval(context), [1.08 * F_STAR] * 2
    )
    capped = _force_controller(max_force=25.0)
    np.testing.assert_array_equal(capped.initial_force, [25.0, 25.0])


@settings(max_examples=12, deadline=None)
@given(
    rpy=st.tuples(angles, st.floats(-1.5, 1.5), angles),
    gamma=st.sampled_from([0.0, GAMMA]),
)
def test_force_controller_rotated_object(rpy, gamma):
    """Property against a hand derivation: with gravity u = R_OW (0, 0, -1) in O, torque
    balance about the centre forces equal tangential parts T/2 on the two +-y faces, with
    T = m g |(u_x, u_z)|, and the normal balance -f_1 + f_2 + m g u_y = 0 (finger 1 on +y
    pushes along -y). The minimal forces: the weaker finger T / (2 mu), the other
    T / (2 mu) + m g |u_y|."""
    X_WO = RigidTransform(RollPitchYaw(*rpy), [0.1, 0.2, 0.3])
    u = X_WO.rotation().inverse().matrix() @ [0.0, 0.0, -1.0]
    base = MASS * G * math.hypot(u[0], u[2]) / (2 * MU)
    if u[1] >= 0:  # gravity pulls the object towards +y: finger 1 (on +y) pushes more
        expected = [base + MASS * G * u[1], base]
    else:
        expected = [base, base - MASS * G * u[1]]
    controller = _force_controller(torsional_friction=gamma, initial_force=1.0)
    _, context = _run_force_controller(controller, _antipodal(), X_WO)
    _, optimal, ok = _outputs(controller, context)
    assert ok == 1.0
    np.testing.assert_allclose(optimal, expected, rtol=1e-4, atol=1e-4)


def test_force_controller_holds_last_good_command():
    controller = _force_controller(initial_force=5.0)
    simulator, context = _run_force_controller(controller, _antipodal())
    good_command, good_optimal, ok = _outputs(controller, context)
    assert ok == 1.0
    # finger 2 loses contact: the last good command is held and solve_ok drops
    controller.get_finger_contacts_input_port().FixValue(
        context, AbstractValue.Make(_antipodal((True, False)))
    )
    simulator.AdvanceTo(2.0001 * controller.period)
    command, optimal, ok = _outputs(controller, context)
    assert ok == 0.0
    np.testing.assert_array_equal(command, good_command)
    np.testing.assert_array_equal(optimal, good_optimal)
    # contact again: a fresh solve
    controller.get_finger_contacts_input_port().FixValue(context, AbstractValue.Make(_antipodal()))
    simulator.AdvanceTo(3.0001 * controller.period)
    assert _outputs(controller, context)[2] == 1.0
    assert controller.num_failures == 1


def test_force_controller_infeasible_grasp_holds_initial():
    """Both fingers on the +y face push along -y only: no forces balance gravity, the
    optimiser raises InfeasibleGraspError and the command stays at initial_force."""
    controller = _force_controller(initial_force=7.0)
    same_face = [
        _reading([0.01, HALF, 0.0], [0.0, 1.0, 0.0]),
        _reading([-0.01, HALF, 0.0], [0.0, 1.0, 0.0]),
    ]
    _, context = _run_force_controller(controller, same_face)
    command, optimal, ok = _outputs(controller, context)
    assert ok == 0.0
    np.testing.assert_array_equal(command, [7.0, 7.0])
    assert np.isnan(optimal).all()


def test_force_controller_clips_and_adds_external_wrench():
    clipped = _force_controller(max_force=20.0, initial_force=1.0)
    _, context = _run_force_controller(clipped, _antipodal())
    command, optimal, _ = _outputs(clipped, context)
    np.testing.assert_array_equal(command, [20.0, 20.0])
    np.testing.assert_allclose(optimal, [F_STAR] * 2, rtol=1e-5)
    # an extra downward force equal to the weight doubles the required squeeze
    doubled = _force_controller(initial_force=1.0)
    _, context = _run_force_controller(
        doubled, _antipodal(), extra=[0.0, 0.0, -MASS * G, 0.0, 0.0, 0.0]
    )
    np.testing.assert_allclose(_outputs(doubled, context)[1], [2 * F_STAR] * 2, rtol=1e-5)
    np.testing.assert_allclose(
        doubled.external_wrench(RigidTransform(), [1, 0, 0, 0, 0, 0]),
        [1.0, 0.0, -MASS * G, 0.0, 0.0, 0.0],
    )


def test_force_controller_builds_one_program(monkeypatch):
    """The optimiser is built once in the constructor, not per update."""
    from drake_grasp.force import optimizer as force_optimization

    built = []
    original = force_optimization.GraspForceOptimizer

    class Counting(original):
        def __init__(self, *args, **kwargs):
            built.append(1)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(force_optimization, "GraspForceOptimizer", Counting)
    controller = _force_controller(initial_force=1.0)
    _run_force_controller(controller, _antipodal(), duration=10.0001 * controller.period)
    assert controller.num_solves == 10
    assert len(built) == 1


unit_vectors = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_fingers": 0}, "num_fingers"),
        ({"num_fingers": 2.0}, "num_fingers"),
        ({"object_mass": -1.0}, "object_mass"),
        ({"friction": float("nan")}, "friction"),
        ({"period": 0.0}, "period"),
        ({"min_force": 10.0, "max_force": 5.0}, "max_force"),
        ({"initial_force": [1.0, 2.0, 3.0]}, "initial_force"),
        ({"cone": "round"}, "cone"),
        ({"margin": -0.1}, "margin"),
    ],
)
def test_force_controller_rejects_bad_input(kwargs, match):
    with pytest.raises(GraspInputError, match=match):
        _force_controller(**kwargs)


# ------------------------------------------------------------------------ ResidualGraspController


def _residual_controller(targets, **kwargs):
    from drake_grasp.geometry.box import Box
    from drake_grasp.sim.residual_controller import ResidualGraspController

    return ResidualGraspController(Box([2 * HALF] * 3), targets, **kwargs)


ADJACENT = np.array([[HALF, 0.01, 0.0], [0.0, -HALF, 0.0]])  # not force closure


def test_residual_controller_one_step_per_period():
    """k periodic updates equal k direct ContactPositionController.step calls, and the
    outputs are the gripper command of the current targets at the fixed object pose."""
    geometry = ParallelJawGeometry(p_PF=(0.0, 0.0, -0.09))
    controller = _residual_controller(ADJACENT, period=0.02, geometry=geometry)
    names = [controller.get_output_port(i).get_name() for i in range(5)]
    assert names == ["contact_targets", "gripper_pose", "finger_opening", "converged", "residuals"]
    context = controller.CreateDefaultContext()
    X_WO = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.4, 0.0, 0.03])
    controller.get_object_pose_input_port().FixValue(context, AbstractValue.Make(X_WO))
    np.testing.assert_allclose(
        controller.get_contact_targets_output_port().Eval(context), ADJACENT.ravel()
    )
    assert np.isnan(controller.get_residuals_output_port().Eval(context)).all()

    simulator = Simulator(controller, context)
    reference = controller.controller
    x, lam = ADJACENT.copy(), reference.initial_step_size(ADJACENT)
    for k in range(1, 3):
        simulator.AdvanceTo(k * 0.02 + 1e-6)
        step = reference.step(x, lam)
        x, lam = step.positions, step.next_step_size
        np.testing.assert_array_equal(controller.targets(context), x)
        assert controller.num_updates(context) == k
        np.testing.assert_allclose(
            controller.get_residuals_output_port().Eval(context),
            [step.force_residual, step.moment_residual],
        )
        assert controller.phase(context) == step.phase
    pose, opening = gripper_command_from_targets(X_WO, x, geometry)
    np.testing.assert_array_equal(controller.get_gripper_pose_output_port().Eval(context), pose)
    np.testing.assert_array_equal(
        controller.get_finger_opening_output_port().Eval(context), [opening]
    )


def test_residual_controller_converges_to_antipodal_and_holds():
    """From adjacent faces (force residual |n1 + n2|^2 / 2 = 1) to an antipodal grasp:
    opposite normals (eps_f = 0) on the line through both contacts (eps_tau = 0)."""
    from drake_grasp.geometry.box import Box

    controller = _residual_controller(ADJACENT)
    context = controller.CreateDefaultContext()
    controller.get_object_pose_input_port().FixValue(context, AbstractValue.Make(RigidTransform()))
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(20 * controller.period + 1e-6)
    assert controller.get_converged_output_port().Eval(context)[0] == 1.0
    updates = controller.num_updates(context)
    assert updates < 20  # it stopped stepping once converged
    x = controller.targets(context)
    normals = Box([2 * HALF] * 3).normal(x)
    np.testing.assert_allclose(normals[0] + normals[1], 0.0, atol=1e-12)
    d = x[0] - x[1]
    np.testing.assert_allclose(np.cross(d, normals[0]), 0.0, atol=1e-9)
    force_residual, moment_residual = controller.get_residuals_output_port().Eval(context)
    assert force_residual <= 1e-12 and moment_residual <= 1e-12
    _, opening = gripper_command_from_targets(RigidTransform(), x)
    assert opening == pytest.approx(2 * HALF)
    # restart from new targets
    controller.SetTargets(context, ADJACENT)
    assert controller.get_converged_output_port().Eval(context)[0] == 0.0
    np.testing.assert_array_equal(controller.targets(context), ADJACENT)


def test_residual_controller_projects_and_validates():
    off_surface = ADJACENT * 1.2  # outside the box
    controller = _residual_controller(off_surface)
    context = controller.CreateDefaultContext()
    x = controller.targets(context)
    from drake_grasp.geometry.box import Box

    np.testing.assert_allclose(Box([2 * HALF] * 3).signed_distance(x), 0.0, atol=1e-12)
    with pytest.raises(GraspInputError, match="initial_targets"):
        _residual_controller(np.zeros((3, 3)))
    with pytest.raises(GraspInputError, match="period"):
        _residual_controller(ADJACENT, period=-1.0)
    with pytest.raises(GraspInputError, match="geometry"):
        _residual_controller(ADJACENT, geometry=(0, 0, -0.1))
    with pytest.raises(GraspInputError, match="controller"):
        _residual_controller(ADJACENT, controller="psychic")
    with pytest.raises(GraspInputError, match="learning_rate"):
        _residual_controller(ADJACENT, learning_rate=0.1)


# ------------------------------------------------------------------------ closed loop (physics)

R_PAD = 0.004  # three small spheres per finger pad: a flat face cannot pivot on them


def _pinch_sdf() -> str:
    friction = f"<drake:mu_static>{MU}</drake:mu_static><drake:mu_dynamic>{MU}</drake:mu_dynamic>"
    proximity = f"<drake:proximity_properties>{friction}</drake:proximity_properties>"

    def finger(name, side):
        y = side * (HALF + R_PAD)
        pads = "".join(
            f'<collision name="c{k}"><pose>{x} {y} {z} 0 0 0</pose><geometry><sphere>'
            f"<radius>{R_PAD}</radius></sphere></geometry>{proximity}</collision>"
            for k, (x, z) in enumerate([(0.012, 0.008), (-0.012, 0.008), (0.0, -0.012)])
        )
        return f"""<link name="{name}"><inertial><mass>0.05</mass><inertia><ixx>1e-5</ixx>
          <iyy>1e-5</iyy><izz>1e-5</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>
          </inertial>{pads}</link>
          <joint name="{name}_slide" type="prismatic"><parent>world</parent><child>{name}</child>
          <axis><xyz>0 1 0</xyz><limit><effort>1000</effort></limit>
          <dynamics><damping>5</damping></dynamics></axis></joint>"""

    inertia = MASS * (2 * HALF) ** 2 / 6
    return f"""<?xml version="1.0"?><sdf version="1.7" xmlns:drake="http://drake.mit.edu">
      <model name="pinch"><link name="cube"><inertial><mass>{MASS}</mass><inertia>
      <ixx>{inertia}</ixx><iyy>{inertia}</iyy><izz>{inertia}</izz><ixy>0</ixy><ixz>0</ixz>
      <iyz>0</iyz></inertia></inertial><collision name="c"><geometry><box>
      <size>{2 * HALF} {2 * HALF} {2 * HALF}</size></box></geometry>{proximity}</collision>
      </link>{finger("left", 1)}{finger("right", -1)}</model></sdf>"""


def _pinch(controller_friction):
    """A free 2 kg cube (mu = 0.33) pinched in mid-air between two force-actuated fingers on
    horizontal prismatic joints; sensor -> GraspForceController -> finger actuation."""
    from pydrake.systems.primitives import MatrixGain

    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    Parser(plant).AddModelsFromString(_pinch_sdf(), "sdf")
    plant.Finalize()
    cube = plant.GetBodyByName("cube")
    fingers = [[plant.GetBodyByName("left")], [plant.GetBodyByName("right")]]
    sensor = builder.AddSystem(FingerContactSensor(plant, cube, fingers))
    controller = builder.AddSystem(
        _force_controller(friction=controller_friction, torsional_friction=0.0, initial_force=25.0)
    )
    # the left finger pushes along -y (its joint axis is +y), the right one along +y
    push = builder.AddSystem(MatrixGain(np.diag([-1.0, 1.0])))
    builder.Connect(plant.get_contact_results_output_port(), sensor.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("state"))
    builder.Connect(
        sensor.GetOutputPort("finger_contacts"), controller.GetInputPort("finger_contacts")
    )
    builder.Connect(sensor.GetOutputPort("object_pose"), controller.GetInputPort("object_pose"))
    builder.Connect(controller.GetOutputPort("finger_force"), push.get_input_port())
    builder.Connect(push.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()

    def height():
        return plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(root), cube).translation()[2]

    def read(port_owner, name):
        return port_owner.GetOutputPort(name).Eval(port_owner.GetMyContextFromRoot(root))

    return (
        simulator,
        height,
        lambda name: read(controller, name),
        lambda: read(sensor, "finger_normal_forces"),
    )


@pytest.mark.slow
def test_closed_loop_force_controller_holds_with_minimal_force():
    """The controller raises the squeeze from 25 N (too little) to 1.08 f* within one period
    and the cube is held: no slip over the last 0.25 s, measured forces = command within 5 %."""
    simulator, height, controller_output, measured = _pinch(MU)
    simulator.AdvanceTo(0.15)
    z_start = height()
    np.testing.assert_allclose(controller_output("optimal_force"), [F_STAR] * 2, rtol=1e-3)
    simulator.AdvanceTo(0.4)
    assert abs(height() - z_start) < 1e-4
    assert height() > -1e-3  # it slipped less than a millimetre while the force rose
    command = controller_output("finger_force")
    np.testing.assert_allclose(command, [1.08 * F_STAR] * 2, rtol=1e-3)
    np.testing.assert_allclose(measured(), command, rtol=0.05)
    assert controller_output("solve_ok")[0] == 1.0


@pytest.mark.slow
def test_closed_loop_force_controller_too_little_force_drops():
    """A controller that believes mu is 0.33 / 0.85 commands 0.85 x 1.08 f* = 0.918 f*: the
    cube slides out of the grasp (falls more than 2 cm in 0.4 s)."""
    simulator, height, controller_output, _ = _pinch(MU / 0.85)
    simulator.AdvanceTo(0.4)
    assert height() < -0.02
    # contact is lost: solve_ok drops and the last good command is held
    assert controller_output("solve_ok")[0] == 0.0
    np.testing.assert_allclose(controller_output("finger_force"), [0.85 * 1.08 * F_STAR] * 2)
