"""Objects and hands as data: one description each, read from the model files, overrides that
reach the optimiser and the simulated physics alike."""

import numpy as np
import pytest

from drake_grasp import GraspObject, load_object
from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.model_io.packages import resolve_url
from drake_grasp.model_io.sdf import read_sdf

G = 9.81


def test_registered_objects_carry_the_facts_of_their_model_file():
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
        hand.palm_pose_for_midpoint([0.1, 0.2, 0.3], 0.4), [0.1, 0.2, 0.4, 0.4, 0.0, 0.0]
    )


@pytest.mark.slow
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


@pytest.mark.slow
def test_scene_sets_the_descriptions_friction_and_mass():
    """The simulated pair's mu is the description's: set on the object AND on the pads (Drake
    combines 2 mu1 mu2 / (mu1 + mu2)); the object's mass parameter is the description's."""
    from pydrake.geometry import Role

    from drake_grasp.sim.scene import SceneConfig
    from drake_grasp.trials import build_scene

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
    from drake_grasp import GraspTrial, run_grasp_trial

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


# ----------------------------------------------------------------------------- files


@pytest.mark.slow
def test_a_ycb_model_loads_with_its_mass_and_a_mesh_on_its_collision_box(drake_models_path):
    """Drake's mustard bottle: mass from the SDF (0.603 kg), no friction declared (the default,
    said so), the visual glTF mesh (turned z-up as Drake reads glTF) lying on the collision
    box, resting on the table with its thin side across the jaw."""
    from drake_grasp.geometry.mesh import MeshShape
    from drake_grasp.model_io.facts import geometry_points

    url = "package://drake_models/ycb/006_mustard_bottle.sdf"
    bottle = load_object(url, hand=load_hand("parallel_jaw"))
    assert (bottle.mass, bottle.friction, bottle.friction_source) == (0.603, 0.5, "default")
    assert isinstance(bottle.shape, MeshShape) and bottle.model_url == url
    box = read_sdf(url).link("base_link_mustard").collisions[0]
    assert box.kind == "box"
    corners = geometry_points(box)
    mesh = bottle.shape.vertices
    # Across the bottle (x, z) the mesh's bounding box is the collision box (an inset proxy)
    # within 6 mm per side; along it (y) the mesh is longer by the cap the box leaves out.
    for axis in (0, 2):
        assert abs(mesh[:, axis].min() - corners[:, axis].min()) < 0.006
        assert abs(mesh[:, axis].max() - corners[:, axis].max()) < 0.006
    assert np.ptp(mesh[:, 1]) > np.ptp(corners[:, 1])
    assert float(bottle.shape.signed_distance(bottle.center_of_mass)) < -0.02  # inside
    # At rest the collision box touches z = 0 from above, its 0.052 m side along W's y.
    R = bottle.rest_rotation
    world = corners @ R.T + np.asarray(bottle.rest_pose[:3])
    assert world[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    assert np.ptp(world[:, 1]) == pytest.approx(0.0522, abs=1e-9)


def _block(tmp_path, size=(0.05, 0.06, 0.1), name="block.stl"):
    import trimesh

    path = tmp_path / name
    trimesh.creation.box(size).export(path)
    return path


def test_a_bare_mesh_takes_its_mass_from_the_density_and_inertia_from_the_mesh(tmp_path):
    block = load_object(_block(tmp_path), density=1000.0)
    assert block.mass == pytest.approx(1000.0 * 0.05 * 0.06 * 0.1)
    assert block.mass_properties_from == "mesh"
    m = block.mass  # solid box: I_xx = m (b^2 + c^2) / 12, ...
    expected = m / 12 * np.array([0.06**2 + 0.1**2, 0.05**2 + 0.1**2, 0.05**2 + 0.06**2])
    np.testing.assert_allclose(np.diag(block.inertia), expected, rtol=1e-6)
    np.testing.assert_allclose(block.center_of_mass, 0.0, atol=1e-12)
    # It rests on its 0.06 x 0.1 face (0.05 m tall), the 0.06 side across the jaw.
    assert block.rest_pose[2] == pytest.approx(0.025, abs=1e-9)
    assert read_sdf(block.model_url).link("block").mass == pytest.approx(m)


def test_a_rest_opening_number_rests_the_object_as_the_hand_of_that_opening(tmp_path):
    """``rest_opening`` is the number ``hand_opening(hand)`` (the jaw: 2 x 4 cm of travel less
    2 x 5 mm = 7 cm): the same rest pose as the hand. At 5.5 cm the 6 cm side no longer fits
    across the closing (W's y), so the 5 cm side does and the block stands 6 cm tall."""
    import trimesh

    from drake_grasp.objects.rest_pose import hand_opening

    path, jaw = _block(tmp_path), load_hand("parallel_jaw")
    assert hand_opening(jaw) == pytest.approx(0.07, abs=1e-15)
    by_hand = load_object(path, density=1000.0, hand=jaw)
    by_number = load_object(path, density=1000.0, rest_opening=0.07)
    assert by_number.rest_pose == by_hand.rest_pose
    corners = trimesh.creation.box((0.05, 0.06, 0.1)).vertices
    narrow = load_object(path, density=1000.0, rest_opening=0.055)
    world = corners @ narrow.rest_rotation.T
    assert np.ptp(world[:, 1]) == pytest.approx(0.05, abs=1e-9)
    assert narrow.rest_pose[2] == pytest.approx(0.03, abs=1e-6)
    for bad, word in ((0.0, "> 0"), (float("nan"), "> 0"), ("wide", "number"), (True, "number")):
        with pytest.raises(GraspInputError, match=f"rest_opening must be.*{word}"):
            load_object(path, density=1000.0, rest_opening=bad)
    with pytest.raises(GraspInputError, match="not both"):
        load_object(path, density=1000.0, hand=jaw, rest_opening=0.07)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({}, "needs mass"),
        ({"mass": 1.0, "scale": 1000.0}, "wrong units"),
        ({"mass": 1.0, "scale": -1.0}, "scale"),
    ],
)
def test_bad_mesh_objects_raise_with_the_reason(tmp_path, kwargs, word):
    with pytest.raises(GraspInputError, match=word):
        load_object(_block(tmp_path), **kwargs)


def test_unknown_files_and_missing_packages_raise(tmp_path):
    (tmp_path / "object.xyz").write_text("")
    with pytest.raises(GraspInputError, match="unknown object file type"):
        load_object(str(tmp_path / "object.xyz"))
    with pytest.raises(GraspInputError, match="not found"):
        load_object(str(tmp_path / "missing.sdf"))


@pytest.mark.slow
def test_a_bare_mesh_holds_above_the_bound_and_drops_below(tmp_path):
    """The generated model (convex-hull collision, the description's mass and friction):
    0.3 kg at mu 0.5 needs m g / (2 mu) = 2.94 N per finger."""
    from drake_grasp import GraspTrial, run_grasp_trial

    path = str(_block(tmp_path))
    block = load_object(path, mass=0.3)
    bound = block.two_finger_bound()
    assert bound == pytest.approx(0.3 * G / 1.0)
    held = run_grasp_trial(GraspTrial(object=path, mass=0.3, squeeze_force=1.08 * bound))
    dropped = run_grasp_trial(GraspTrial(object=path, mass=0.3, squeeze_force=0.90 * bound))
    assert held.held and not dropped.held


def _l_shape_file(tmp_path):
    """An L-shaped block: a 0.06 m square with a 0.03 m square notch, 0.04 m tall."""
    import trimesh

    a, b, h = 0.06, 0.03, 0.04
    outline = np.array([[0, 0], [a, 0], [a, b], [b, b], [b, a], [0, a]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]])
    mesh = trimesh.creation.extrude_triangulation(outline, triangles, h)
    path = tmp_path / "l_block.stl"
    mesh.export(path)
    return str(path), mesh


def _signed_distance_in_simulation(model_url: str, p_WQ) -> float:
    """Drake's own signed distance from Q to the simulated object (at X_WO = identity)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    Parser(plant).AddModels(url=model_url)
    plant.Finalize()
    diagram = builder.Build()
    context = scene_graph.GetMyContextFromRoot(diagram.CreateDefaultContext())
    query = scene_graph.get_query_output_port().Eval(context)
    return min(d.distance for d in query.ComputeSignedDistanceToPoint(np.asarray(p_WQ), 1.0))


@pytest.mark.slow
def test_a_non_convex_mesh_collides_as_its_convex_decomposition(tmp_path):
    """Q = (0.04, 0.04, 0.02) in the L's notch: 0.01 m from the L (its faces x = 0.03 and
    y = 0.03), but 0.01 / sqrt(2) inside the convex hull (the face x + y = 0.09)."""
    import trimesh

    path, mesh = _l_shape_file(tmp_path)
    p_OQ = np.array([0.04, 0.04, 0.02]) - mesh.center_mass  # O: the mesh frame at the COM
    block = load_object(path, mass=0.3)
    assert block.collision_from == "convex_decomposition"  # hull 1.17x the volume: "auto"
    assert _signed_distance_in_simulation(block.model_url, p_OQ) == pytest.approx(0.01, abs=1e-3)
    hull = load_object(path, mass=0.3, collision="hull")
    assert hull.collision_from == "convex_hull"
    assert _signed_distance_in_simulation(hull.model_url, p_OQ) == pytest.approx(
        -0.01 / np.sqrt(2), abs=1e-9
    )
    # The visual is the real mesh, not the hull (the replay and figures show the object).
    visual = read_sdf(block.model_url).link("l_block").visuals[0]
    shown = trimesh.load(resolve_url(block.model_url).parent / visual.uri, force="mesh")
    assert shown.volume == pytest.approx(mesh.volume, rel=1e-9)
    with pytest.raises(GraspInputError, match="collision"):
        load_object(path, mass=0.3, collision="voxels")


def test_a_convex_mesh_keeps_its_hull(tmp_path):
    block = load_object(_block(tmp_path), mass=0.3)
    assert block.collision_from == "convex_hull"
    assert len(read_sdf(block.model_url).link("block").collisions) == 1


_URDF_BLOCK = """<?xml version="1.0"?>
<robot name="urdf_block" xmlns:drake="http://drake.mit.edu">
  <link name="block">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 1.5707963267948966"/>
      <mass value="0.3"/>
      <inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="box">
      <geometry><box size="0.06 0.05 0.1"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.6"/><drake:mu_static value="0.6"/>
        <drake:point_contact_stiffness value="200000"/>
      </drake:proximity_properties>
    </collision>
  </link>
</robot>
"""


@pytest.mark.slow
def test_a_urdf_object_carries_its_facts_and_holds_above_the_bound(tmp_path):
    """A URDF block (0.06 x 0.05 x 0.1 m, 0.3 kg, mu 0.6) whose inertia is given in a frame
    yawed 90 degrees: in the link frame I_xx and I_yy swap. Bound m g / (2 mu) = 2.4525 N."""
    from drake_grasp import GraspTrial, run_grasp_trial

    m = 0.3  # the yawed frame's x is the link's y (0.05 side), its y the link's -x (0.06)
    ixx, iyy = m * (0.06**2 + 0.1**2) / 12, m * (0.05**2 + 0.1**2) / 12
    izz = m * (0.06**2 + 0.05**2) / 12
    path = tmp_path / "block.urdf"
    path.write_text(_URDF_BLOCK.format(ixx=iyy, iyy=ixx, izz=izz))
    block = load_object(str(path))
    assert (block.mass, block.friction, block.body_name) == (0.3, 0.6, "block")
    np.testing.assert_allclose(np.diag(block.inertia), [ixx, iyy, izz], rtol=1e-12)
    np.testing.assert_allclose(np.ptp(block.shape.vertices, axis=0), [0.06, 0.05, 0.1])
    bound = block.two_finger_bound()
    assert bound == pytest.approx(0.3 * G / 1.2)
    held = run_grasp_trial(GraspTrial(object=str(path), squeeze_force=1.08 * bound))
    dropped = run_grasp_trial(GraspTrial(object=str(path), squeeze_force=0.90 * bound))
    assert held.held and not dropped.held


@pytest.mark.slow
def test_the_light_gelatin_box_holds_above_the_bound_and_drops_below(drake_models_path):
    """The 97 g gelatin box at mu 0.5 needs m g / (2 mu) = 0.95 N per finger. At that squeeze
    the fingers (joint damping b = 100 N s/m in the hand's SDF) close at f / b = 1 cm/s: the
    0.4 s close phase used to end with them still about 1 cm away, and the trial dropped at
    any squeeze near the bound (held only from about 2.5 N). The close phase now lasts
    b d / f + 0.1 s for a weak squeeze (``sim.trial.close_time``). The batch's short trial."""
    from drake_grasp import GraspTrial, run_grasp_trial

    url = "package://drake_models/ycb/009_gelatin_box.sdf"
    box = load_object(url)
    bound = box.two_finger_bound()
    assert bound == pytest.approx(box.mass * G / (2 * 0.5))
    assert bound < 1.0
    short = {"object": url, "time_step": 3e-3, "lift_duration": 1.0, "hold_duration": 1.0}
    held = run_grasp_trial(GraspTrial(**short, squeeze_force=1.08 * bound))
    dropped = run_grasp_trial(GraspTrial(**short, squeeze_force=0.90 * bound))
    assert held.status == dropped.status == "ok"
    assert held.held and not dropped.held
    np.testing.assert_allclose(held.normal_forces, 1.08 * bound, rtol=2e-2)


def test_support_margin_by_hand():
    """A 0.1 m square base: the centre of mass 0.05 m inside its edges, 0.02 m when it sits
    0.03 m off-centre; a cylinder lying on its side touches along a line: margin 0."""
    from drake_grasp.objects.rest_pose import support_margin

    base = np.array([[x, y, 0.0] for x in (0.0, 0.1) for y in (0.0, 0.1)])
    box = np.vstack([base, base + np.array([0.0, 0.0, 0.2])])
    assert support_margin(box, np.array([0.05, 0.05, 0.1])) == pytest.approx(0.05)
    assert support_margin(box, np.array([0.08, 0.05, 0.1])) == pytest.approx(0.02)
    angles = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    ring = np.column_stack([np.zeros(64), 0.03 * np.cos(angles), 0.03 * np.sin(angles)])
    lying = np.vstack([ring + np.array([x, 0.0, 0.03]) for x in (-0.05, 0.05)])
    assert support_margin(lying, np.array([0.0, 0.0, 0.03])) == 0.0
    assert support_margin(lying, np.array([0.0, 0.01, 0.03])) == pytest.approx(-0.01)


def _bowl_rings():
    """A bowl's outline as two rings about O's z (the centre of mass at O): the rim, 32 mm in
    radius, 16 mm above, and the foot, 23 mm in radius, 11 mm below."""
    angles = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(48)])
    return np.vstack([0.032 * ring + [0, 0, 0.016], 0.023 * ring + [0, 0, -0.011]])


def test_a_bowl_on_its_side_rests_on_its_rim_and_tips_over():
    """On its side the bowl touches the table only at its rim: its centre of mass lies 16 mm
    from that support (by hand: the rim 16 mm from O along the axis), so it tips over before
    a hand arrives; the rest pose is the bowl on its foot (23 mm inside the foot ring less the
    polygon's sag, 27 mm tall), not the taller side pose."""
    from pydrake.math import RollPitchYaw

    from drake_grasp.objects.rest_pose import standing_rest_pose, support_margin

    points = _bowl_rings()
    side = points[:, [2, 0, 1]]  # O's z (the bowl's axis) along W's x: lying on its side
    assert support_margin(side, np.zeros(3)) == pytest.approx(-0.016)
    pose, _ = standing_rest_pose(points, max_width=0.07)
    R_WO = RollPitchYaw(pose[3:]).ToRotationMatrix().matrix()
    np.testing.assert_allclose(R_WO[:, 2], [0, 0, 1], atol=1e-12)  # the axis stands up
    assert pose[2] == pytest.approx(0.011)
    upright = points @ R_WO.T
    margin = support_margin(upright, R_WO @ np.zeros(3))
    assert margin == pytest.approx(0.023 * np.cos(np.pi / 48))


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_a_rest_pose_is_for_the_hand_given():
    """A file's object rests with its side across the closing inside the given hand's
    opening: the parallel jaw's fingers travel 4 cm each, less 5 mm of clearance, so the
    mustard bottle (9.0 x 5.2 x 19.5 cm collision box) stands with its 5.2 cm side across
    the jaw; without a hand (no limit) it lies on its widest face, 5.2 cm high."""
    from drake_grasp.objects.rest_pose import hand_opening

    jaw = load_hand("parallel_jaw")
    assert hand_opening(jaw) == pytest.approx(2 * jaw.finger_travel - 0.01, abs=1e-15)
    assert hand_opening(None) == np.inf
    url = "package://drake_models/ycb/006_mustard_bottle.sdf"
    standing, lying = load_object(url, hand=jaw), load_object(url)
    corners = geometry_points_of(url)
    up = corners @ standing.rest_rotation.T
    assert np.ptp(up[:, 1]) == pytest.approx(0.0522, abs=1e-9)  # across the jaw
    assert np.ptp(up[:, 2]) > 0.04  # stands at least two pad heights tall
    flat = corners @ lying.rest_rotation.T
    assert np.ptp(flat[:, 2]) == pytest.approx(0.0522, abs=1e-9)  # on its widest face
    assert lying.rest_pose[2] == pytest.approx(-flat[:, 2].min(), abs=1e-12)
    with pytest.raises(GraspInputError, match="parallel_jaw"):
        load_object(url, hand="parallel_jaw")


def geometry_points_of(url):
    from drake_grasp.model_io.facts import geometry_points

    link = read_sdf(url).link("base_link_mustard")
    return np.vstack([geometry_points(g) for g in link.collisions if g.kind == "box"])
