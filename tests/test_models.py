"""The SDF models: they load by package URL, carry the documented physics, ship in the wheel."""

import itertools
import logging
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Convex, Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import CalcSpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.hands import load_hand
from drake_grasp.model_io.packages import configure_parser, models_directory
from drake_grasp.objects.load import load_object
from drake_grasp.objects.registry import REGISTERED
from drake_grasp.sim.scene import (
    TABLE_URL,
    SceneConfig,
    build_scene,
)

REPO = Path(__file__).resolve().parents[1]
HAND = load_hand("parallel_jaw")
GRIPPER_URL = HAND.model_url
OBJECT_URLS = {name: entry.model_url for name, entry in REGISTERED.items()}
FINGER_JOINTS, FINGER_TRAVEL = HAND.finger_joints, HAND.finger_travel
URLS = [GRIPPER_URL, TABLE_URL, *OBJECT_URLS.values()]


def load(*urls):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"), builder
    )
    parser = configure_parser(Parser(plant))
    instances = [parser.AddModels(url=url)[0] for url in urls]
    plant.Finalize()
    return builder, plant, scene_graph, instances


def proximity_values(plant, scene_graph, body):
    inspector = scene_graph.model_inspector()
    values = []
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        props = inspector.GetProperties(geometry_id, Role.kProximity)
        friction = props.GetProperty("material", "coulomb_friction")
        values.append(
            (
                friction.static_friction(),
                friction.dynamic_friction(),
                props.GetProperty("material", "point_contact_stiffness"),
            )
        )
    return values


@pytest.mark.parametrize("url", URLS)
def test_every_model_loads_by_package_url_without_warnings(url, caplog):
    with caplog.at_level(logging.WARNING):
        load(url)
    assert [r for r in caplog.records if r.levelno >= logging.WARNING] == []


def test_cube_mass_inertia_and_friction():
    _, plant, scene_graph, _ = load(OBJECT_URLS["cube"])
    body = plant.GetBodyByName("cube")
    inertia = body.default_spatial_inertia()
    assert inertia.get_mass() == pytest.approx(2.0)
    # Solid cube: I = m a^2 / 6 about every axis through the centre.
    np.testing.assert_allclose(
        inertia.CalcRotationalInertia().CopyToFullMatrix3(),
        np.eye(3) * 2.0 * 0.05**2 / 6,
        rtol=1e-6,
    )
    np.testing.assert_allclose(inertia.get_com(), 0.0, atol=1e-12)
    for mu_s, mu_d, _ in proximity_values(plant, scene_graph, body):
        assert (mu_s, mu_d) == (0.33, 0.33)


def test_cube_box_and_feet_geometry():
    _, plant, scene_graph, _ = load(OBJECT_URLS["cube"])
    inspector = scene_graph.model_inspector()
    ids = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("cube"))
    boxes = [inspector.GetShape(i) for i in ids if type(inspector.GetShape(i)).__name__ == "Box"]
    # The registry's shape (what the controllers use) is the SDF's collision box.
    assert len(boxes) == 1 and np.allclose(boxes[0].size(), load_object("cube").shape.size)
    feet = [i for i in ids if type(inspector.GetShape(i)).__name__ == "Sphere"]
    # Eight corner feet whose lowest points stand 0.5 mm below the box's faces.
    corners = np.array([inspector.GetPoseInFrame(i).translation() for i in feet])
    radius = inspector.GetShape(feet[0]).radius()
    np.testing.assert_allclose(np.abs(corners) + radius, 0.0255, atol=1e-9)
    assert {tuple(np.sign(c)) for c in corners} == set(itertools.product((-1.0, 1.0), repeat=3))


def test_hexagonal_prism_matches_the_shape_model():
    _, plant, scene_graph, _ = load(OBJECT_URLS["hexagonal_prism"])
    body = plant.GetBodyByName("hexagonal_prism")
    shape = load_object("hexagonal_prism").shape  # the registry's shape is the SDF's hull
    assert isinstance(shape, ConvexPolyhedron)
    obj = models_directory() / "hexagonal_prism.obj"
    vertices = np.array(
        [
            [float(v) for v in line.split()[1:]]
            for line in obj.read_text().splitlines()
            if line.startswith("v ")
        ]
    )
    assert {tuple(v) for v in np.round(vertices, 7)} == {
        tuple(v) for v in np.round(shape.vertices, 7)
    }
    inertia = body.default_spatial_inertia()
    assert inertia.get_mass() == pytest.approx(1.0)
    # Independent: Drake's mesh integration of the hull at the density m / V.
    volume = 0.0004142135623730951  # hexagon area (2 s (R + c)) x length 0.1, by hand below
    s, c, R = shape.vertices[0][0], abs(shape.vertices[0][2]), 0.05
    assert 2 * s * (R + c) * 0.1 == pytest.approx(volume)
    reference = CalcSpatialInertia(Convex(str(obj)), 1.0 / volume)
    np.testing.assert_allclose(
        inertia.CalcRotationalInertia().CopyToFullMatrix3(),
        reference.CalcRotationalInertia().CopyToFullMatrix3(),
        rtol=1e-4,
        atol=1e-12,
    )
    for mu_s, mu_d, _ in proximity_values(plant, scene_graph, body):
        assert (mu_s, mu_d) == (0.33, 0.33)


def test_gripper_actuators_limits_and_pads():
    _, plant, scene_graph, (gripper,) = load(GRIPPER_URL)
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(gripper)]
    names = [a.name() for a in actuators]
    # Exactly one actuator per joint (created by the SDF parser), in the order of q; the palm
    # is free in the file (the scene adds its carriage).
    assert names == [*FINGER_JOINTS]
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(gripper)]
    movable = [j for j in joints if j.num_positions() == 1]
    assert [j.name() for j in sorted(movable, key=lambda j: j.position_start())] == names
    assert [a.has_controller() for a in actuators] == [False] * 2
    for side in ("left", "right"):
        joint = plant.GetJointByName(f"{side}_finger_joint")
        assert joint.position_lower_limits()[0] == 0.0
        assert joint.position_upper_limits()[0] == FINGER_TRAVEL == 0.04
        pads = proximity_values(plant, scene_graph, plant.GetBodyByName(f"{side}_finger"))
        assert len(pads) == 4  # 2 x 2 point-contact spheres
        assert all((mu_s, mu_d) == (0.33, 0.33) for mu_s, mu_d, _ in pads)
    assert plant.GetCollisionGeometriesForBody(plant.GetBodyByName("palm")) == []


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(OBJECT_URLS))
def test_smoke_every_model_simulates_half_a_second_at_rest(name, caplog):
    with caplog.at_level(logging.WARNING):
        scene = build_scene(SceneConfig(object=name))
        simulator = Simulator(scene.diagram)
        root = simulator.get_mutable_context()
        plant_context = scene.plant.GetMyMutableContextFromRoot(root)
        q0 = np.zeros(scene.plant.num_positions(scene.gripper))
        q0[scene.palm_positions[:3]] = [0.0, 0.3, 0.3]  # gripper parked away, open
        q0[scene.finger_positions] = 0.04
        scene.plant.SetPositions(plant_context, scene.gripper, q0)
        scene.driver.hold(root, q0[scene.palm_positions], 0.04)
        X0 = scene.plant.EvalBodyPoseInWorld(plant_context, scene.object_body)
        simulator.AdvanceTo(0.5)
        X1 = scene.plant.EvalBodyPoseInWorld(plant_context, scene.object_body)
    assert [r for r in caplog.records if r.levelno >= logging.WARNING] == []
    # Resting on its foot spheres: it settles by the contact compliance only (< 0.1 mm).
    assert np.linalg.norm(X1.translation() - X0.translation()) < 1e-4
    assert (X0.rotation().inverse() @ X1.rotation()).ToAngleAxis().angle() < 1e-3
    np.testing.assert_allclose(
        scene.plant.GetPositions(plant_context, scene.gripper), q0, atol=1e-4
    )


@pytest.mark.slow
def test_models_ship_in_the_wheel_and_load_from_an_install(tmp_path):
    wheel_dir, target = tmp_path / "wheel", tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(REPO), "-w", str(wheel_dir), "--no-deps", "-q"],
        capture_output=True,
        text=True,
    )
    if build.returncode != 0 and "No matching distribution found for setuptools" in build.stderr:
        pytest.skip("pip cannot fetch the build backend (offline): " + build.stderr[-200:])
    assert build.returncode == 0, build.stderr
    (wheel,) = wheel_dir.glob("drake_grasp-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for model in (
        "package.xml",
        "cube.sdf",
        "hexagonal_prism.sdf",
        "hexagonal_prism.obj",
        "table.sdf",
        "parallel_jaw_gripper.sdf",
        "three_finger_gripper.sdf",
        "README_three_finger_gripper.md",
    ):
        assert f"drake_grasp/models/{model}" in names
    zipfile.ZipFile(wheel).extractall(target)
    code = (
        "import drake_grasp, drake_grasp.model_io.packages as s\n"
        "from pydrake.multibody.parsing import Parser\n"
        "from pydrake.multibody.plant import MultibodyPlant\n"
        "plant = MultibodyPlant(0.001)\n"
        "p = s.configure_parser(Parser(plant))\n"
        "p.AddModels(url='package://drake_grasp/cube.sdf')\n"
        "print(drake_grasp.__file__); print(p.package_map().GetPath('drake_grasp'))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run(
        [sys.executable, "-c", code],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    ).stdout.split()
    assert out[0].startswith(str(target)) and out[1].startswith(str(target))


# ------------------------------------------------------------------------- the Panda hand

FRANKA = REPO.parent / "shared" / "franka_ros_description"
PANDA_DIR = REPO / "models" / "franka_panda_hand"
PANDA_SDFS = ("panda_hand.sdf", "panda_hand_hydroelastic.sdf")


def _franka_xacro():
    """(boxes {link: [(comment, xyz, rpy, size)]}, joints {name: element}) of Franka's own
    franka_hand.xacro (``${pi/6}`` evaluated), read independently of models/make_sdf.py."""
    import math
    import xml.etree.ElementTree as ET

    root = ET.parse(FRANKA / "robots" / "common" / "franka_hand.xacro").getroot()
    macro = root[0]

    def numbers(text):
        return [float(eval(v.strip("${}"), {"pi": math.pi})) for v in text.split()]

    boxes = {}
    for link in macro.iter("link"):
        name = link.get("name").replace("${arm_id}", "panda")
        rows = []
        for item in link.iter("collision"):
            origin = item.find("origin")
            size = item.find("geometry/box").get("size")
            rows.append((numbers(origin.get("xyz")), numbers(origin.get("rpy")), numbers(size)))
        if rows:
            boxes[name] = rows
    joints = {
        j.get("name").replace("${arm_id}", "panda"): j
        for j in macro.iter("joint")
        if j.get("type") == "prismatic"
    }
    return boxes, joints


@pytest.mark.parametrize("filename", PANDA_SDFS)
def test_panda_model_carries_franka_numbers(filename):
    """Every finger box, joint and mass of the SDF against Franka's xacro and inertial.yaml
    (read here, not from make_sdf.py); the palm OBJ has hand.stl's vertices."""
    import trimesh
    import yaml

    from drake_grasp.model_io.sdf import read_sdf

    if not FRANKA.is_dir():
        pytest.skip("no ../shared/franka_ros_description")
    boxes, joints = _franka_xacro()
    facts = read_sdf(PANDA_DIR / filename)
    for link, rows in boxes.items():
        collisions = {g.name: g for g in facts.link(link).collisions}
        names = ("screw_mount", "carriage_sledge", "diagonal_finger", "rubber_tip")
        for name, (xyz, rpy, size) in zip(names, rows):
            geometry = collisions[name]
            if name == "rubber_tip" and filename == "panda_hand.sdf":
                # recessed 0.5 mm behind the point pads; its outer face where Franka's is
                side = np.sign(xyz[1])
                outer = abs(geometry.pose[1]) + geometry.size[1] / 2
                assert outer == pytest.approx(abs(xyz[1]) + size[1] / 2, abs=1e-12)
                assert geometry.size[1] == pytest.approx(size[1] - 0.5e-3)
                pads = [g for g in facts.link(link).collisions if g.kind == "sphere"]
                assert len(pads) == 25  # make_sdf.PAD_GRID = 5: a 5 x 5 grid
                inner = [side * g.pose[1] - g.radius for g in pads]
                np.testing.assert_allclose(inner, abs(xyz[1]) - size[1] / 2, atol=1e-12)
                z = sorted({round(g.pose[2], 9) for g in pads})
                assert z[0] - 1e-3 == pytest.approx(xyz[2] - size[2] / 2)
                assert z[-1] + 1e-3 == pytest.approx(xyz[2] + size[2] / 2)
                continue
            np.testing.assert_allclose(geometry.pose[:3], xyz, atol=1e-12)
            np.testing.assert_allclose(geometry.pose[3:], rpy, atol=1e-9)
            np.testing.assert_allclose(geometry.size, size, atol=1e-12)
    for name, joint in joints.items():
        fact = facts.joint(name)
        limit = joint.find("limit")
        assert (fact.lower, fact.upper) == (float(limit.get("lower")), float(limit.get("upper")))
        assert fact.axis == tuple(float(v) for v in joint.find("axis").get("xyz").split())
        assert fact.child == joint.find("child").get("link").replace("${arm_id}", "panda")
        z = float(joint.find("origin").get("xyz").split()[2])
        assert facts.link(fact.child).pose[2] == pytest.approx(z)
        assert fact.effort == 70.0  # the data sheet's continuous force (README_panda.md)
    inertial = yaml.safe_load((FRANKA / "robots" / "common" / "inertial.yaml").read_text())
    for link, key in (("panda_hand", "hand"), ("panda_leftfinger", "leftfinger")):
        entry, fact = inertial[key], facts.link(link)
        assert fact.mass == entry["mass"]
        np.testing.assert_allclose(
            np.diag(fact.inertia), [entry["inertia"][k] for k in ("xx", "yy", "zz")]
        )
        np.testing.assert_allclose(fact.center_of_mass, numbers_of(entry["origin"]["xyz"]))
    stl = trimesh.load(FRANKA / "meshes" / "collision" / "hand.stl", force="mesh")
    obj = trimesh.load(PANDA_DIR / "hand.obj", force="mesh")
    np.testing.assert_allclose(
        np.unique(np.round(obj.vertices, 7), axis=0),
        np.unique(np.round(stl.vertices, 7), axis=0),
        atol=1e-7,
    )


def numbers_of(text) -> list[float]:
    return [float(v) for v in str(text).split()]


def test_panda_description_is_read_from_the_model():
    """70 N and 0-0.04 m per finger, both joints opening with growing q, the grasp centre at
    the pads' centre z = 0.0584 + 0.04525 m, the pad face 0.02 mm past the axis at q = 0
    (7.58 - 15.2 / 2 mm), ACRONYM's frame R_z(-90 deg); the hydroelastic hand alike."""
    from drake_grasp.errors import GraspInputError
    from drake_grasp.hands.panda import PandaHand

    for name, pads in (("panda", "points"), ("panda_hydroelastic", "hydroelastic")):
        hand = load_hand(name)
        assert hand.name == name and hand.pad_model == pads
        assert hand.hydroelastic_pads() == (pads == "hydroelastic")
        assert hand.max_force == 70.0 and hand.finger_travel == 0.04
        assert list(hand.signs()) == [1.0, 1.0]
        assert hand.opening_axes == ((0.0, 1.0, 0.0), (0.0, -1.0, 0.0))
        np.testing.assert_allclose(hand.grasp_centre_H(), [0.0, 0.0, 0.0584 + 0.04525])
        assert hand.pad_face_offset == pytest.approx(7.58e-3 - 7.6e-3, abs=1e-12)
        with pytest.raises(GraspInputError, match=r"exceeds the panda\w* finger force limit 70 N"):
            hand.check_squeeze(75.0)
        X_HA = hand.pose_conventions["acronym"]
        np.testing.assert_allclose(X_HA[:3, 0], [0, -1, 0])  # A_x = -H_y (closing)
        np.testing.assert_allclose(X_HA[:3, 2], [0, 0, 1])  # A_z = H_z (approach)
    assert not load_hand("parallel_jaw").hydroelastic_pads()
    with pytest.raises(GraspInputError, match="unknown Panda pad_model 'foam'"):
        PandaHand.from_model(pad_model="foam")


def _pads_on_cube(hand_name: str, press: float):
    """Contact surfaces and point pairs of the open Panda whose pads press ``press`` [m] into
    the y faces of the 5 cm cube centred at the grasp centre (the hand welded to the world, the
    cube free at the origin)."""
    from pydrake.geometry import HydroelasticContactRepresentation
    from pydrake.math import RigidTransform

    from drake_grasp.sim.scene import set_rigid_hydroelastic

    hand = load_hand(hand_name)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    parser = configure_parser(Parser(plant))
    (gripper,) = parser.AddModels(url=hand.model_url)
    (cube,) = parser.AddModels(url=OBJECT_URLS["cube"])
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("panda_hand", gripper),
        RigidTransform([0.0, 0.0, -hand.grasp_centre_H()[2]]),
    )
    if hand.hydroelastic_pads():
        set_rigid_hydroelastic(plant, scene_graph, [plant.GetBodyByName("cube", cube)])
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    q = 0.025 - press - hand.pad_face_offset
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, gripper, [q, q])
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("cube", cube), RigidTransform())
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    return query.ComputeContactSurfacesWithFallback(HydroelasticContactRepresentation.kPolygon)


def test_panda_point_pads_touch_a_flat_face_with_every_sphere():
    """Pressed 0.3 mm into the cube's faces: the 5 x 5 spheres of each pad (their innermost
    points on the tip's face) are the only contacts, each 0.3 mm deep; the recessed tip box
    (0.5 mm behind) and the palm (z <= 0.066 m, the cube from 0.0787 m) do not touch."""
    surfaces, pairs = _pads_on_cube("panda", 3e-4)
    assert len(surfaces) == 0
    assert len(pairs) == 2 * 25
    np.testing.assert_allclose([p.depth for p in pairs], 3e-4, atol=1e-9)


def test_panda_hydroelastic_pads_meet_the_cube_in_two_patches():
    """The compliant tip boxes against the (rigid hydroelastic) cube: one contact surface per
    pad, as wide as the tip's 17.5 x 18.5 mm face (the cube's face is larger)."""
    surfaces, pairs = _pads_on_cube("panda_hydroelastic", 3e-4)
    assert len(surfaces) == 2 and len(pairs) == 0
    for surface in surfaces:
        assert surface.total_area() == pytest.approx(17.5e-3 * 18.5e-3, rel=0.02)


@pytest.mark.parametrize("filename", PANDA_SDFS)
def test_panda_fingers_are_coupled_as_franka_mimics_them(filename):
    """panda_finger_joint2 mimics panda_finger_joint1 (the xacro's <mimic>): one coupler
    constraint q2 = 1 q1 + 0 in the plant, each finger keeping its own actuator."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"), builder
    )
    (hand,) = configure_parser(Parser(plant)).AddModels(str(PANDA_DIR / filename))
    plant.Finalize()
    assert plant.num_constraints() == 1 and len(plant.GetConstraintIds()) == 1
    assert plant.num_actuators(hand) == 2
