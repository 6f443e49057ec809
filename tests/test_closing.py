"""The field's 6-DoF closing and the graded labels (issue 24, items 2, 3 and 6).

The closing: the hand fully open at the grasp pose, the fingers squeezing until they stop,
no precondition on the object's shape. Numbers derived by hand:

* A centred grasp of the cube is mirror-symmetric about the plane between the pads: both
  fingers start at the same opening, are driven by the same force and reach the cube's faces
  at the same step, so their pushes cancel and the weightless cube does not move during the
  closing (exactly, up to rounding: the bound 1 um is far above rounding, 1e-16 x 0.05 m, and
  far below what one step of asymmetry would give, v dt = 0.2 m/s x 4 ms = 0.8 mm at the
  closing speed). With the object held (its joint locked) the closing motion is zero by
  construction.
* The lift load: the minimum-jerk lift of h in T peaks at 10 / sqrt(3) h / T^2 upward, so the
  fingers carry m (g + 5.7735 h / T^2) = 0.5 (9.81 + 0.57735) = 5.1937 N (h = 0.1 m, T = 1 s).
* The shake's legs (5 cm at 3 Hz, 0.5 rad at 2 Hz): a translation along the vertical peaks at
  m (g + (A / 2) (2 pi f)^2) = m (9.81 + 8.883); along a horizontal axis at
  m sqrt(g^2 + 8.883^2); a rotation about the vertical of an object 0.1 m from the axis at
  m sqrt(g^2 + (0.1 alpha)^2) with alpha = (0.5 / 2) (4 pi)^2 = 39.48 rad/s^2 (at the start of
  each cycle, when the angular speed, hence the centripetal part, is zero; the centripetal
  peak 0.1 (pi)^2 ... ^2 = 0.99 m/s^2 is smaller).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from drake_grasp.sim.graded import (
    GRADED_COLUMNS,
    MIN_JERK_PEAK,
    load_survived,
    phase_load,
)
from drake_grasp.sim.protocols import Disturb6, Shake
from drake_grasp.trials import validated

G, MASS = 9.81, 0.5
#: A short free-scene trial (the protocols' tests' step).
FAST = {"time_step": 4e-3, "log_period": 0.04, "lift_duration": 1.0, "hold_duration": 0.5}


def _loads_trial(**fields):
    base = dict(
        lift_height=0.1,
        lift_duration=1.0,
        shake=Shake(),
        disturb6=Disturb6(),
        disturbance=None,
    )
    base.update(fields)
    return SimpleNamespace(**base)


def test_phase_loads_by_hand():
    trial = _loads_trial()
    top_down = np.diag([-1.0, 1.0, -1.0])  # H_z down, H_x horizontal

    def load(name, p_HO=(0.0, 0.0, 0.0), R=top_down, gravity=G):
        return phase_load(name, trial, MASS, gravity, R, np.array(p_HO))

    assert MIN_JERK_PEAK == pytest.approx(5.7735, abs=1e-4)
    assert load("lift") == pytest.approx(MASS * (G + 0.57735), rel=1e-4)
    assert load("hold") == pytest.approx(MASS * G)
    peak = 0.5 * 0.05 * (2 * math.pi * 3.0) ** 2  # 8.883 m/s^2
    assert load("shake_translate_z") == pytest.approx(MASS * (G + peak), rel=1e-4)
    assert load("shake_translate_x") == pytest.approx(MASS * math.hypot(G, peak), rel=1e-4)
    # A rotation about the hand origin does not move an object centred there.
    assert load("shake_rotate_x") == pytest.approx(MASS * G, rel=1e-9)
    alpha = 0.25 * (4 * math.pi) ** 2
    about_vertical = load("shake_rotate_z", p_HO=(0.1, 0.0, 0.0))
    assert about_vertical == pytest.approx(MASS * math.hypot(G, 0.1 * alpha), rel=1e-3)
    assert load("disturb+y", gravity=0.0) == pytest.approx(MASS * 10.0)


def test_load_survived_counts_the_load_phases_before_the_failure():
    loads = {"lift": 5.2, "hold": 4.9, "shake_translate_x": 9.3, "shake_translate_y": 7.0}
    phases = ["release", "lift", "hold", "shake_translate_x", "shake_translate_y"]
    assert load_survived(phases, None, loads) == 9.3
    assert load_survived(phases, "shake_translate_x", loads) == 5.2
    assert load_survived(phases, "lift", loads) == 0.0  # the first load phase failed
    # The release is not a load phase: failing there survives nothing.
    assert load_survived(["release"], "release", loads) == 0.0


# ----------------------------------------------------------------------------- simulated


def _top_down_pose(offset=(0.0, 0.0, 0.0)) -> list[list[float]]:
    """The Panda from above, closing along O_x, its grasp centre at ``offset`` from O."""
    from drake_grasp.hands import load_hand

    hand = load_hand("panda")
    R = np.diag([-1.0, 1.0, -1.0]) @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ hand.grasp_centre_H() + np.asarray(offset, float)
    return X.tolist()


def _cube_trial(**fields):
    from drake_grasp import GraspTrial

    base = dict(
        hand="panda",
        scene="free",
        mass=MASS,
        squeeze_force=20.0,
        hand_pose=_top_down_pose(),
        max_back_off=0.02,  # until the palm clears the cube, whatever the palm's model
        **FAST,
    )
    base.update(fields)
    return GraspTrial(**base)


def _finite_graded(result, held: bool) -> None:
    for name in GRADED_COLUMNS:
        value = getattr(result, name)
        if name == "failure_time" and held:
            assert math.isnan(value)
        else:
            assert math.isfinite(value), (name, value)


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_a_centred_cube_grasp_holds_and_does_not_move_while_closing():
    from drake_grasp import run_grasp_trial

    free = run_grasp_trial(_cube_trial())
    assert free.status == "ok" and free.held, free.summary()
    assert free.closing_stopped and free.closing_duration < 1.0
    _finite_graded(free, held=True)
    assert free.motion_closing_linear < 1e-6 and free.motion_closing_angular < 1e-4
    assert free.load_survived == pytest.approx(MASS * (G + 0.57735), rel=1e-3)
    held = run_grasp_trial(_cube_trial(object_during_closing="held"))
    assert held.status == "ok" and held.held, held.summary()
    assert held.motion_closing_linear < 1e-12 and held.motion_closing_angular < 1e-9
    _finite_graded(held, held=True)


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_fingers_that_close_on_nothing_give_a_dropped_verdict():
    """The hand 10 cm beside the cube: the fingers close to their limit and stop; the lift
    then finds no finger pressing (dropped at the first log step of the lift)."""
    from drake_grasp import run_grasp_trial

    result = run_grasp_trial(_cube_trial(hand_pose=_top_down_pose((0.0, 0.10, 0.0))))
    assert result.status == "ok" and not result.held, result.summary()
    assert result.closing_stopped
    assert result.outcome.failed_at == "lift"
    _finite_graded(result, held=False)
    assert result.motion_closing_linear < 1e-9  # nothing touched the weightless cube
    assert 0.0 < result.failure_time <= 0.1 + 1.0  # in the release's settle or the lift
    assert result.load_survived == 0.0


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_a_non_convex_object_the_closing_lines_refused_gets_a_verdict(tmp_path, monkeypatch):
    """An octagonal tube (r 4.0-4.5 cm, 6 cm tall) grasped across its wall with the grasp
    centre 1.5 mm outside it: the closing-line precondition measured from the centre of mass
    (the centre is outside the material) found the far side of the wall 4.5 cm away, beyond
    the Panda's 4 cm travel, and refused the grasp; the 6-DoF closing simulates it."""
    import trimesh
    from pydrake.math import RigidTransform

    from drake_grasp import load_object, run_grasp_trial
    from drake_grasp.hands import load_hand
    from drake_grasp.sim.grasp_pose import closing_half_width

    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "tube.obj"
    trimesh.creation.annulus(r_min=0.04, r_max=0.045, height=0.06, sections=8).export(str(path))
    hand = load_hand("panda")
    pose = np.array(_top_down_pose((0.0465, 0.0, 0.0)))
    tube = load_object(str(path), mass=0.1)
    p_OF = pose[:3, :3] @ hand.grasp_centre_H() + pose[:3, 3]
    old = closing_half_width(tube, RigidTransform(), p_OF, hand.closing_directions(pose[:3, :3]))
    assert old >= hand.finger_travel  # what made the old closing refuse it
    result = run_grasp_trial(
        _cube_trial(
            object=str(path),
            mass=0.1,
            object_pose=[0.0, 0.0, 0.5, 0.0, 0.0, 0.0],
            hand_pose=pose.tolist(),
            max_back_off=0.04,
        )
    )
    assert result.status == "ok", result.summary()
    assert isinstance(result.held, bool)
    _finite_graded(result, held=result.held)


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_the_lift_is_measured_from_where_the_closing_left_the_object(tmp_path, monkeypatch):
    """A 2 cm cube 2.5 cm above the grasp centre of a Panda closing vertically (approach
    along O_x, closing line along O_z): the upper finger touches first and pushes the
    weightless cube down until the lower one meets it, so the closing ends with the cube
    near the grasp centre, 2.5 cm below where the trial started (the coupled fingers meet
    at the centre: by hand). Held in the lift, it rises the lift's 10 cm from there, but
    only about 7.5 cm from its start: below ``lift_height - held_tolerance`` = 8 cm, which
    a verdict measured from the trial's start would call "not held"."""
    import trimesh

    from drake_grasp import run_grasp_trial
    from drake_grasp.hands import load_hand

    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "small_cube.obj"
    trimesh.creation.box(extents=(0.02, 0.02, 0.02)).export(str(path))
    hand = load_hand("panda")
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # H_y = O_z, H_z = O_x
    pose = np.eye(4)
    pose[:3, :3] = R
    pose[:3, 3] = -R @ hand.grasp_centre_H() + np.array([0.0, 0.0, -0.025])
    result = run_grasp_trial(
        _cube_trial(
            object=str(path),
            mass=0.1,
            object_pose=[0.0, 0.0, 0.5, 0.0, 0.0, 0.0],  # O = W turned: not its rest pose
            hand_pose=pose.tolist(),
            max_back_off=0.0,
        )
    )
    assert result.status == "ok", result.summary()
    z = result.logs["object_z"].to_numpy()
    pushed = z[0] - result.logs.loc[result.logs["phase"] == "lift", "object_z"].iloc[0]
    assert pushed == pytest.approx(0.025, abs=0.004)  # the closing's push, by hand
    assert z[-1] - z[0] < 0.1 - 0.02  # short of the lift from the trial's start ...
    assert result.lift == pytest.approx(0.1, abs=0.005)  # ... not from the lift's start
    assert result.held, result.summary()


# ----------------------------------------------------------------------------- rows


def _task(**fields):
    from drake_grasp.field.label import LabelTask

    base = dict(
        grasp_id=7,
        grasp_index=7,
        X_OH=np.eye(4).tolist(),
        source_label=1,
        object="cube",
        scale=1.0,
        mass=None,
        friction=None,
        hand="panda",
        protocol="lift",
        squeeze=20.0,
    )
    base.update(fields)
    return LabelTask(**base)


def raising_work(task, _options, _replay_dir) -> dict:
    raise RuntimeError(f"grasp {task.grasp_index} broke")


def test_error_and_interrupted_rows_keep_grasp_index_and_source_label():
    from drake_grasp.pipeline.executors import Task, _error_row, interrupted_row
    from drake_grasp.pipeline.run import run_jobs

    rows = run_jobs([_task(), _task(grasp_id=8, grasp_index=3, source_label=0)], None, 1,
                    work=raising_work)  # fmt: skip
    assert [r["status"] for r in rows] == [
        "worker error: RuntimeError: grasp 7 broke",
        "worker error: RuntimeError: grasp 3 broke",
    ]
    assert [(r["grasp_id"], r["grasp_index"], r["source_label"]) for r in rows] == [
        (7, 7, 1),
        (8, 3, 0),
    ]
    task = Task(0, _task(grasp_index=5, source_label=None), None)
    for row in (interrupted_row(task, "stopped"), _error_row(task, "boom")):
        assert (row["grasp_index"], row["source_label"]) == (5, None)


def test_a_grasp_the_trial_refuses_is_a_refused_row_not_an_error():
    """A hand pose that is not a rigid transform (scaled by 2) is refused by the trial's
    validation: label_one returns its row, the grasp's identity kept, no verdict."""
    from drake_grasp.field.label import label_one

    row = label_one(_task(X_OH=(2.0 * np.eye(4)).tolist()))
    assert row["status"].startswith("refused: ") and "hand_pose" in row["status"]
    assert (row["grasp_index"], row["source_label"], row["held_lift"]) == (7, 1, None)
    assert all(math.isnan(row[name]) for name in GRADED_COLUMNS)


def test_closing_input_errors():
    from drake_grasp import GraspTrial
    from drake_grasp.errors import GraspInputError

    with pytest.raises(GraspInputError, match="object_during_closing"):
        validated(GraspTrial(scene="free", object_during_closing="glued"))
    with pytest.raises(GraspInputError, match="close_timeout"):
        validated(GraspTrial(scene="free", close_timeout=0.0))


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_the_closing_speed_limits_the_fingers_and_not_the_squeeze():
    """``closing_speed`` v adds the damping b = F / v to each finger joint while it closes: a
    finger pushed by F from rest under linear damping never exceeds F / b = v (implicit
    Euler too: v_{n+1} = (m v_n + h F) / (m + h b) < F / b), so the 2 cm from the open pad to
    the cube's face take at least 0.02 / 0.2 = 0.1 s; stalled, the finger presses with F."""
    from drake_grasp import run_grasp_trial

    result = run_grasp_trial(_cube_trial(closing_speed=0.2))  # 10 steps per log step
    assert result.status == "ok" and result.held, result.summary()
    close = result.logs[result.logs["phase"].isin(["init", "close"])]
    for finger in ("left", "right"):
        opening = close[f"{finger}_opening"].to_numpy()
        speed = np.abs(np.diff(opening)) / np.diff(close["time"].to_numpy())
        assert speed.max() <= 0.2 * (1.0 + 1e-6), speed.max()
    assert result.closing_duration >= 0.1
    np.testing.assert_allclose(result.normal_forces, 20.0, rtol=0.02)
