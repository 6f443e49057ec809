"""The three-finger radial gripper: its description from the SDF, the closing-line squeeze
against hand-derived bounds, the palm-pose fit and search, simulated holds bracketed around the
analytic bound, and the pipeline with ``hand="three_finger"``.

Hand derivation (docs/objects_and_hands.md). Three fingers push with F along lines at 120
degrees through the palm axis; on the standing hexagonal prism (or the cube with finger 0 on a
vertical edge) finger 0's line is along its contact normal and fingers 1, 2 meet faces at
theta = 15 degrees. The in-plane forces F d_i balance (120 degrees, equal F) and the z moment
forces the palm's perpendicular forces to zero, so each contact carries F along its line: a
normal force F cos(theta), an in-plane friction F sin(theta), and a vertical friction v_i
within the cone: v_0 <= mu F, v_{1,2} <= k F with k = sqrt(mu^2 cos^2 theta - sin^2 theta).
The weight needs v_0 + v_1 + v_2 = m g, so no squeeze below

    F_cap = m g / (mu + 2 k)                 (prism 13.972 N, cube 27.944 N; mu = 0.33)

holds. With rigid point contacts the moment balance also fixes the split (v_1 = v_2,
v_0 r_0 = v_1 r_1): F_rigid = m g / ((2 + r_1 / r_0) k) = 16.22 N on the centred prism. The
simulation holds below F_rigid (small tilts and the fingertip spheres redistribute the load),
and the palm-pose search finds a centre where the rigid split reaches F_cap.
"""

import math

import numpy as np
import pytest

from drake_grasp import load_object
from drake_grasp.errors import GraspInputError
from drake_grasp.force.closing_lines import closing_line_squeeze
from drake_grasp.hands import HANDS, load_hand
from drake_grasp.position.palm_pose import fingertip_contacts, optimise_palm_pose
from drake_grasp.trials import validated

HAND = load_hand("three_finger")
MU = 0.33
THETA = math.radians(15.0)
K = math.sqrt(MU**2 * math.cos(THETA) ** 2 - math.sin(THETA) ** 2)
#: The batch's short trial (PipelineConfig's trial_* defaults); held within 5 mm of the lift.
SHORT = dict(time_step=3e-3, lift_duration=1.0, hold_duration=1.0, log_period=0.1)


def test_description_is_read_from_the_sdf():
    assert HAND.num_fingers == 3 and set(HANDS) >= {"parallel_jaw", "three_finger"}
    u = HAND.opening_axes_P()
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        u @ u.T, [[1, -0.5, -0.5], [-0.5, 1, -0.5], [-0.5, -0.5, 1]], atol=1e-9
    )
    np.testing.assert_allclose(u[:, 2], 0.0)
    assert (HAND.finger_travel, HAND.max_force, HAND.fingertip_radius) == (0.08, 200.0, 0.006)
    assert HAND.p_PF == (0.0, 0.0, -0.1)
    assert HAND.check_squeeze(200.0) == 200.0
    with pytest.raises(GraspInputError, match="201 N exceeds the three_finger"):
        HAND.check_squeeze(201.0)
    # The parallel jaw is the two-finger radial hand.
    jaw = load_hand("parallel_jaw")
    np.testing.assert_allclose(jaw.opening_axes_P(), [[0, 1, 0], [0, -1, 0]])
    assert jaw.finger_labels == ("left", "right") and not jaw.squeeze_along_closing_lines


def _prism_symmetric_grasp():
    """Contacts of the centred symmetric prism grasp in O: finger 0 on the vertical face
    x = -s, fingers 1, 2 on the slanted faces, lines at 120 degrees in O's x-z plane."""
    prism = load_object("hexagonal_prism")
    s = max(f.offset for f in prism.shape.faces if abs(f.normal[0]) > 0.99)
    b = max(f.offset for f in prism.shape.faces if 0.1 < abs(f.normal[0]) < 0.99)
    angles = np.radians([180.0, 60.0, -60.0])  # the lines' outward directions
    u = np.stack([np.cos(angles), np.zeros(3), np.sin(angles)], axis=1)
    points = prism.shape.ray_exit(np.zeros((3, 3)), u)
    normals = prism.shape.normal(points - 1e-7 * u)
    return prism, s, b, u, points, normals


def test_closing_line_squeeze_matches_the_rigid_point_contact_bound():
    prism, s, b, u, points, normals = _prism_symmetric_grasp()
    r0, r1 = s, b / math.cos(THETA)
    expected = prism.mass * 9.81 / ((2.0 + r1 / r0) * K)
    solution = closing_line_squeeze(points, normals, -u, prism.weight_wrench(), MU)
    assert solution.squeeze == pytest.approx(expected, rel=1e-5)
    assert solution.squeeze == pytest.approx(16.22, abs=0.01)
    # Each contact's normal force is F cos(theta) (finger 0: F).
    np.testing.assert_allclose(
        solution.normal_forces,
        expected * np.array([1.0, math.cos(THETA), math.cos(THETA)]),
        rtol=1e-5,
    )
    # Frictionless: the weight cannot be held along horizontal lines.
    from drake_grasp.errors import InfeasibleGraspError

    with pytest.raises(InfeasibleGraspError):
        closing_line_squeeze(points, normals, -u, prism.weight_wrench(), 0.0)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "bound"), [("hexagonal_prism", 13.972), ("cube", 27.944)])
def test_palm_pose_search_reaches_the_capacity_bound_or_better(name, bound):
    obj = load_object(name)
    assert obj.mass * 9.81 / (MU + 2 * K) == pytest.approx(bound, abs=1e-3)
    solution = optimise_palm_pose(
        obj.shape,
        HAND.opening_axes_P(),
        obj.rest_rotation,
        obj.weight_wrench(),
        obj.friction,
        obj.center_of_mass,
        radius=HAND.fingertip_radius,
        yaw_period=HAND.yaw_period,
        reference_yaw=obj.grasp_yaw,
    )
    if name == "hexagonal_prism":
        # Faces 15 degrees off two lines at every yaw: the optimum is F_cap.
        assert solution.squeeze == pytest.approx(bound, rel=1e-4)
    else:
        # On the cube one finger must sit on a vertical edge (every 120-degree placement
        # leaves a finger >= 30 degrees off the faces); the search finds such a grasp between
        # the symmetric edge grasp's capacity bound and its centred rigid bound (38.6 N).
        assert bound < solution.squeeze < 38.6
    independent = closing_line_squeeze(
        solution.positions,
        solution.normals,
        HAND.closing_directions_W(solution.yaw) @ obj.rest_rotation,
        obj.weight_wrench(),
        obj.friction,
        obj.center_of_mass,
    )
    assert independent.squeeze == pytest.approx(solution.squeeze, rel=1e-9)


def test_fingertip_sphere_on_a_cube_edge_sees_the_normal_along_its_line():
    cube = load_object("cube")
    u = np.array([[1.0, 1.0, 0.0]]) / math.sqrt(2.0)
    points, normals, _ = fingertip_contacts(cube.shape, np.zeros(3), u, radius=0.006)
    np.testing.assert_allclose(points[0], [0.025, 0.025, 0.0], atol=1e-9)
    np.testing.assert_allclose(normals[0], u[0], atol=1e-6)
    # A point fingertip takes the face's normal instead.
    _, point_normals, _ = fingertip_contacts(cube.shape, np.zeros(3), u - [[0, 1e-3, 0]], 0.0)
    np.testing.assert_allclose(point_normals[0], [1.0, 0.0, 0.0])


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_palm_fit_recovers_the_pose_that_made_the_targets(seed):
    from pydrake.math import RigidTransform, RollPitchYaw

    rng = np.random.default_rng(seed)
    X_WO = RigidTransform(RollPitchYaw(0, 0, rng.uniform(-3, 3)), [0.1, -0.05, 0.03])
    yaw, centre = rng.uniform(-math.pi, math.pi), rng.uniform(-0.01, 0.01, 3)
    targets_W = centre + rng.uniform(0.02, 0.05, (3, 1)) * -HAND.closing_directions_W(yaw)
    targets_O = np.array([X_WO.inverse() @ t for t in targets_W])
    p_WF, fitted, residual = HAND.grasp_centre_for_targets(X_WO, targets_O, 0.0)
    assert residual < 1e-9
    assert math.remainder(fitted - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-7)
    np.testing.assert_allclose(p_WF, centre, atol=1e-8)
    # Off-line targets: the residual is their RMS distance from the lines.
    moved = targets_O + np.array([[0.0, 0.0, 0.003], [0.0, 0.0, -0.003], [0.0, 0.0, 0.0]])
    *_, residual = HAND.grasp_centre_for_targets(X_WO, moved, 0.0)
    assert 0.0 < residual <= 0.003 * math.sqrt(2.0 / 3.0) + 1e-9


def test_trial_input_errors_name_the_value():
    from drake_grasp.sim.trial import GraspTrial

    with pytest.raises(GraspInputError, match="contact_targets"):
        validated(GraspTrial(hand="three_finger", contact_targets=[[0, 0.025, 0], [0, -0.025, 0]]))
    with pytest.raises(GraspInputError, match="three_finger"):
        validated(GraspTrial(hand="three_finger", use_residual_controller=True))
    with pytest.raises(GraspInputError, match="250 N exceeds"):
        validated(GraspTrial(hand="three_finger", squeeze_force=250.0))


def _trial(name: str, squeeze: float, yaw_deg: float):
    from drake_grasp import GraspTrial, run_grasp_trial

    return run_grasp_trial(
        GraspTrial(
            object=name,
            hand="three_finger",
            squeeze_force=squeeze,
            initial_gripper_pose=[0.0, 0.0, 0.0, math.radians(yaw_deg)],
            held_tolerance=0.005,
            **SHORT,
        )
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "yaw_deg"),
    [("hexagonal_prism", 0.0), ("cube", -45.0)],  # prism: symmetric; cube: finger 0 on an edge
)
def test_three_fingers_hold_above_the_bound_and_drop_below(name, yaw_deg):
    obj = load_object(name)
    bound = obj.mass * 9.81 / (obj.friction + 2 * K)
    held = _trial(name, 1.08 * bound, yaw_deg)
    assert held.status == "ok" and held.held, held.summary()
    assert held.slip < 2e-4
    assert len(held.contacts) == 3 and all(c.in_contact for c in held.contacts)
    # Finger 0 pushes along its normal; fingers 1, 2 meet their faces 15 degrees off.
    np.testing.assert_allclose(
        held.normal_forces,
        1.08 * bound * np.array([1.0, math.cos(THETA), math.cos(THETA)]),
        rtol=0.02,
    )
    dropped = _trial(name, 0.90 * bound, yaw_deg)
    assert dropped.status == "ok" and not dropped.held, dropped.summary()


@pytest.mark.slow
def test_pipeline_with_three_fingers_holds_with_less_than_the_initial_squeeze(tmp_path):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import run_pipeline

    for name in ("cube", "hexagonal_prism"):
        run = {"grasps": 2, "object": name, "hand": "three_finger", "workers": 1}
        config = PipelineConfig.from_mapping({"run": {**run, "out": str(tmp_path / name)}})
        frame = run_pipeline(config)
        assert list(frame["status"]) == ["ok", "ok"], frame["status"].tolist()
        assert frame["held_combined"].all()
        assert (frame["squeeze_combined"] <= frame["squeeze_initial"]).all()
        assert (frame["applied_force_combined"] <= frame["squeeze_initial"]).all()
        for i in range(3):
            assert f"optimized_p{i}_x" in frame and f"normal_force_combined_finger{i}" in frame


@pytest.mark.slow
def test_cli_runs_three_fingers_and_names_the_hands_on_a_bad_one(tmp_path, capsys):
    from drake_grasp.cli import main

    out = tmp_path / "kinematic"
    assert main(["run", "--hand", "three_finger", "--grasps", "2", "--no-simulation",
                 "--out", str(out)]) == 0  # fmt: skip
    import pandas as pd

    frame = pd.read_csv(out / "results.csv")
    assert list(frame["status"]) == ["ok", "ok"]
    assert {"initial_p2_x", "optimized_n2_z", "normal_force_combined_finger2"} <= set(frame)
    # Without simulation the regrasp is the prediction: the combined squeeze is the palm-pose
    # optimum x 1.08, between the cube's bounds (test_palm_pose_search_...).
    required = frame["squeeze_required_optimized"].to_numpy()
    np.testing.assert_allclose(frame["squeeze_combined"], 1.08 * required, rtol=1e-6)
    assert np.all((27.944 < required) & (required < 38.6))
    capsys.readouterr()
    assert main(["run", "--hand", "four_finger", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert "four_finger" in err and "three_finger" in err
