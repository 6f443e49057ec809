"""The Allegro hand on the common path: limits from the SDF, fingertip IK, the J^T f torque
system, grasp trials through ``run_grasp_trial`` (the one trial, the one held rule)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.wrenches import GRAVITY

SOUP_CAN = "package://drake_models/ycb/005_tomato_soup_can.sdf"
#: Thumb on the cube's -y face centre, index and middle on the +y face 12 mm either side.
CUBE_PINCH = [[0.0, -0.025, 0.0], [-0.012, 0.025, 0.0], [0.012, 0.025, 0.0]]


@pytest.fixture(scope="module")
def hand():
    import os

    from drake_grasp.hands.allegro import AllegroHand

    if not os.environ.get("DRAKE_MODELS_PATH"):
        pytest.skip("no drake_models folder (set DRAKE_MODELS_PATH)")

    return AllegroHand.from_model()


#: The batch's short trial (the pipeline's: a 3 ms step, a 1 s lift and a 1 s hold).
SHORT = {"time_step": 3e-3, "lift_duration": 1.0, "hold_duration": 1.0, "log_period": 0.1}


@pytest.fixture(scope="module")
def cube_scene(hand):
    from drake_grasp.sim.scene import SceneConfig
    from drake_grasp.trials import build_scene

    return build_scene(SceneConfig(object="cube", mass=0.3, hand="allegro"))


def _trial(**fields):
    from drake_grasp import GraspTrial, run_grasp_trial

    return run_grasp_trial(GraspTrial(hand="allegro", reuse_scene=True, **{**SHORT, **fields}))


def test_limits_and_tips_come_from_the_sdf(hand):
    # The SDF: <effort>0.7</effort> on all 16 joints, 12 mm tip spheres 26.7 mm (fingers) and
    # 42.3 mm (thumb) along the distal link's z, joint_12 limited to [0.263, 1.396].
    # Four chains of four revolute joints from hand_root to a tip sphere, in file order.
    assert len(hand.joint_names) == 16
    assert hand.finger("index").joints == ("joint_0", "joint_1", "joint_2", "joint_3")
    assert hand.finger("thumb").links == ("link_12", "link_13", "link_14", "link_15")
    assert hand.finger_bodies == ("link_15", "link_3", "link_7")  # thumb, index, middle
    assert np.all(hand.torque_limits == 0.7)
    assert {f.tip_radius for f in hand.fingers} == {0.012}
    assert hand.finger("index").p_BT == (0.0, 0.0, 0.0267)
    assert hand.finger("thumb").p_BT == (0.0, 0.0, 0.0423)
    k = hand.joint_names.index("joint_12")
    assert (hand.lower[k], hand.upper[k]) == (0.263, 1.396)
    with pytest.raises(GraspInputError, match="pinky"):
        hand.select(["thumb", "pinky"])


def _tip_positions(scene, plant_context):
    plant = scene.plant
    return np.array(
        [
            plant.CalcPointsPositions(
                plant_context,
                plant.GetBodyByName(f.body).body_frame(),
                np.asarray(f.p_BT),
                plant.world_frame(),
            )[:, 0]
            for f in scene.driver.fingers
        ]
    )


@pytest.mark.slow
def test_fingertip_ik_reaches_a_reachable_configuration_within_1_mm(cube_scene):
    from drake_grasp.sim.fingertip_ik import nominal_hand_posture, solve_fingertip_ik

    scene = cube_scene
    palm, joints = scene.driver.palm_q, scene.driver.hand_q
    root = scene.diagram.CreateDefaultContext()
    ctx = scene.plant.GetMyMutableContextFromRoot(root)
    q_true = scene.plant.GetPositions(ctx)
    q_true[palm] = [0.0, -0.14, 0.13, 1.5, 0.1, -0.05]
    rng = np.random.default_rng(3)
    nominal = nominal_hand_posture(scene.hand)
    q_hand = np.clip(nominal + rng.uniform(-0.2, 0.2, 16), scene.hand.lower, scene.hand.upper)
    q_true[joints] = q_hand
    scene.plant.SetPositions(ctx, q_true)
    targets = _tip_positions(scene, ctx)
    guess = q_true.copy()
    guess[palm] += [0.02, -0.02, 0.02, 0.1, 0.0, 0.0]
    guess[joints] = nominal
    result = solve_fingertip_ik(scene, root, targets, q_guess=guess, tolerance=1e-3)
    assert result.success
    check = scene.plant.CreateDefaultContext()
    scene.plant.SetPositions(check, result.q)
    errors = np.linalg.norm(_tip_positions(scene, check) - targets, axis=1)
    assert np.all(errors <= 1e-3), errors
    assert np.all(result.q_hand >= scene.hand.lower - 1e-9)
    assert np.all(result.q_hand <= scene.hand.upper + 1e-9)


def _controller_torques(scene, q, forces):
    """(tau in hand joint order, binding) of the controller alone at q, v = 0, posture = q."""
    controller = scene.driver.controller
    context = controller.CreateDefaultContext()
    x = np.concatenate([q, np.zeros(scene.plant.num_velocities())])
    controller.GetInputPort("state").FixValue(context, x)
    controller.GetInputPort("posture").FixValue(context, q[scene.driver.hand_q])
    controller.GetInputPort("fingertip_forces").FixValue(context, np.asarray(forces).reshape(-1))
    u = controller.GetOutputPort("actuation").Eval(context)
    binding = controller.GetOutputPort("torque_limit_binding").Eval(context)
    plant, instance = scene.plant, scene.gripper
    actuated = [
        plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices(instance)
    ]
    order = [actuated.index(n) for n in scene.hand.joint_names]
    others = [k for k in range(len(actuated)) if k not in order]  # the palm carriage's six
    assert len(others) == 6 and np.all(np.asarray(u)[others] == 0.0)
    return np.asarray(u)[order], np.asarray(binding)


def _numerical_jacobian_torques(scene, q, forces, h=1e-6):
    """J^T f with J from central differences of the fingertip points over the hand joints."""
    plant = scene.plant
    ctx = plant.CreateDefaultContext()
    tau = np.zeros(16)
    for k, index in enumerate(scene.driver.hand_q):
        tips = []
        for sign in (1.0, -1.0):
            qk = q.copy()
            qk[index] += sign * h
            plant.SetPositions(ctx, qk)
            tips.append(_tip_positions(scene, ctx))
        dp = (tips[0] - tips[1]) / (2 * h)  # (n_fingers, 3): column k of every J_i
        tau[k] = float(np.sum(dp * np.asarray(forces)))
    return tau


def test_torque_system_alone_is_j_transpose_f_and_clips_at_the_limit(cube_scene):
    scene = cube_scene
    q = scene.plant.GetPositions(scene.plant.CreateDefaultContext())
    q[scene.driver.palm_q] = [0.01, -0.12, 0.13, 1.4, 0.05, 0.1]
    rng = np.random.default_rng(7)
    q[scene.driver.hand_q] = rng.uniform(scene.hand.lower, scene.hand.upper)
    forces = np.array([[0.5, -1.0, 0.8], [-0.7, 0.4, 1.1], [0.3, 0.9, -0.6]])  # W, N
    tau, binding = _controller_torques(scene, q, forces)
    expected = _numerical_jacobian_torques(scene, q, forces)
    assert np.max(np.abs(expected)) < 0.7  # small forces: no clipping
    np.testing.assert_allclose(tau, expected, atol=1e-7)
    ring = [scene.hand.joint_names.index(j) for j in scene.hand.finger("ring").joints]
    np.testing.assert_array_equal(tau[ring], 0.0)  # no contact, posture error 0
    assert not binding.any()

    big = 40.0 * forces
    tau, binding = _controller_torques(scene, q, big)
    expected = 40.0 * expected
    over = np.abs(expected) > 0.7
    assert over.any() and not over.all()
    np.testing.assert_array_equal(binding > 0.5, over)
    np.testing.assert_allclose(tau[over], 0.7 * np.sign(expected[over]), atol=1e-12)
    np.testing.assert_allclose(tau[~over], expected[~over], atol=1e-6)


@pytest.mark.slow
def test_allegro_holds_the_cube_with_optimised_forces_and_drops_below_the_bound(hand):
    # Thumb against two fingers on parallel faces, weight through the centre: the thumb's
    # friction carries m g / 2, so f_thumb >= m g / (2 mu) = 4.459 N (fingers half each).
    bound = 0.3 * GRAVITY / (2 * 0.33)
    trial = dict(object="cube", mass=0.3, contact_targets=CUBE_PINCH, safety_margin=0.15)
    optimised = _trial(**trial, force_mode="optimized")
    assert optimised.status == "ok"
    np.testing.assert_allclose(
        optimised.commanded_forces, 1.15 * bound * np.array([1.0, 0.5, 0.5]), rtol=1e-3
    )
    assert optimised.held and optimised.slip < 1e-3 and optimised.lift > 0.08
    assert not optimised.torque_limit_binding
    np.testing.assert_allclose(optimised.normal_forces, optimised.commanded_forces, rtol=0.1)

    squeeze = _trial(**trial, squeeze_force=8.0)  # force_mode "squeeze": the pattern 1, 1/2, 1/2
    np.testing.assert_allclose(squeeze.commanded_forces, [8.0, 4.0, 4.0], rtol=1e-9)
    assert squeeze.held
    assert optimised.commanded_forces.sum() <= squeeze.commanded_forces.sum()

    # 0.8 x (1.15 f*) = 0.92 of the bound: friction cannot carry the weight.
    weak = _trial(**trial, force_mode="optimized", force_scale=0.8)
    assert weak.commanded_forces[0] < bound
    assert weak.status == "ok" and not weak.held


@pytest.mark.slow
def test_allegro_holds_the_soup_can_standing_and_drops_it_below_the_bound(hand):
    """The Allegro's can stands (its stable rest pose: lying, it rolled away under the pinch);
    the thumb's friction carries half the weight, f_thumb >= m g / (2 mu) = 3.42 N."""
    from drake_grasp.hands import load_hand
    from drake_grasp.objects.load import load_object
    from drake_grasp.sim.fingertip_plan import pinch_targets

    lying = load_object(SOUP_CAN, hand=load_hand("parallel_jaw"))
    can = lying.resting(hand.stable_rest)
    # The SDF's collision cylinder: radius 0.03185 m, length 0.0999 m (posed at -1.57 rad).
    assert lying.rest_pose[2] == pytest.approx(0.03185, abs=1e-9)  # the parallel jaw's
    assert can.rest_pose[2] == pytest.approx(0.0999 / 2, abs=1e-4)  # standing
    bound = can.mass * GRAVITY / (2 * can.friction)
    trial = dict(
        object=SOUP_CAN,
        contact_targets=pinch_targets(can).tolist(),
        force_mode="optimized",
        safety_margin=hand.friction_margin,
        replan=False,
    )
    result = _trial(**trial)
    assert result.status == "ok"
    assert result.held and result.lift > 0.08, (result.lift, result.normal_forces)
    assert not result.torque_limit_binding
    assert result.commanded_forces[0] >= 1.1 * bound
    weak = _trial(**trial, force_scale=0.75)  # about 0.86 x the bound
    assert weak.commanded_forces[0] < bound
    assert weak.status == "ok" and not weak.held


def test_bad_trial_input_is_a_typed_error_naming_the_value(hand):
    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.pipeline.config import PipelineConfig

    with pytest.raises(GraspInputError, match="needs contact_targets"):
        _trial()
    with pytest.raises(GraspInputError, match="contact_targets"):
        _trial(contact_targets=CUBE_PINCH[:2])
    with pytest.raises(GraspInputError, match="force_mode"):
        _trial(contact_targets=CUBE_PINCH, force_mode="grip")
    with pytest.raises(GraspInputError, match="safety_margin"):
        _trial(contact_targets=CUBE_PINCH, force_mode="optimized", safety_margin=-0.1)
    with pytest.raises(GraspInputError, match="initial_gripper_pose"):
        run_grasp_trial(GraspTrial(hand="allegro", initial_gripper_pose=[0, 0, 0, 0]))
    # A prismatic hand squeezes with squeeze_force: planned fingertip forces are refused.
    with pytest.raises(GraspInputError, match="apply to fingertip hands"):
        run_grasp_trial(GraspTrial(force_mode="optimized"))
    with pytest.raises(GraspInputError, match="parallel-jaw grasps; the allegro hand"):
        PipelineConfig.from_mapping(
            {"run": {"hand": "allegro"}, "source": {"contacts_file": "contacts.csv"}}
        )


@pytest.mark.slow
def test_the_allegro_trial_writes_its_replay(hand, tmp_path):
    """``replay_path`` (``--meshcat``'s recording) works for the Allegro as for every hand: the
    HTML holds the hand's links (the thumb's distal link_15) and the cube."""
    html = tmp_path / "replay.html"
    result = _trial(
        object="cube",
        mass=0.3,
        contact_targets=CUBE_PINCH,
        squeeze_force=8.0,
        lift_height=0.02,
        lift_duration=0.3,
        hold_duration=0.1,
        replay_path=str(html),
    )
    assert result.status == "ok" and result.held
    text = html.read_text()
    assert "link_15" in text and "cube" in text


def test_a_pinch_is_optimised_through_its_virtual_finger():
    """Thumb against index and middle on the cube (no simulation): the pair thumb / virtual
    finger reaches UFE and is centred on the centre of mass, so the thumb sits at the -y face
    centre and the fingers 12 mm either side of the +y face centre (a = z x d = -x)."""
    from drake_grasp.objects.load import load_object
    from drake_grasp.position.centring import unit_residuals
    from drake_grasp.position.virtual_finger import pinch_candidates

    cube = load_object("cube")
    start = [[0.01, -0.025, 0.005], [-0.005, 0.025, 0.012], [0.015, 0.025, -0.008]]
    eps_f, _ = unit_residuals(np.array(CUBE_PINCH), cube.shape.normal(np.array(CUBE_PINCH)))
    assert eps_f == pytest.approx(0.5)  # |-d + 2 d|^2 / 2: three contacts admit no UFE
    found = pinch_candidates(cube.shape, start, up_O=[0.0, 0.0, 1.0], spread=0.012)
    assert found.pair.converged
    positions, normals = found.pinches["centred"]
    np.testing.assert_allclose(positions, CUBE_PINCH, atol=1e-6)
    np.testing.assert_allclose(normals, [[0, -1, 0], [0, 1, 0], [0, 1, 0]], atol=1e-9)
    # The UFE pinch is the same pair where the controller left it: antipodal, off-centre.
    ufe, _ = found.pinches["ufe"]
    assert abs(ufe[0, 1] + 0.025) < 1e-9 and np.abs(ufe[0, [0, 2]]).max() > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize(
    ("source", "mass"),
    [("cube", 0.3), ("package://drake_models/ycb/010_potted_meat_can.sdf", None)],
)
def test_the_pipeline_runs_the_allegro_hand_and_holds_with_less_than_the_squeeze(
    hand, source, mass, tmp_path
):
    """``drake-grasp run --hand allegro`` on the 0.3 kg cube and the YCB potted meat can
    (0.37 kg, mu 0.5): the stand-in's pinch is squeezed too hard (6-10 N), the optimised pinch
    is held with less; every finger has its columns. On the cube the grasp records its
    replays (``--meshcat``'s initial and combined trials) as every hand's does."""
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import build_jobs
    from drake_grasp.pipeline.stages import process_grasp

    run = {"hand": "allegro", "object": source, "mass": mass, "grasps": 1, "seed": 0}
    config = PipelineConfig.from_mapping({"run": run})
    obj = config.grasp_object()
    (job,) = build_jobs(config)
    assert 6.0 <= job.pose.squeeze_force <= 10.0
    replay = tmp_path if source == "cube" else None
    row = process_grasp(job, config, None if replay is None else str(replay))
    assert row["status"] == "ok", row.get("traceback")
    assert row["held_initial"] and row["held_combined"]
    if replay is not None:
        for name in ("initial", "combined"):
            assert "link_15" in (replay / f"{name}.html").read_text()
    assert row["moment_residual_optimized"] < row["moment_residual_initial"]
    # Thumb twice each finger, planned with mu / (1 + 0.15): 1.15 m g / (2 mu) on the thumb.
    bound = obj.mass * GRAVITY / (2 * obj.friction)
    assert row["squeeze_combined"] == pytest.approx(1.15 * bound, rel=0.05)
    assert row["squeeze_combined"] <= row["squeeze_initial"]
    assert row["applied_force_combined"] <= row["squeeze_initial"]
    for prefix in ("initial_p2_x", "optimized_p2_x", "normal_force_combined_finger2"):
        assert np.isfinite(row[prefix])
