"""One grasp frame G for every two-finger hand (issue 26, item 2): each hand's X_HG read from
its model, the file conventions as X_HA, ``pose_convention="grasp_centre"`` and relabelling a
grasp set recorded for another hand (``label --source-hand``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.field.grasp_set import GraspSet
from drake_grasp.field.label import task_poses
from drake_grasp.hands import load_hand

TWO_FINGER = ("parallel_jaw", "panda", "panda_hydroelastic", "robotiq_2f_85")


def _pose(rpy, p) -> np.ndarray:
    from drake_grasp.geometry.transforms import rotation_from_rpy

    X = np.eye(4)
    X[:3, :3] = rotation_from_rpy(*rpy)
    X[:3, 3] = p
    return X


def _pad_centres_from_the_sdf(hand) -> np.ndarray:
    """(2, 3): each finger's pad centre in H at the model's q = 0, read from the SDF alone:
    the mean of its pad spheres' centres (or its rubber-tip box's centre), plus the finger
    link's pose (the fingers' links sit in H with no rotation in these models)."""
    from drake_grasp.model_io.sdf import read_sdf

    facts = read_sdf(hand.model_url)
    centres = []
    for body in hand.finger_bodies:
        link = facts.link(body)
        spheres = [g for g in link.collisions if g.kind == "sphere" and g.name.startswith("pad_")]
        boxes = [g for g in link.collisions if g.kind == "box" and g.name == "rubber_tip"]
        local = np.mean([g.pose[:3] for g in (spheres or boxes)], axis=0)
        np.testing.assert_allclose(link.pose[3:], 0.0, atol=1e-12)
        centres.append(np.asarray(link.pose[:3], float) + local)
    return np.array(centres)


@pytest.mark.parametrize("name", ["parallel_jaw", "panda", "panda_hydroelastic"])
def test_the_grasp_frame_sits_between_the_pads_of_the_model(name):
    hand = load_hand(name)
    X = hand.X_HG
    np.testing.assert_allclose(X[:3, :3].T @ X[:3, :3], np.eye(3), atol=1e-15)
    assert np.linalg.det(X[:3, :3]) == pytest.approx(1.0)
    pads = _pad_centres_from_the_sdf(hand)
    # origin midway between the pads (the faces are the same distance inside each centre)
    np.testing.assert_allclose(X[:3, 3], pads.mean(axis=0), atol=1e-12)
    # x from the first finger's pad towards the second's, z the approach
    d = pads[1] - pads[0]
    np.testing.assert_allclose(X[:3, 0], d / np.linalg.norm(d), atol=1e-12)
    np.testing.assert_allclose(X[:3, 2], hand.approach_direction_H(), atol=1e-15)


def test_the_grasp_frames_by_hand():
    # Parallel jaw: pads 0.1 m below the palm along -P_z, the right finger at -P_y.
    pj = load_hand("parallel_jaw").X_HG
    np.testing.assert_allclose(pj[:3, :3], [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], atol=1e-15)
    np.testing.assert_allclose(pj[:3, 3], [0, 0, -0.1], atol=1e-15)
    # Panda: ACRONYM's axes at the pads' centre, 0.0584 + 0.04525 m along H_z.
    panda = load_hand("panda")
    np.testing.assert_allclose(panda.X_HG[:3, :3], panda.pose_conventions["acronym"][:3, :3])
    np.testing.assert_allclose(panda.X_HG[:3, 3], [0, 0, 0.0584 + 0.04525], atol=1e-12)
    # Robotiq: the same axes, the pads' centre (open) at 0.130324 m.
    robotiq = load_hand("robotiq_2f_85").X_HG
    np.testing.assert_allclose(robotiq[:3, :3], panda.X_HG[:3, :3], atol=1e-15)
    # Hands with more than two fingers have no closing axis: no G.
    assert load_hand("three_finger").X_HG is None
    with pytest.raises(GraspInputError, match="no grasp frame"):
        load_hand("three_finger").grasp_frame_of(np.eye(4))


def test_the_graspgen_conventions_are_the_configs_depths():
    """GraspGen's base link is ``depth`` behind the TCP (config/grippers/*.yaml): for the
    2F-85 that is the model's base link itself (its pads' centre is at 0.130324 m), for the
    Franka 1.62 mm behind panda_hand (0.10365 - 0.10527314 m)."""
    robotiq = load_hand("robotiq_2f_85")
    X = robotiq.pose_conventions["graspgen"]
    np.testing.assert_allclose(X[:3, 3], 0.0, atol=1e-9)
    np.testing.assert_allclose(X[:3, :3], robotiq.X_HG[:3, :3])
    panda = load_hand("panda")
    X = panda.pose_conventions["graspgen"]
    np.testing.assert_allclose(X[:3, 3], [0, 0, 0.10365 - 0.10527314], atol=1e-12)
    assert "graspgen" not in load_hand("parallel_jaw").frame_conventions()


def test_an_acronym_pose_and_its_grasp_frame_give_the_same_hand_pose():
    panda = load_hand("panda")
    rng = np.random.default_rng(3)
    for _ in range(20):
        X_OA = _pose(rng.uniform(-math.pi, math.pi, 3), rng.uniform(-0.2, 0.2, 3))
        from_acronym = panda.hand_frame_of(X_OA, "acronym")
        # A and G share their axes; G is 0.10365 m along the approach (worked by hand).
        X_OG = X_OA @ _pose((0, 0, 0), (0, 0, 0.10365))
        from_grasp = panda.hand_frame_of(X_OG, "grasp_centre")
        np.testing.assert_allclose(from_grasp, from_acronym, atol=1e-12, rtol=0)


def test_relabelling_a_panda_grasp_for_the_parallel_jaw_keeps_the_pads_centre():
    panda, jaw = load_hand("panda"), load_hand("parallel_jaw")
    rng = np.random.default_rng(5)
    X_MA = np.array([_pose(rng.uniform(-3, 3, 3), rng.uniform(-0.1, 0.1, 3)) for _ in range(6)])
    grasps = GraspSet(
        poses=X_MA, source_path=Path("x.h5"), source_format="acronym", grasp_ids=np.arange(6)
    )
    X_OM = _pose((0, 0, 0), (0.01, -0.02, 0.03))
    X_OG, convention = task_poses(grasps, X_OM, source_hand="panda")
    assert convention == "grasp_centre"
    for X_ma, X_og in zip(X_MA, X_OG):
        X_OH_panda = panda.hand_frame_of(X_OM @ X_ma, "acronym")
        X_OH_jaw = jaw.hand_frame_of(X_og, "grasp_centre")
        centre = X_OH_panda[:3, :3] @ panda.grasp_centre_H() + X_OH_panda[:3, 3]
        jaw_centre = X_OH_jaw[:3, :3] @ jaw.grasp_centre_H() + X_OH_jaw[:3, 3]
        np.testing.assert_allclose(jaw_centre, centre, atol=1e-12)
        # the same approach and closing axis (Panda's H_z and -H_y; the jaw's -P_z and -P_y)
        np.testing.assert_allclose(X_OH_jaw[:3, 2], -X_OH_panda[:3, 2], atol=1e-12)
        np.testing.assert_allclose(X_OH_jaw[:3, 1], X_OH_panda[:3, 1], atol=1e-12)
    # Without --source-hand the poses stay in the set's convention.
    same, convention = task_poses(grasps, X_OM)
    assert convention == "acronym"
    np.testing.assert_allclose(same, X_OM @ X_MA, atol=0)
    with pytest.raises(GraspInputError, match="no grasp frame"):
        task_poses(grasps, X_OM, source_hand="three_finger")


_angles = st.floats(-math.pi, math.pi, allow_nan=False)
_offsets = st.floats(-0.5, 0.5, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(TWO_FINGER),
    st.tuples(_angles, _angles, _angles),
    st.tuples(_offsets, _offsets, _offsets),
)
def test_every_convention_round_trips(name, rpy, p):
    """X_OH -> X_OA in each convention -> X_OH, and X_OG -> X_OH -> X_OG, to round-off."""
    hand = load_hand(name)
    X_OH = _pose(rpy, p)
    for convention, X_HA in hand.frame_conventions().items():
        back = hand.hand_frame_of(X_OH @ X_HA, convention)
        np.testing.assert_allclose(back, X_OH, atol=1e-12, rtol=0)
    X_OG = hand.grasp_frame_of(X_OH)
    np.testing.assert_allclose(X_OG, X_OH @ hand.X_HG, atol=1e-15, rtol=0)
    np.testing.assert_allclose(hand.hand_frame_of(X_OG, "grasp_centre"), X_OH, atol=1e-12, rtol=0)


@pytest.mark.slow
def test_one_grasp_frame_closes_every_hand_on_the_same_place(tmp_path):
    """A Panda ACRONYM grasp across a 4 x 5 x 6 cm box's 4 cm width, relabelled for the
    parallel jaw and the Robotiq through G: each hand holds the 0.2 kg box in the lift, its
    pads on the two 4 cm faces (x = +-0.02 m); the Panda's and the jaw's contacts' midpoint at
    the box centre (measured 0.2 and 0.5 mm). The Robotiq's G is its pads' centre fully open,
    and its pads move 12.2 mm along the approach as they close to 4 cm: their contacts were
    measured 7 mm off the centre along the approach and 6 mm either side across it, which
    is the linkage's closing, not the frame (docs/hands.md, "Robotiq 2F-85")."""
    import trimesh

    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.field.grasp_set import ObjectReference
    from drake_grasp.field.label import LabelOptions, build_tasks
    from drake_grasp.field.protocols import LABEL_TRIAL

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box([0.04, 0.05, 0.06]).export(str(tmp_path / "meshes" / "box.obj"))
    X_MA = np.eye(4)
    X_MA[:3, :3] = np.diag([1.0, -1.0, -1.0])  # from above, closing along the box's x
    X_MA[:3, 3] = [0.0, 0.0, 0.10365]  # ACRONYM's origin: G at the box centre
    mesh = tmp_path / "meshes" / "box.obj"
    grasps = GraspSet(
        poses=X_MA[None],
        source_path=tmp_path / "box.h5",
        source_format="acronym",
        grasp_ids=np.arange(1),
        object=ObjectReference(mesh, 1.0, 0.2, 0.5, "meshes/box.obj"),
    )
    for hand, source in [("panda", None), ("parallel_jaw", "panda"), ("robotiq_2f_85", "panda")]:
        (task,) = build_tasks(grasps, LabelOptions(hand=hand, source_hand=source, squeeze=30.0))
        trial = GraspTrial(
            object=task.object,
            mass=0.2,
            friction=0.5,
            hand=hand,
            scene="free",
            hand_pose=task.X_OH,
            pose_convention=task.pose_convention,
            squeeze_force=30.0,
            protocol="lift",
            reuse_scene=True,
            **LABEL_TRIAL,
        )
        result = run_grasp_trial(trial)
        assert result.status == "ok" and result.held, hand
        assert result.status == "ok" and result.held, hand
        points = np.array([c.position for c in result.contacts])
        np.testing.assert_allclose(np.sort(points[:, 0]), [-0.02, 0.02], atol=1.5e-3)
        if hand != "robotiq_2f_85":  # its pads rise 12.2 mm as they close (docs/hands.md)
            np.testing.assert_allclose(points.mean(axis=0)[1:], 0.0, atol=1e-3)
