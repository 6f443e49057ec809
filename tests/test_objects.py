"""Objects and hands as data: one description each, read from the model files, overrides that
reach the optimiser and the simulated physics alike."""

import numpy as np
import pytest

from drake_grasp import GraspObject, load_object
from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.model_files import read_sdf, resolve_url

G = 9.81


def test_registered_objects_carry_the_model_files_facts():
    cube = load_object("cube")
    # models/cube.sdf: <mass>2.0</mass>, mu 0.33 on every geometry; gamma = 0.2 (thesis).
    assert (cube.mass, cube.friction, cube.torsional_friction) == (2.0, 0.33, 0.2)
    np.testing.assert_array_equal(cube.shape.size, [0.05, 0.05, 0.05])
    np.testing.assert_array_equal(cube.center_of_mass, [0.0, 0.0, 0.0])
    assert cube.model_url == "package://drake_grasp/cube.sdf" and cube.rest_pose[2] == 0.0255
    prism = load_object("hexagonal_prism")
    assert (prism.mass, prism.friction, prism.grasp_yaw) == (1.0, 0.33, pytest.approx(np.pi / 2))
    # Standing on its end (roll 90 deg): O's y is vertical, so the weight is along -y of O.
    np.testing.assert_allclose(prism.weight_wrench(), [0, -G, 0, 0, 0, 0], atol=1e-15)


def test_overrides_replace_the_facts_and_the_bound_follows():
    cube = load_object("cube", friction=0.5, mass=1.0, torsional_friction=0.01)
    assert (cube.mass, cube.friction, cube.torsional_friction) == (1.0, 0.5, 0.01)
    assert cube.two_finger_bound() == pytest.approx(1.0 * G / (2 * 0.5))
    np.testing.assert_allclose(cube.weight_wrench(), [0, 0, -G, 0, 0, 0])
    assert load_object(cube) is cube  # a description passes through unchanged
    assert load_object(cube, mass=3.0).mass == 3.0


@pytest.mark.parametrize(
    ("call", "word"),
    [
        (lambda: load_object("mug"), "mug"),
        (lambda: load_object("cube", mass=-2.0), "mass"),
        (lambda: load_object("cube", friction=0.0), "friction"),
        (lambda: load_object("cube", friction=float("nan")), "friction"),
        (lambda: load_object("cube", scale=0.001), "scale"),
        (lambda: load_hand("claw"), "claw"),
    ],
)
def test_bad_objects_and_hands_raise_naming_the_value(call, word):
    with pytest.raises(GraspInputError, match=word):
        call()


def test_graspobject_validates_its_fields():
    with pytest.raises(GraspInputError, match="center_of_mass"):
        GraspObject("x", None, 1.0, [0, 0], 0.3, 0.0, "u", "b", (0,) * 6)


def test_parallel_jaw_limits_are_the_sdf_joint_limits():
    hand = load_hand("parallel_jaw")
    facts = read_sdf(hand.model_url)
    joint = facts.joint("left_finger_joint")
    assert (hand.finger_travel, hand.max_force) == (joint.upper, joint.effort) == (0.04, 200.0)
    assert hand.finger_length == 0.1 and hand.p_PF == (0.0, 0.0, -0.1)
    assert hand.check_squeeze(200.0) == 200.0
    with pytest.raises(GraspInputError, match="limit 200 N"):
        hand.check_squeeze(500.0)
    np.testing.assert_allclose(
        hand.palm_pose_for_midpoint([0.1, 0.2, 0.3], 0.4), [0.1, 0.2, 0.4, 0.4]
    )


def test_package_urls_resolve_or_name_the_problem(monkeypatch, tmp_path):
    assert resolve_url("package://drake_grasp/cube.sdf").name == "cube.sdf"
    with pytest.raises(GraspInputError, match="unknown package 'nope'"):
        resolve_url("package://nope/x.sdf")
    with pytest.raises(GraspInputError, match="not found"):
        resolve_url("package://drake_grasp/missing.sdf")
    monkeypatch.delenv("DRAKE_MODELS_PATH", raising=False)
    with pytest.raises(GraspInputError, match="DRAKE_MODELS_PATH"):
        resolve_url("package://drake_models/ycb/006_mustard_bottle.sdf")
    monkeypatch.setenv("DRAKE_MODELS_PATH", str(tmp_path))
    with pytest.raises(GraspInputError, match=r"package\.xml"):
        resolve_url("package://drake_models/ycb/006_mustard_bottle.sdf")


def test_drake_models_resolve_from_the_offline_folder(drake_models_path):
    path = resolve_url("package://drake_models/ycb/006_mustard_bottle.sdf")
    assert path.is_file() and path.is_relative_to(drake_models_path)


def test_scene_sets_the_descriptions_friction_and_mass():
    """The simulated pair's mu is the description's: set on the object AND on the pads (Drake
    combines 2 mu1 mu2 / (mu1 + mu2)); the object's mass parameter is the description's."""
    from pydrake.geometry import Role

    from drake_grasp.sim.scene import SceneConfig, build_scene

    scene = build_scene(SceneConfig(friction=0.5, mass=1.25))
    inspector = scene.scene_graph.model_inspector()
    for body in [scene.object_body, *scene.finger_bodies]:
        for geometry in scene.plant.GetCollisionGeometriesForBody(body):
            friction = inspector.GetProperties(geometry, Role.kProximity).GetProperty(
                "material", "coulomb_friction"
            )
            assert (friction.static_friction(), friction.dynamic_friction()) == (0.5, 0.5)
    root = scene.diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyContextFromRoot(root)
    assert scene.object_body.get_mass(plant_context) == 2.0  # the SDF's, until applied
    scene.apply_parameters(root)
    assert scene.object_body.get_mass(plant_context) == 1.25
    inertia = scene.object_body.CalcSpatialInertiaInBodyFrame(plant_context)
    # Uniform density: I = m a^2 / 6 for the 5 cm cube.
    assert inertia.CalcRotationalInertia().get_moments()[0] == pytest.approx(1.25 * 0.05**2 / 6)


@pytest.mark.slow
@pytest.mark.parametrize(("friction", "mass"), [(0.5, None), (None, 1.0)])
def test_overrides_move_the_simulated_hold_drop_bracket(friction, mass):
    """m g / (2 mu): 21.2 N holds and 17.7 N drops at mu 0.5 (2 kg); 16.1 N holds and 13.4 N
    drops for a 1 kg cube at mu 0.33 (the bound is taken from the overridden description)."""
    from drake_grasp.sim.trial import GraspTrial, run_grasp_trial

    bound = load_object("cube", friction=friction, mass=mass).two_finger_bound()
    expected = {0.5: 2.0 * G / 1.0, None: 1.0 * G / 0.66}[friction]
    assert bound == pytest.approx(expected)
    held = run_grasp_trial(GraspTrial(friction=friction, mass=mass, squeeze_force=1.08 * bound))
    dropped = run_grasp_trial(GraspTrial(friction=friction, mass=mass, squeeze_force=0.90 * bound))
    assert held.status == dropped.status == "ok"
    assert held.held and not dropped.held
    np.testing.assert_allclose(held.normal_forces, 1.08 * bound, rtol=1e-4)


@pytest.mark.slow
def test_cli_run_with_friction_half_gives_the_bound_and_holds(tmp_path):
    """drake-grasp run --friction 0.5: the combined optimum is m g / (2 mu) = 19.62 N per
    finger on the optimised (centred) contacts, and the simulated combined trial holds."""
    import pandas as pd

    from drake_grasp.cli import main

    out = tmp_path / "run"
    assert (
        main(["run", "--grasps", "1", "--friction", "0.5", "--workers", "1", "--out", str(out)])
        == 0
    )
    row = pd.read_parquet(out / "results.parquet").iloc[0]
    assert row["status"] == "ok"
    assert row["normal_force_combined"] == pytest.approx(2.0 * G / (2 * 0.5), rel=1e-3)
    assert bool(row["held_combined"])
    assert row["applied_force_combined"] == pytest.approx(1.08 * 19.62, rel=2e-3)
