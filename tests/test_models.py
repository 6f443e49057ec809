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
