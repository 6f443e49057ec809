"""The free 6-DoF palm and the Panda hand: grasps from any direction.

The Panda's six-direction bracket (holds at 1.08 f*, drops at 0.90 f*) is the acceptance test
of the faithful model, tests/test_panda_run.py; its description is tested in
tests/test_models.py. Here: an ACRONYM-convention pose, the table clearance, the input errors
and the parallel jaw tilted about its closing axis (the 2 kg cube at mu = 0.33:
f* = 2 x 9.81 / 0.66 = 29.73 N).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_grasp import GraspTrial, run_grasp_trial
from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.trials import validated

pytestmark = pytest.mark.slow

MASS, MU, G = 0.5, 0.33, 9.81
F_STAR = MASS * G / (2 * MU)
#: Shorter lift and hold than the default trial (the batch's, benchmarks/RESULTS.md "batch").
SHORT = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0, "log_period": 0.02}


def _frame(z_axis, x_axis) -> np.ndarray:
    """A rotation whose columns are x, z x x, z (right-handed) for unit z and x (x _|_ z)."""
    z, x = np.asarray(z_axis, float), np.asarray(x_axis, float)
    return np.column_stack([x, np.cross(z, x), z])


def _panda_pose(approach_O, closing_O, back_off: float = 0.0) -> list[list[float]]:
    """X_OH of the Panda hand approaching along ``approach_O`` with its fingers closing along
    ``closing_O`` (H_y), its grasp centre F ``back_off`` short of the cube's centre."""
    hand = load_hand("panda")
    z, y = np.asarray(approach_O, float), np.asarray(closing_O, float)
    R = np.column_stack([np.cross(y, z), y, z])  # H_x = H_y x H_z
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_H() - back_off * z
    return X.tolist()


@pytest.mark.usefixtures("drake_models_path")
def test_panda_acronym_pose_puts_the_pads_on_the_object():
    """An ACRONYM-convention pose (z approach, x closing; pads between z = 0.066 and 0.112 m)
    from the side: its origin 0.109 m from the cube's centre along -A_z (the palm clears the
    cube), closing along O_y.
    The pads must close on the two y faces, with outward normals +-O_y."""
    A = np.eye(4)
    A[:3, :3] = _frame(z_axis=(1, 0, 0), x_axis=(0, 1, 0))
    A[:3, 3] = [-0.109, 0.0, 0.0]
    trial = GraspTrial(
        hand="panda",
        scene="free",
        mass=MASS,
        hand_pose=A.tolist(),
        pose_convention="acronym",
        squeeze_force=1.5 * F_STAR,
        **SHORT,
    )
    result = run_grasp_trial(trial)
    assert result.held, result.summary()
    normals = sorted(round(float(c.normal[1])) for c in result.contacts)
    assert normals == [-1, 1]
    for contact in result.contacts:
        assert abs(abs(contact.position[1]) - 0.025) < 1e-3


@pytest.mark.parametrize("tilt_deg", [30.0, 60.0])
def test_parallel_jaw_tilted_about_its_closing_axis_holds_at_the_bound(tilt_deg):
    """The parallel jaw (2 kg cube, f* = 29.73 N) tilted about its closing axis O_y: the pads
    still sit on the y faces, gravity still lies in their tangent planes."""
    hand = load_hand("parallel_jaw")
    t = math.radians(tilt_deg)
    R = np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_H()
    f_star = 2.0 * G / (2 * MU)
    for factor, expect in ((1.08, True), (0.90, False)):
        trial = GraspTrial(
            scene="free", hand_pose=X.tolist(), squeeze_force=factor * f_star, **SHORT
        )
        result = run_grasp_trial(trial)
        assert result.status == "ok" and result.held == expect, (factor, result.summary())


@pytest.mark.usefixtures("drake_models_path")
def test_a_hand_pose_into_the_table_is_refused_naming_the_clearance():
    """The Panda from below the cube in the table scene: its fingers would be in the table."""
    pose = _panda_pose((0, 0, 1), (0, 1, 0))
    trial = GraspTrial(hand="panda", mass=MASS, hand_pose=pose, squeeze_force=10.0)
    with pytest.raises(GraspInputError, match=r"mm inside the table.*clearance -0\.\d+ m"):
        run_grasp_trial(trial)


@pytest.mark.usefixtures("drake_models_path")
def test_hand_pose_input_errors():
    good = _panda_pose((0, 0, -1), (1, 0, 0))
    bad_rotation = np.array(good)
    bad_rotation[:3, :3] *= 1.01
    cases = [
        ({"hand_pose": bad_rotation.tolist()}, "not a rigid transform"),
        ({"hand_pose": good, "pose_convention": "graspnet"}, "no pose convention 'graspnet'"),
        ({"hand_pose": good, "contact_targets": [[0, 0.025, 0], [0, -0.025, 0]]}, "not several"),
        ({"hand_pose": good, "scene": "moon"}, "scene"),
        ({"pose_convention": "acronym"}, "applies to hand_pose only"),
    ]
    for fields, message in cases:
        with pytest.raises(GraspInputError, match=message):
            validated(GraspTrial(hand="panda", mass=MASS, squeeze_force=10.0, **fields))
    with pytest.raises(GraspInputError, match="no pose convention 'acronym'"):
        validated(GraspTrial(hand_pose=good, pose_convention="acronym"))
