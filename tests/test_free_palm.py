"""The free 6-DoF palm and the Panda hand: grasps from any direction, bracketed by the bound.

A centred two-finger grasp of a cube whose closing axis is horizontal needs
f0 = m g / (2 mu) per finger whatever the approach direction: gravity lies in both contact
faces' tangent planes and both contacts are on their cones' boundary (thesis 4.2). The 0.5 kg
cube at mu = 0.33: f0 = 0.5 * 9.81 / 0.66 = 7.432 N, within the Panda's 20 N limit.

The Panda's pads cannot reach the centre of a 5 cm cube: Drake's model has 5 cm collision
spheres on the hand body whose top is at H_z = 0.08 m, the pads' centre at 0.1034 m, so a
centred grasp would press the palm 1.6 mm into the cube (and, from below, carry it). The grasp
is therefore backed off along its approach until the cube clears the palm by 2 mm (5.6 mm),
and the bound f* of that grasp is the force optimiser's per-pad optimum for the contact points
a probe trial measures (an independent formulation of the same physics): f0 from above and
below, about 1.2 f0 from the sides (the cube's weight then acts 3.6 mm from the pads' centre, a
moment the pads' friction must carry too). Each approach holds at 1.08 f* without slipping
and fails at 0.90 f*: from the sides it falls or pivots about the pads (by about 6 degrees,
until its weight hangs below them, 1.7 mm of slip over the hold: a lift test alone would call
that held); from below (+z) it slides the 2 mm down the pads onto the palm, which then carries
it (physics allows no drop there).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_grasp import GraspTrial, run_grasp_trial
from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand

pytestmark = pytest.mark.slow

MASS, MU, G = 0.5, 0.33, 9.81
F_STAR = MASS * G / (2 * MU)
#: Shorter lift and hold than the default trial (the batch's, benchmarks/RESULTS.md "batch").
SHORT = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0, "log_period": 0.02}


def _frame(z_axis, x_axis) -> np.ndarray:
    """A rotation whose columns are x, z x x, z (right-handed) for unit z and x (x _|_ z)."""
    z, x = np.asarray(z_axis, float), np.asarray(x_axis, float)
    return np.column_stack([x, np.cross(z, x), z])


#: How far the Panda grasp is backed off along its approach [m]: palm top 0.08 m + 2 mm
#: clearance + the cube's half edge, less the pads' centre 0.1034 m (module docstring).
BACK_OFF = 0.08 + 0.002 + 0.025 - 0.1034


def _panda_pose(approach_O, closing_O, back_off: float = BACK_OFF) -> list[list[float]]:
    """X_OH of the Panda hand approaching along ``approach_O`` with its fingers closing along
    ``closing_O`` (H_y), its grasp centre F ``back_off`` short of the cube's centre."""
    hand = load_hand("panda")
    z, y = np.asarray(approach_O, float), np.asarray(closing_O, float)
    R = np.column_stack([np.cross(y, z), y, z])  # H_x = H_y x H_z
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_H() - back_off * z
    return X.tolist()


def _pad_bound(result) -> float:
    """The largest per-finger force of the per-pad optimum for the measured points."""
    from drake_grasp import load_object
    from drake_grasp.force.point_models import optimize_pad_forces

    cube = load_object("cube", mass=MASS)
    points = [c.points for c in result.hold_contacts]
    return float(np.max(optimize_pad_forces(points, cube.weight_wrench(), cube.friction)))


def _sink(result) -> float:
    """How far [m] the object moved relative to the fingers from its release to the end."""
    logs = result.logs
    start = logs[logs["phase"] == "close"].iloc[-1]
    end = logs.iloc[-1]
    columns = ["p_MO_x", "p_MO_y", "p_MO_z"]
    return float(np.linalg.norm(end[columns].to_numpy(float) - start[columns].to_numpy(float)))


#: (approach, closing axis) pairs: the closing axis is horizontal in every one.
APPROACHES = {
    "+x": ((1, 0, 0), (0, 1, 0)),
    "-x": ((-1, 0, 0), (0, 1, 0)),
    "+y": ((0, 1, 0), (1, 0, 0)),
    "-y": ((0, -1, 0), (1, 0, 0)),
    "+z": ((0, 0, 1), (0, 1, 0)),
    "-z": ((0, 0, -1), (1, 0, 0)),
}


@pytest.mark.usefixtures("drake_models_path")
@pytest.mark.parametrize("direction", sorted(APPROACHES))
def test_panda_holds_above_and_drops_below_the_bound_from_every_direction(direction):
    pose = _panda_pose(*APPROACHES[direction])

    def trial(squeeze):
        return run_grasp_trial(
            GraspTrial(
                hand="panda",
                scene="free",
                mass=MASS,
                hand_pose=pose,
                squeeze_force=squeeze,
                **SHORT,
            )
        )

    probe = trial(1.5 * F_STAR)
    assert probe.held, probe.summary()
    f_star = _pad_bound(probe)
    assert F_STAR * 0.999 <= f_star <= 1.25 * F_STAR
    held, dropped = trial(1.08 * f_star), trial(0.90 * f_star)
    assert held.status == "ok" and held.held, (f_star, held.summary())
    assert held.slip < 1e-3 and _sink(held) < 5e-4
    np.testing.assert_allclose(held.normal_forces, 1.08 * f_star, rtol=0.02)
    assert dropped.status == "ok", dropped.summary()
    if direction == "+z":  # from below: it slides onto the palm (module docstring)
        assert dropped.held and _sink(dropped) > 1.5e-3
    else:
        slipped = dropped.slip > 5e-4 or dropped.slip_angle > math.radians(1.0)
        assert not dropped.held or slipped, (f_star, dropped.summary())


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
            GraspTrial(hand="panda", mass=MASS, squeeze_force=10.0, **fields).validated()
    with pytest.raises(GraspInputError, match="no pose convention 'acronym'"):
        GraspTrial(hand_pose=good, pose_convention="acronym").validated()


@pytest.mark.usefixtures("drake_models_path")
def test_panda_description_is_read_from_the_urdf():
    """Numbers from panda_hand.urdf: effort 20 N, travel 0.045 m per finger, finger joints at
    z = 0.0584 m with pad spheres at z = 0.04 and 0.05 m in the finger frames."""
    hand = load_hand("panda")
    assert hand.max_force == 20.0 and hand.finger_travel == 0.045
    assert list(hand.signs()) == [1.0, -1.0]
    np.testing.assert_allclose(hand.grasp_centre_H(), [0.0, 0.0, 0.0584 + 0.045])
    with pytest.raises(GraspInputError, match="exceeds the panda finger force limit 20 N"):
        hand.check_squeeze(25.0)
    # ACRONYM's frame: A_x = H_y (closing), A_z = H_z (approach).
    X_HA = hand.pose_conventions["acronym"]
    np.testing.assert_allclose(X_HA[:3, 0], [0, 1, 0])
    np.testing.assert_allclose(X_HA[:3, 2], [0, 0, 1])
