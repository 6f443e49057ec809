"""The Robotiq 2F-85 (models/robotiq_2f_85, drake_grasp/hands/robotiq.py): the linkage read from
the model, the pads parallel over the stroke, the squeeze torque by virtual work.

Hand-derived numbers from the xacro (robotiq_arg2f_85_model_macro.xacro, README_robotiq_2f_85.md):
the outer-knuckle pivot A at |y| = 0.0306011, z = 0.054904 (lines 174, 185); the crank C - A =
(0.0315 + 0.0061, -0.0041 + 0.0471) = (0.0376, 0.0430) in the knuckle frame (lines 131, 152);
the pad face 0.0220203 + 0.003175 inside C along y and 0.03242 above it (lines 111, 163). So the
open half opening is 0.0306011 + 0.0376 - 0.0220203 - 0.003175 = 0.0430058 m, the pads' centre
at z = 0.054904 + 0.043 + 0.03242 = 0.130324 m, and at angle q the pad has moved by
(0.043 sin q + 0.0376 (1 - cos q), 0.0376 sin q + 0.043 (cos q - 1)) toward the axis and up.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.trials import grasp_object, validated

CRANK = (0.0376, 0.043)
OPEN_HALF = 0.0306011 + 0.0376 - 0.0220203446692936 - 0.00635 / 2
CENTRE_Z = 0.054904 + 0.043 + 0.03242


def _half(q: float) -> float:
    """The half opening at q, by hand (module docstring)."""
    return OPEN_HALF - (CRANK[1] * math.sin(q) + CRANK[0] * (1.0 - math.cos(q)))


def test_the_linkage_is_read_from_the_model():
    hand = load_hand("robotiq_2f_85")
    assert hand.num_fingers == 2 and hand.joint_range == (0.0, 0.8)
    assert hand.finger_travel == pytest.approx(OPEN_HALF, abs=1e-9)
    np.testing.assert_allclose(hand.grasp_centre, (0.0, 0.0, CENTRE_Z), atol=1e-9)
    for q in np.linspace(0.0, 0.8, 9):
        assert hand.half_opening(q) == pytest.approx(_half(q), abs=1e-9)
        # both pads close at d(-h)/dq = 0.043 cos q + 0.0376 sin q each
        rate = 2 * (CRANK[1] * math.cos(q) + CRANK[0] * math.sin(q))
        assert hand.closing_rate(q) == pytest.approx(rate, rel=1e-9)
        assert hand.squeeze_torque(10.0, q) == pytest.approx(10.0 * rate, rel=1e-9)
    # Robotiq's stroke is 85 mm: the model opens 86.0 mm and closes to 1.5 mm.
    assert 2 * (hand.half_opening(0.0) - hand.half_opening(0.8)) == pytest.approx(0.085, abs=1e-3)
    # The per-pad limit: the SDF's effort over the largest closing rate, 2 |C - A|.
    assert hand.max_force == pytest.approx(hand.effort / (2 * math.hypot(*CRANK)), rel=1e-6)
    assert hand.max_force == pytest.approx(235.0, abs=0.5)
    q = hand.angle_for_half_opening(0.025)
    assert _half(q) == pytest.approx(0.025, abs=1e-9)
    with pytest.raises(GraspInputError, match="outside"):
        hand.angle_for_half_opening(0.05)


def test_the_grasp_frame_and_the_pose_conventions():
    hand = load_hand("robotiq_2f_85")
    X = hand.X_HG
    np.testing.assert_allclose(X[:3, 0], [0, -1, 0])  # G_x: from the right pad (+H_y) to the left
    np.testing.assert_allclose(X[:3, 2], [0, 0, 1])  # G_z: the approach
    np.testing.assert_allclose(X[:3, 3], [0, 0, CENTRE_Z], atol=1e-9)
    X_OG = np.eye(4)
    X_OH = hand.hand_frame_of(X_OG, "grasp_centre")
    np.testing.assert_allclose(X_OH @ X, X_OG, atol=1e-12)


def _stroke(sdf: Path, angles) -> list[dict]:
    """Drive finger_joint to each angle with the plant's PD (SAP), let the constraints settle
    0.3 s, and measure each pad's normal and face centre in the base frame."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.multibody.tree import PdControllerGains
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    (model,) = Parser(plant).AddModels(str(sdf))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("robotiq_arg2f_base_link"))
    plant.mutable_gravity_field().set_enabled(model, False)
    plant.GetJointActuatorByName("finger_joint").set_controller_gains(
        PdControllerGains(p=20.0, d=0.5)
    )
    plant.Finalize()
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.get_actuation_input_port().FixValue(pc, [0.0])
    face = np.array([0.0, -0.0220203446692936 - 0.00635 / 2, 0.03242])  # pad face, finger frame
    out = []
    for q in angles:
        plant.get_desired_state_input_port(model).FixValue(pc, [q, 0.0])
        simulator.AdvanceTo(context.get_time() + 0.3)
        row = {"q": plant.GetJointByName("finger_joint").get_angle(pc)}
        for side in ("left", "right"):
            X = plant.EvalBodyPoseInWorld(pc, plant.GetBodyByName(f"{side}_inner_finger"))
            row[f"{side}_normal"] = X.rotation().matrix() @ [0.0, -1.0, 0.0]
            row[f"{side}_face"] = X @ face
        for joint in plant.GetJointIndices(model):
            j = plant.get_joint(joint)
            if j.num_positions() == 1:
                row[j.name()] = float(j.GetOnePosition(pc))
        out.append(row)
    return out


def _angle_deg(n, axis) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(n, axis))))))


@pytest.mark.slow
def test_the_pads_stay_parallel_over_the_stroke():
    """The coupler and the two ball constraints (SAP) keep both pads' normals within 1 degree
    of the closing axis H_y over the whole stroke; the opening follows the hand's kinematics
    and every joint follows the xacro's mimic multiplier."""
    hand = load_hand("robotiq_2f_85")
    sdf = Path(__file__).resolve().parents[1] / "models" / "robotiq_2f_85" / "robotiq_2f_85.sdf"
    rows = _stroke(sdf, np.linspace(0.0, 0.8, 9))
    multipliers = dict(hand.spec.joint_multipliers)
    for row in rows:
        q = row["q"]
        for side in ("left", "right"):
            assert _angle_deg(row[f"{side}_normal"], [0, 1, 0]) < 1.0, row
        assert _angle_deg(row["left_normal"], row["right_normal"]) < 1.0
        width = row["right_face"][1] - row["left_face"][1]
        assert width == pytest.approx(2 * _half(q), abs=2e-4), row
        assert row["left_face"][2] == pytest.approx(hand.grasp_centre_at(_half(q))[2], abs=2e-4)
        for joint, m in multipliers.items():
            assert row[joint] == pytest.approx(m * q, abs=2e-3), (joint, row)
    assert rows[-1]["q"] == pytest.approx(0.8, abs=1e-3)


@pytest.mark.slow
def test_a_loop_that_is_not_a_parallelogram_turns_the_pads(tmp_path):
    """The measurement can fail: moving the left loop's pivot D by 3 mm along the inner
    knuckle turns the left pad by more than a degree over the stroke, and the hand refuses
    such a model (its loop check)."""
    from drake_grasp.hands.robotiq import LinkageSpec, RobotiqHand

    source = Path(__file__).resolve().parents[1] / "models" / "robotiq_2f_85"
    text = (source / "robotiq_2f_85.sdf").read_text()
    text = text.replace("<uri>", f"<uri>{source}/")
    good = "<drake:ball_constraint_p_AP>0 0.0376 0.043</drake:ball_constraint_p_AP>"
    assert text.count(good) == 2
    bad = text.replace(
        good, "<drake:ball_constraint_p_AP>0 0.0376 0.046</drake:ball_constraint_p_AP>", 1
    )
    bad = bad.replace(
        "<drake:ball_constraint_p_BQ>0 -0.0179011 0.006516<",
        "<drake:ball_constraint_p_BQ>0 -0.0179011 0.009516<",
        1,
    )
    path = tmp_path / "bad.sdf"
    path.write_text(bad)
    rows = _stroke(path, [0.0, 0.4, 0.8])
    turned = max(_angle_deg(r["left_normal"], [0, 1, 0]) for r in rows)
    assert turned > 1.0
    assert max(_angle_deg(r["right_normal"], [0, 1, 0]) for r in rows) < 1.0
    with pytest.raises(GraspInputError, match="parallelogram"):
        RobotiqHand.from_model(LinkageSpec(model_url=str(path)))


MASS, MU, G = 0.5, 0.33, 9.81
F_STAR = MASS * G / (2 * MU)
#: Shorter lift and hold than the default trial (as tests/test_free_palm.py).
SHORT = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0, "log_period": 0.02}
#: Side approaches (approach, closing axis): gravity lies along the knuckles' axes, so the
#: cube's weight does no virtual work on the linkage and the squeeze is the pads' normal force.
SIDE_APPROACHES = {"+x": ((1, 0, 0), (0, 1, 0)), "+y": ((0, 1, 0), (1, 0, 0))}


def centred_pose(hand, approach_O, closing_O, half_width: float = 0.025) -> list:
    """X_OH of the 2F-85 approaching the cube's centre along ``approach_O``, closing along
    ``closing_O`` (H_y), placed so that the pads meet the cube's faces centred on its centre
    (the pads rise as they close: ``grasp_centre_at``)."""
    z, y = np.asarray(approach_O, float), np.asarray(closing_O, float)
    R = np.column_stack([np.cross(y, z), y, z])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_at(half_width)
    return X.tolist()


@pytest.mark.slow
@pytest.mark.parametrize("direction", sorted(SIDE_APPROACHES))
def test_the_2f85_holds_at_1_08_and_drops_at_0_90_of_the_bound(direction):
    """The 0.5 kg cube (5 cm, mu = 0.33) centred between the pads in the free scene needs
    f* = m g / (2 mu) = 7.43 N per pad; the 2F-85 under force control holds it at 1.08 f* (the
    pads' normal forces equal the squeeze: the torque map is right) and drops it at 0.90 f*."""
    from drake_grasp import GraspTrial, run_grasp_trial

    hand = load_hand("robotiq_2f_85")
    pose = centred_pose(hand, *SIDE_APPROACHES[direction])

    def trial(factor):
        return run_grasp_trial(
            GraspTrial(
                hand="robotiq_2f_85",
                scene="free",
                mass=MASS,
                friction=MU,
                hand_pose=pose,
                squeeze_force=factor * F_STAR,
                **SHORT,
            )
        )

    held = trial(1.08)
    assert held.status == "ok" and held.held, held.summary()
    assert held.slip < 2e-4 and held.slip_angle < math.radians(0.5), held.summary()
    np.testing.assert_allclose(held.normal_forces, 1.08 * F_STAR, rtol=0.02)
    points = np.vstack([c.points.positions for c in held.hold_contacts])
    assert len(points) == 24  # every pad sphere touches, centred on the cube (in O)
    np.testing.assert_allclose(points.mean(axis=0), 0.0, atol=5e-4)
    dropped = trial(0.90)
    assert dropped.status == "ok" and not dropped.held, dropped.summary()


def test_the_driving_torque_is_the_virtual_work_of_the_squeeze():
    """LinkageCommand alone (its state fixed): squeeze mode gives tau = f sum_s dh_s/dq,
    position mode the clipped PD; the hand's normal force under a load along the approach
    follows tau + sum_s t_s dz_s/dq = f_n sum_s dh_s/dq, dz/dq = 0.0376 cos q - 0.043 sin q."""
    from drake_grasp.sim.linkage_driver import LinkageCommand

    hand = load_hand("robotiq_2f_85")
    command = LinkageCommand(hand, 0, 0, 1, 1, 1, 0, kp=5.0, kd=0.1)
    context = command.CreateDefaultContext()
    for q in (0.0, 0.3, 0.7):
        command.state_input.FixValue(context, [q, 0.2])
        command.set_squeeze(context, 10.0)
        rate = 2 * (CRANK[1] * math.cos(q) + CRANK[0] * math.sin(q))
        assert command.actuation_output.Eval(context)[0] == pytest.approx(10.0 * rate, rel=1e-9)
        command.set_target(context, q + 0.1)
        assert command.actuation_output.Eval(context)[0] == pytest.approx(5.0 * 0.1 - 0.1 * 0.2)
        command.set_target(context, q + 100.0)  # far away: the effort limit
        assert command.actuation_output.Eval(context)[0] == pytest.approx(hand.effort)
        torque = hand.squeeze_torque(8.0, q)
        assert hand.normal_force(torque, q) == pytest.approx(8.0, rel=1e-12)
        rise = CRANK[0] * math.cos(q) - CRANK[1] * math.sin(q)
        loaded = hand.normal_force(torque, q, (2.45, 2.45))
        assert loaded == pytest.approx(8.0 + 2 * 2.45 * rise / rate, rel=1e-9)


def test_trial_options_the_linkage_refuses():
    from drake_grasp import GraspTrial

    hand = load_hand("robotiq_2f_85")
    for fields in ({"use_force_controller": True}, {"use_residual_controller": True}):
        with pytest.raises(GraspInputError, match="one joint"):
            validated(GraspTrial(hand="robotiq_2f_85", **fields))
    with pytest.raises(GraspInputError, match="exceeds"):
        validated(GraspTrial(hand="robotiq_2f_85", squeeze_force=1.01 * hand.max_force))


def test_a_top_down_grasp_is_moved_back_by_the_pads_rise():
    """A top-down grasp names where the pads' centre goes: the closing backs the palm off
    along the approach by the rise between fully open and the cube's half width 0.025 m,
    0.0376 sin q + 0.043 (cos q - 1) at h(q) = 0.025 (by hand: bisection on _half); a hand
    pose is taken as given."""
    from drake_grasp import GraspTrial
    from drake_grasp.sim.linkage_closing import LinkageClosing
    from drake_grasp.sim.scene import object_pose_transform

    hand = load_hand("robotiq_2f_85")
    low, high = 0.0, 0.8
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if _half(mid) > 0.025 else (low, mid)
    q = 0.5 * (low + high)
    rise = CRANK[0] * math.sin(q) + CRANK[1] * (math.cos(q) - 1.0)
    trial = validated(GraspTrial(hand="robotiq_2f_85", mass=MASS, squeeze_force=10.0))
    cube = grasp_object(trial)
    X_WO = object_pose_transform(cube.rest_pose)
    closing = LinkageClosing(hand, trial, cube, X_WO)
    assert closing.half_width == pytest.approx(0.025, abs=1e-9)
    assert closing.rise == pytest.approx(rise, abs=1e-9)
    # top down: the approach is -W_z, so the palm is raised by the rise
    p_WH = np.asarray(closing.grasp.q_palm[:3])
    expected = X_WO.translation() + np.array([0.0, 0.0, CENTRE_Z + rise])
    np.testing.assert_allclose(p_WH, expected, atol=1e-9)
    posed = validated(
        GraspTrial(
            hand="robotiq_2f_85",
            scene="free",
            mass=MASS,
            squeeze_force=10.0,
            hand_pose=centred_pose(hand, (1, 0, 0), (0, 1, 0)),
        )
    )
    assert LinkageClosing(hand, posed, cube, X_WO).rise == 0.0
