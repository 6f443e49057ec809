"""Simulated grasp trials: approach and close, optional regrasp, optional force control, lift,
hold, optional disturbance (docs/simulation.md).

A trial builds the scene of :mod:`drake_grasp.sim.scene` and advances a Simulator phase by phase in
chunks of ``log_period``; after every chunk it records the logs and checks the physics (NaN
state, runaway object velocity). A ``RuntimeError`` from the simulator, a NaN or a runaway ends
the trial with a failure ``status``: no physics failure escapes :func:`run_grasp_trial`.

Measured quantities (frames as in :mod:`drake_grasp.sim.scene`):

* ``slip``: the object's motion relative to the fingers over the hold,
  ``|p_MO(t_end) - p_MO(t_start)|`` where M is the mean of the finger frames (the midpoint of
  the two pad faces of the parallel jaw) with the palm's orientation (p_MO expressed in M, so
  a rigid motion of hand + object is not slip).
* ``held``, one rule for every hand: the trial ran to its end without a physics failure or a
  drop, every finger presses on the object with more than ``HELD_FORCE`` = 0.5 N (the mean
  over the last 0.2 s) and the object rose by at least ``lift_height - held_tolerance`` from
  its height as the lift started (it followed the palm; measured from there, not from the
  trial's start, because the closing may push a floating object down or up before the lift);
  docs/hands.md, "One held rule".
* a collision at the start: the open hand overlapping the object deeper than
  ``max_initial_penetration`` at the grasp pose is not simulated; ``start_collision`` makes it
  a refusal (``status`` says why) or a failure (``status`` "ok", not held,
  ``outcome.failed_at`` "collision at start").
* ``normal_forces``: the FingerContactSensor's per-finger compressive forces at the end of the
  trial (mean over the last ``0.2 s`` of the hold, or of the settle after a disturbance),
  ``commanded_forces`` the squeeze commands then.

The squeeze needed by a centred two-finger grasp of the thesis cube is the bound of thesis 4.2
(force balance along gravity, both contacts on their friction cones' boundary):
``2 mu f_n = m g`` i.e. ``f* = m g / (2 mu) = 2.0 * 9.81 / 0.66 = 29.73 N``.
"""

import json
import math
import time
from collections import OrderedDict
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp.sim.contracts import Hand
from drake_grasp.sim.graded import (
    GRADED_COLUMNS,
    is_load_phase,
    load_survived,
    phase_load,
    phases_after,
)
from drake_grasp.sim.protocols import (
    ProtocolOutcome,
    disturb6,
    object_in_hand,
    relative_motion,
    shake,
)
from drake_grasp.sim.scene import (
    Scene,
    SceneConfig,
    build_scene,
    object_pose_transform,
)
from drake_grasp.sim.trial_runner import HELD_FORCE, Dropped, PhysicsFailure, TrialRunner
from drake_grasp.sim.trial_types import (
    COLLISION_AT_START,
    Disturbance,
    GraspTrial,
    TrialResult,
)

#: Scenes built in this process, by configuration: a trial without controllers or Meshcat
#: reuses one (a new Simulator, so a fresh context: every trial sets its state, parameters,
#: palm segment and finger commands before simulating) instead of rebuilding the diagram. A
#: worker process or Ray actor so builds its scene once per batch.
_SCENES: OrderedDict = OrderedDict()
_SCENES_KEPT = 4


def _scene_for(
    config: SceneConfig, force_factory, residual_factory, hand: Hand, rest_opening: float
) -> Scene:
    if force_factory is not None or residual_factory is not None or config.meshcat:
        return build_scene(
            config,
            force_controller_factory=force_factory,
            residual_controller_factory=residual_factory,
            hand=hand,
            rest_opening=rest_opening,
        )
    key = json.dumps([asdict(config), rest_opening], sort_keys=True)  # the scene's inputs
    scene = _SCENES.pop(key, None)
    if scene is None:
        scene = build_scene(config, hand=hand, rest_opening=rest_opening)
    _SCENES[key] = scene
    while len(_SCENES) > _SCENES_KEPT:
        _SCENES.popitem(last=False)
    return scene


def clear_scene_cache() -> None:
    """Forget the scenes kept for reuse (the next trial builds its scene)."""
    _SCENES.clear()


def scene_config_of(trial: GraspTrial) -> SceneConfig:
    """The scene ``trial`` runs in: its object, hand and physics settings, the object wrench
    when a protocol or the closing pushes the object, the trial's gravity (none for
    disturb6)."""
    return SceneConfig(
        kind=trial.scene,
        object_pose=trial.object_pose,
        object=trial.object,
        hand=trial.hand,
        scale=trial.scale,
        mass=trial.mass,
        friction=trial.friction,
        time_step=trial.time_step,
        log_period=trial.log_period,
        meshcat=trial.meshcat or trial.replay_path is not None,
        object_wrench=(
            trial.disturbance is not None or trial.protocol == "disturb6" or _floats(trial)
        ),
        gravity=0.0 if trial.protocol == "disturb6" else float(trial.gravity),
    )


def run_grasp_trial(trial: GraspTrial, hand: Hand, rest_opening: float) -> TrialResult:
    """Simulate one grasp trial; physics failures come back as ``status``, never raised.

    Input errors (a bad ``trial``) raise GraspInputError before anything is simulated. The
    hand's :meth:`~drake_grasp.hands.base.Hand.closing` puts the hand on the object and closes
    it (the closing lines of a prismatic hand, :mod:`~drake_grasp.sim.prismatic_closing`; the
    fingertip IK of a fingertip hand, :mod:`~drake_grasp.sim.fingertip_closing`); the release
    of the free scene, the lift, the hold, the protocols, the replay and the verdict are the
    same for every hand.

    ``hand``: the resolved :class:`~drake_grasp.hands.base.Hand` that ``trial.hand`` names
    and ``rest_opening`` the opening a file object's rest pose fits
    (:meth:`~drake_grasp.sim.object_spec.ObjectSpec.grasp_object`), both resolved once per
    job above ``sim/``; a caller with a hand spec only:
    :func:`drake_grasp.trials.run_grasp_trial`.
    """
    trial = trial.validated(hand, rest_opening)
    wall_start = time.perf_counter()
    grasp_object = trial.grasp_object(hand, rest_opening)
    scene_config = scene_config_of(trial)
    X_WO = object_pose_transform(scene_config.rest_pose(hand, rest_opening))
    closing = hand.closing(trial, grasp_object, X_WO)
    force_factory = closing.force_controller_factory()
    residual_factory = closing.residual_controller_factory()
    if trial.reuse_scene:
        scene = _scene_for(scene_config, force_factory, residual_factory, hand, rest_opening)
    else:
        scene = build_scene(
            scene_config,
            force_controller_factory=force_factory,
            residual_controller_factory=residual_factory,
            hand=hand,
            rest_opening=rest_opening,
        )
    runner = TrialRunner(trial, scene)
    pctx = runner.plant_context
    refused = closing.place(runner)
    if refused is not None:
        collided = closing.penetration > trial.max_initial_penetration
        if collided and trial.start_collision == "fail":  # a verdict: not held
            return _not_simulated(trial, hand, "ok", closing, wall_start, COLLISION_AT_START)
        return _not_simulated(trial, hand, refused, closing, wall_start)
    free_object = scene_config.kind == "free" and scene.object_joint is not None
    if free_object and trial.object_during_closing == "held":
        scene.object_joint.Lock(pctx)
    weightless = free_object and _floats(trial)
    if weightless:  # its weight cancelled at its centre of mass until the closing ends
        weight = scene.object_body.get_mass(pctx) * scene_config.gravity
        _set_object_force(runner, [0.0, 0.0, weight])
    if scene.visualizer is not None:
        scene.visualizer.StartRecording()

    status, contacts, regrasp = "ok", [], None
    hold_contacts: list = []
    hold_start = None
    dropped = False
    outcome, in_hand = ProtocolOutcome(), None
    grasp_in_hand, closing_end = getattr(closing, "X_HO_grasp", None), None
    t_protocol = float("nan")
    try:
        runner.simulator.Initialize()
        runner.record()
        if grasp_in_hand is None:
            grasp_in_hand = object_in_hand(runner)
        closing.close(runner)
        closing_end, t_protocol = object_in_hand(runner), runner.root.get_time()
        if scene.object_joint is not None and scene.object_joint.is_locked(pctx):
            scene.object_joint.Unlock(pctx)
            runner.advance("release", RELEASE_SETTLE)
        elif weightless and scene_config.gravity > 0.0:
            _set_object_force(runner, [0.0, 0.0, 0.0])
            runner.advance("release", RELEASE_SETTLE)
        contacts = list(runner.finger_contacts())
        regrasp = closing.after_close(runner, contacts)
        if regrasp is not None:
            contacts = list(runner.finger_contacts())
        in_hand = object_in_hand(runner)
        if trial.protocol == "disturb6":
            runner.advance("squeeze", DISTURB_SETTLE)
            outcome = disturb6(runner, trial.disturb6, grasp_object.mass)
        else:
            lift_q = runner.palm_reference() + np.array([0.0, 0.0, trial.lift_height, 0, 0, 0])
            runner.mark_drop_reference()
            runner.move_palm(lift_q, trial.lift_duration)
            runner.advance("lift", trial.lift_duration, check_drop=True)
            hold_start = runner.p_MO_and_R()
            runner.advance("hold", trial.hold_duration, check_drop=True)
            hold_end = runner.p_MO_and_R()
            if trial.hold_duration > 0.0:
                hold_contacts = list(runner.finger_contacts())
            if trial.protocol == "shake":
                outcome = shake(runner, trial.shake, closing.R_WH)
            if trial.disturbance is not None:
                _apply_disturbance(runner, trial.disturbance)
    except PhysicsFailure as exc:
        status = str(exc)
    except Dropped:
        dropped = True
        outcome.failed_at = runner.phase
    finally:
        if scene.visualizer is not None and trial.replay_path is not None:
            scene.visualizer.StopRecording()
            scene.visualizer.PublishRecording()
            frame_camera(scene.meshcat, grasp_object, X_WO, trial.lift_height)
            Path(trial.replay_path).parent.mkdir(parents=True, exist_ok=True)
            from drake_grasp import safe_io  # never through a link planted in the folder

            safe_io.write_text(trial.replay_path, scene.meshcat.StaticHtml())
    if in_hand is not None:  # from the release to the end or the failure, in the hand frame
        outcome.displacement, outcome.rotation = relative_motion(in_hand, object_in_hand(runner))
    motions = _motions(grasp_in_hand, closing_end, t_protocol, runner)

    logs = pd.DataFrame(runner.rows)
    slip = slip_angle = float("nan")
    if status == "ok" and not dropped and hold_start is not None:
        slip = float(np.linalg.norm(hold_end[0] - hold_start[0]))
        slip_angle = float((hold_start[1].inverse() @ hold_end[1]).ToAngleAxis().angle())
    elif dropped:
        slip = float("inf")
    normal_forces = commanded = np.full(hand.num_fingers, np.nan)
    force_columns = [f"{label}_normal_force" for label in hand.finger_labels]
    if len(logs):
        last = logs[logs["time"] >= logs["time"].iloc[-1] - 0.2 + 1e-9]
        normal_forces = last[force_columns].mean().to_numpy()
        commanded = last[[f"{label}_command" for label in hand.finger_labels]].mean().to_numpy()
        peak = logs[force_columns].max().to_numpy()
        lift = float(logs["object_z"].iloc[-1] - runner.lift_z0)
    else:
        peak, lift = np.full(hand.num_fingers, np.nan), float("nan")
    lifted = trial.protocol == "disturb6" or lift >= trial.lift_height - trial.held_tolerance
    held = bool(
        status == "ok"
        and not dropped
        and outcome.failed_at is None
        and np.all(normal_forces > HELD_FORCE)
        and lifted
    )
    sim_time = runner.root.get_time()
    graded = _graded(trial, runner, grasp_object, closing, closing_end, t_protocol, status, held)
    graded.update(motions)
    return TrialResult(
        held=held,
        slip=slip,
        contacts=contacts,
        normal_forces=normal_forces,
        peak_forces=peak,
        commanded_forces=commanded,
        real_time_rate=sim_time / runner.sim_wall if runner.sim_wall > 0 else float("nan"),
        wall_time_s=time.perf_counter() - wall_start,
        status=status,
        logs=logs,
        regrasp=regrasp,
        hold_contacts=hold_contacts,
        lift=lift,
        slip_angle=slip_angle,
        simulated_time_s=sim_time,
        cpu_real_time_rate=sim_time / runner.sim_cpu if runner.sim_cpu > 0 else float("nan"),
        target_residual=float(closing.target_residual),
        protocol=trial.protocol,
        outcome=outcome,
        penetration_initial=float(closing.penetration),
        back_off=closing.back_off,
        closing_duration=float(getattr(closing, "closing_duration", float("nan"))),
        closing_stopped=bool(getattr(closing, "closing_stopped", False)),
        **graded,
        **_hand_report(closing, runner),
    )


def _floats(trial: GraspTrial) -> bool:
    """Whether the free scene's object floats weightless while the fingers close (the
    object's weight is cancelled by a force at its centre of mass: the scene needs its
    object wrench)."""
    return trial.scene == "free" and trial.object_during_closing == "free"


def _set_object_force(runner: TrialRunner, force) -> None:
    wrench = runner.scene.wrench
    wrench.set_wrench(wrench.GetMyMutableContextFromRoot(runner.root), np.zeros(3), force)


def _motions(grasp_in_hand, closing_end, t_protocol: float, runner: TrialRunner) -> dict:
    """The object's motion in the hand frame during the closing and the protocol (module
    :mod:`~drake_grasp.sim.graded`); NaN for a part that did not happen."""
    nan = float("nan")
    out = dict.fromkeys(GRADED_COLUMNS[:4], nan)
    if grasp_in_hand is None or closing_end is None or math.isnan(t_protocol):
        return out
    point = runner.trial.motion_point
    linear, angular = relative_motion(grasp_in_hand, closing_end, point)
    out["motion_closing_linear"], out["motion_closing_angular"] = linear, angular
    linear, angular = relative_motion(closing_end, object_in_hand(runner), point)
    out["motion_protocol_linear"], out["motion_protocol_angular"] = linear, angular
    return out


def _graded(trial, runner, grasp_object, closing, X_HO, t_protocol, status, held) -> dict:
    """The failure's time and the largest load survived (:mod:`drake_grasp.sim.graded`; NaN
    without a verdict); ``X_HO`` is the object in the hand as the protocol starts."""
    out = {"failure_time": float("nan"), "load_survived": float("nan")}
    if status != "ok" or math.isnan(t_protocol):
        return out
    phases = phases_after(runner.rows, t_protocol)
    failed = None
    if not held:
        out["failure_time"] = runner.root.get_time() - t_protocol
        failed = runner.phase
    p_HO = np.zeros(3) if X_HO is None else X_HO.translation()
    if trial.protocol == "shake" and X_HO is not None:  # the rotation legs' pivot
        body = runner.scene.object_body
        p_HC = X_HO @ body.CalcCenterOfMassInBodyFrame(runner.plant_context)
        p_HO = p_HO - trial.shake.pivot_H(runner.scene.hand, p_HC)
    gravity = runner.scene.config.gravity
    loads = {
        name: phase_load(name, trial, grasp_object.mass, gravity, closing.R_WH, p_HO)
        for name in phases
        if is_load_phase(name)
    }
    out["load_survived"] = load_survived(phases, failed, loads)
    return out


def _hand_report(closing, runner) -> dict:
    """The closing's own report (a fingertip hand's torque limits and IK errors)."""
    finish = getattr(closing, "finish", None)
    if finish is not None:
        finish(runner)
    return dict(closing.report)


def _not_simulated(trial, hand, status: str, closing, wall_start: float, failed_at=None):
    """The result of a grasp not simulated: refused (``status`` says why) or, with
    ``failed_at``, failed before the closing (``status`` "ok", not held: nothing held, no
    load survived, the failure at the protocol's start)."""
    empty = np.full(hand.num_fingers, np.nan)
    failed, outcome = {}, ProtocolOutcome()
    if failed_at is not None:  # nothing moved in simulation: no motion, not a zero one
        failed = {"failure_time": 0.0, "load_survived": 0.0}
        outcome = ProtocolOutcome(float("nan"), float("nan"), failed_at)
    return TrialResult(
        held=False,
        slip=float("nan"),
        contacts=[],
        normal_forces=empty,
        peak_forces=empty,
        commanded_forces=empty,
        real_time_rate=float("nan"),
        wall_time_s=time.perf_counter() - wall_start,
        status=status,
        logs=pd.DataFrame(),
        protocol=trial.protocol,
        outcome=outcome,
        penetration_initial=float(closing.penetration),
        back_off=closing.back_off,
        **failed,
        **closing.report,
    )


def frame_camera(meshcat, grasp_object, X_WO, lift_height: float) -> None:
    """Aim Meshcat's camera at the grasp: at the object's rest position raised by half the
    lift, from 45 degrees in azimuth and 35 in elevation, at 4 times the object's
    characteristic length (the replay then shows the object and the fingers, not the room)."""
    target = np.asarray(X_WO.translation(), dtype=float) + np.array([0.0, 0.0, 0.5 * lift_height])
    distance = 4.0 * float(grasp_object.shape.characteristic_length) + 0.5 * lift_height
    elevation, azimuth = math.radians(35.0), math.radians(-45.0)
    direction = np.array(
        [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
    )
    meshcat.SetCameraPose(target + distance * direction, target)


#: Time [s] the free scene's object settles in the fingers after its release, before the lift.
RELEASE_SETTLE = 0.1
#: How long [s] the disturb6 protocol squeezes before the first push.
DISTURB_SETTLE = 0.2


def _apply_disturbance(runner: TrialRunner, disturbance: Disturbance) -> None:
    """Apply the disturbance wrench for its duration, then let the grasp settle."""
    wrench = runner.scene.wrench
    ctx = wrench.GetMyMutableContextFromRoot(runner.root)
    wrench.set_wrench(ctx, disturbance.torque, disturbance.force)
    runner.advance("disturbance", disturbance.duration, check_drop=True)
    wrench.set_wrench(ctx, np.zeros(3), np.zeros(3))
    runner.advance("settle", disturbance.settle, check_drop=True)
