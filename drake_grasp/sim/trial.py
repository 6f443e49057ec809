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
* ``held``: at the end of the trial every finger touches the object and the object rose by at
  least ``lift_height - held_tolerance`` (it followed the palm).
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

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.wrenches import GRAVITY
from drake_grasp.sim.grasp_pose import (
    backed_off,
    check_table_clearance,
    closing_half_width,
    expected_contacts,
    grasp_pose,
    hand_object_penetration,
    palm_back_off,
    table_back_off,
)
from drake_grasp.sim.palm_carriage import set_hand_orientation
from drake_grasp.sim.protocols import (
    ProtocolOutcome,
    disturb6,
    object_in_hand,
    relative_motion,
    shake,
)
from drake_grasp.sim.scene import (
    FINGER_FORCE,
    FINGER_FORCE_INPUT,
    FINGER_POSITION,
    Scene,
    SceneConfig,
    build_scene,
    object_pose_transform,
)
from drake_grasp.sim.trial_runner import Dropped, PhysicsFailure, TrialRunner
from drake_grasp.sim.trial_types import (
    Disturbance,
    GraspTrial,
    RegraspResult,
    TrialResult,
)

#: Scenes built in this process, by configuration: a trial without controllers or Meshcat
#: reuses one (a new Simulator, so a fresh context: every trial sets its state, parameters,
#: palm segment and finger commands before simulating) instead of rebuilding the diagram. A
#: worker process or Ray actor so builds its scene once per batch.
_SCENES: OrderedDict = OrderedDict()
_SCENES_KEPT = 4


def _scene_for(config: SceneConfig, force_factory=None, residual_factory=None) -> Scene:
    if force_factory is not None or residual_factory is not None or config.meshcat:
        return build_scene(
            config,
            force_controller_factory=force_factory,
            residual_controller_factory=residual_factory,
        )
    key = json.dumps(asdict(config), sort_keys=True)
    scene = _SCENES.pop(key, None)
    if scene is None:
        scene = build_scene(config)
    _SCENES[key] = scene
    while len(_SCENES) > _SCENES_KEPT:
        _SCENES.popitem(last=False)
    return scene


def clear_scene_cache() -> None:
    """Forget the scenes kept for reuse (the next trial builds its scene)."""
    _SCENES.clear()


def run_grasp_trial(trial: GraspTrial) -> TrialResult:
    """Simulate one grasp trial; physics failures come back as ``status``, never raised.

    Input errors (a bad ``trial``) raise GraspInputError before anything is simulated. A
    fingertip hand (``hand="allegro"``) runs as :func:`_fingertip_trial` says.
    """
    from drake_grasp.hands import load_hand

    hand = load_hand(trial.hand)
    if hand.drive == "fingertips":
        return _fingertip_trial(trial)
    trial = trial.validated()
    wall_start = time.perf_counter()
    grasp_object = trial.grasp_object()
    scene_config = SceneConfig(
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
        object_wrench=trial.disturbance is not None or trial.protocol == "disturb6",
        gravity=0.0 if trial.protocol == "disturb6" else GRAVITY,
    )
    force_factory = None
    if trial.use_force_controller:
        from drake_grasp.sim.force_controller import GraspForceController

        def force_factory():
            return GraspForceController(
                num_fingers=hand.num_fingers,
                object_mass=grasp_object.mass,
                friction=grasp_object.friction,
                torsional_friction=grasp_object.torsional_friction,
                margin=trial.safety_margin,
                max_force=hand.max_force,
                initial_force=trial.squeeze_force,
                center_of_mass=grasp_object.center_of_mass,
                model=hand.contact_model,
            )

    X_WO = object_pose_transform(scene_config.rest_pose())
    grasp = grasp_pose(trial, X_WO, grasp_object, hand)
    p_WF, yaw, target_residual = grasp.p_WF, grasp.yaw, grasp.target_residual
    half_width = closing_half_width(grasp_object, X_WO, p_WF, hand.closing_directions(grasp.R_WH))
    if half_width >= hand.finger_travel:
        raise GraspInputError(
            f"the {hand.name} cannot open for this grasp: the object is "
            f"{half_width:.4f} m from the grasp centre along a closing line, the fingers "
            f"open to {hand.finger_travel:.4f} m"
        )
    residual_factory = None
    if trial.use_residual_controller:
        from drake_grasp.sim.residual_controller import ParallelJawGeometry, ResidualGraspController

        geometry = ParallelJawGeometry(p_PF=hand.p_PF, reference_yaw=yaw)
        expected = expected_contacts(trial, X_WO, p_WF, yaw, half_width)

        def residual_factory():
            return ResidualGraspController(
                grasp_object.shape, expected, period=0.01, geometry=geometry
            )

    if trial.reuse_scene:
        scene = _scene_for(scene_config, force_factory, residual_factory)
    else:
        scene = build_scene(
            scene_config,
            force_controller_factory=force_factory,
            residual_controller_factory=residual_factory,
        )
    runner = TrialRunner(trial, scene)
    driver, root = scene.driver, runner.root
    grasp_q = grasp.q_palm
    above_q = grasp_q.copy()
    above_q[:3] -= trial.approach_height * (grasp.R_WH @ hand.approach_direction_H())
    open_q = min(half_width + trial.opening_clearance, hand.finger_travel)

    plant, pctx = scene.plant, runner.plant_context
    set_hand_orientation(plant, pctx, grasp.R_WH0)
    q0 = plant.GetPositions(pctx, scene.gripper)
    q0[scene.palm_positions] = above_q
    q0[scene.finger_positions] = hand.signs() * open_q
    plant.SetPositions(pctx, scene.gripper, q0)
    approach_W = grasp.R_WH @ hand.approach_direction_H()
    raised = 0.0
    if scene_config.kind == "table":
        raised = table_back_off(scene, pctx, grasp_q, q0, approach_W, trial.max_back_off)
        grasp_q = backed_off(grasp_q, approach_W, raised)
        check_table_clearance(scene, pctx, grasp_q, q0)
    back_off = palm_back_off(scene, pctx, grasp_q, q0, approach_W, trial.max_back_off - raised)
    grasp_q = backed_off(grasp_q, approach_W, back_off)
    penetration = hand_object_penetration(scene, pctx, grasp_q, q0)
    back_off += raised
    above_q = backed_off(above_q, approach_W, back_off)
    q0[scene.palm_positions] = above_q
    plant.SetPositions(pctx, scene.gripper, q0)
    if penetration > trial.max_initial_penetration:
        return _not_simulated(
            trial,
            hand,
            f"deep penetration at the start: the open hand is {penetration * 1e3:.1f} mm inside "
            f"the object at the grasp pose (at most {trial.max_initial_penetration * 1e3:g} mm)",
            penetration,
            wall_start,
        )
    if scene_config.kind == "free" and scene.object_joint is not None:
        scene.object_joint.Lock(pctx)
    driver.hold(root, above_q, open_q)
    if scene.visualizer is not None:
        scene.visualizer.StartRecording()

    status, contacts, regrasp = "ok", [], None
    hold_contacts: list = []
    hold_start = None
    dropped = False
    outcome, in_hand = ProtocolOutcome(), None
    try:
        runner.simulator.Initialize()
        runner.record()
        runner.move_palm(grasp_q, trial.approach_duration)
        runner.advance("approach", trial.approach_duration)
        driver.set_fingers(root, FINGER_FORCE, (trial.squeeze_force,) * len(scene.finger_bodies))
        runner.advance("close", close_time(trial, scene, hand.finger_joints, open_q))
        if scene.object_joint is not None and scene.object_joint.is_locked(pctx):
            scene.object_joint.Unlock(pctx)
            runner.advance("release", RELEASE_SETTLE)
        contacts = list(runner.finger_contacts())
        if trial.use_residual_controller:
            regrasp = _regrasp(runner, contacts)
            contacts = list(runner.finger_contacts())
        if trial.use_force_controller:
            driver.set_fingers(root, FINGER_FORCE_INPUT)
            runner.advance("force_control", trial.force_settle_duration)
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
                outcome = shake(runner, trial.shake, grasp.R_WH)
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
            Path(trial.replay_path).write_text(scene.meshcat.StaticHtml())
    if in_hand is not None:  # from the release to the end or the failure, in the hand frame
        outcome.displacement, outcome.rotation = relative_motion(in_hand, object_in_hand(runner))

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
        lift = float(logs["object_z"].iloc[-1] - runner.z0)
    else:
        peak, lift = np.full(hand.num_fingers, np.nan), float("nan")
    lifted = trial.protocol == "disturb6" or lift >= trial.lift_height - trial.held_tolerance
    held = bool(
        status == "ok"
        and not dropped
        and outcome.failed_at is None
        and np.all(normal_forces > 0.5)
        and lifted
    )
    sim_time = runner.root.get_time()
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
        target_residual=float(target_residual),
        protocol=trial.protocol,
        outcome=outcome,
        penetration_initial=float(penetration),
        back_off=back_off,
    )


def _not_simulated(trial, hand, status: str, penetration: float, wall_start: float):
    """The result of a grasp refused before simulation (``status`` says why)."""
    empty = np.full(hand.num_fingers, np.nan)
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
        penetration_initial=float(penetration),
    )


def _fingertip_trial(trial: GraspTrial):
    """``GraspTrial(hand="allegro", contact_targets=..., squeeze_force=...)`` as an
    :class:`~drake_grasp.sim.allegro_trial.AllegroTrial`: the fingertips (thumb first) reach
    the targets by IK and squeeze with the internal-force pattern whose largest force is
    ``squeeze_force``; lift and hold as given. The parallel jaw's palm pose, controllers,
    disturbance and replay do not apply (GraspInputError naming them)."""
    from drake_grasp.sim.allegro_trial import AllegroTrial, run_allegro_trial

    defaults = GraspTrial()
    options = ("initial_gripper_pose", "disturbance", "use_residual_controller")
    options += ("use_force_controller", "meshcat", "replay_path")
    unsupported = [n for n in options if getattr(trial, n) != getattr(defaults, n)]
    if unsupported:
        raise GraspInputError(f"the {trial.hand} hand's trial does not take {unsupported}")
    if trial.contact_targets is None:
        raise GraspInputError(f"the {trial.hand} hand's trial needs contact_targets (thumb first)")
    return run_allegro_trial(
        AllegroTrial(
            **trial.object_fields(),
            contact_positions=[list(map(float, p)) for p in trial.contact_targets],
            force_mode="squeeze",
            squeeze_force=trial.squeeze_force,
            lift_height=trial.lift_height,
            lift_duration=trial.lift_duration,
            hold_duration=trial.hold_duration,
            held_tolerance=trial.held_tolerance,
            time_step=trial.time_step,
            log_period=trial.log_period,
        )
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

#: Time left after a weak squeeze's fingers have arrived (the contact force settles in a few
#: milliseconds: finger mass 0.05 kg on 4 pad spheres of 2e5 N/m).
CLOSE_SETTLE = 0.1


def close_time(trial: GraspTrial, scene: Scene, finger_joints, opening: float) -> float:
    """How long the close phase lasts: ``close_duration``, or longer for a weak squeeze.

    A finger joint with viscous damping b [N s/m] (the hand's SDF ``<dynamics><damping>``),
    pushed by the constant squeeze f from rest, reaches the speed f / b within m / b (0.5 ms
    for the 0.05 kg fingers at b = 100), so it needs b d / f to travel the opening d [m]. Below
    ``f_min = b d / close_duration`` (the parallel jaw: 100 x 0.025 / 0.4 = 6.25 N for a 1.5 cm
    half-width object and the 1 cm clearance) the fingers would still be on their way when the
    lift starts (the 97 g gelatin box's optimum is 1.03 N: 1 cm/s, 2.4 s to close); the phase
    is then b d / f + ``CLOSE_SETTLE``. Above f_min nothing changes."""
    plant = scene.plant
    damping = max(
        float(plant.GetJointByName(name, scene.gripper).default_damping_vector()[0])
        for name in finger_joints
    )
    travel = damping * float(opening) / float(trial.squeeze_force)
    return max(float(trial.close_duration), travel + CLOSE_SETTLE)


def _regrasp(runner: TrialRunner, contacts: list) -> RegraspResult:
    """Open the fingers, let the ResidualGraspController move the palm (its targets start at
    the measured contacts and take one controller step per period), close again on the
    converged targets. The object rests on the table meanwhile."""
    trial, scene = runner.trial, runner.scene
    controller, driver, root = scene.residual_controller, scene.driver, runner.root
    if not all(c.in_contact for c in contacts):
        raise PhysicsFailure("regrasp: a finger is not in contact after closing")
    measured = np.array([c.position for c in contacts])
    ctx = controller.GetMyMutableContextFromRoot(runner.root)
    fresh = controller.CreateDefaultContext()
    targets = np.asarray(controller.controller.project(measured), dtype=float).reshape(-1)
    for group in range(ctx.num_discrete_state_groups()):
        ctx.get_mutable_discrete_state(group).SetFromVector(
            fresh.get_discrete_state(group).CopyToVector()
        )
    ctx.get_mutable_discrete_state(0).SetFromVector(targets)
    q = runner.palm_q()
    clearance = trial.opening_clearance
    signs = scene.hand.signs()
    openings = [s * q[i] + clearance for i, s in zip(scene.finger_positions, signs)]
    driver.set_fingers(root, FINGER_POSITION, openings)
    runner.advance("regrasp_open", 0.15)
    driver.set_fingers(root, FINGER_POSITION, (clearance,) * len(openings), follow_opening=True)
    driver.set_palm_residual(root)
    start = runner.root.get_time()
    converged_port = controller.GetOutputPort("converged")
    converged = runner.advance(
        "regrasp_move",
        trial.regrasp_timeout,
        until=lambda: converged_port.Eval(ctx)[0] > 0.5,
    )
    runner.advance("regrasp_settle", 0.2)
    reference = runner.palm_reference()
    driver.set_palm_segment(root, reference, reference, 0.0, 1.0)
    driver.set_fingers(root, FINGER_FORCE, (trial.squeeze_force,) * len(scene.finger_bodies))
    hand = scene.hand
    runner.advance(
        "regrasp_close", close_time(trial, scene, hand.finger_joints, hand.finger_travel)
    )
    return RegraspResult(
        converged=bool(converged),
        duration_s=runner.root.get_time() - start,
        initial_targets=measured,
        final_targets=controller.targets(ctx),
    )


def _apply_disturbance(runner: TrialRunner, disturbance: Disturbance) -> None:
    """Apply the disturbance wrench for its duration, then let the grasp settle."""
    wrench = runner.scene.wrench
    ctx = wrench.GetMyMutableContextFromRoot(runner.root)
    wrench.set_wrench(ctx, disturbance.torque, disturbance.force)
    runner.advance("disturbance", disturbance.duration, check_drop=True)
    wrench.set_wrench(ctx, np.zeros(3), np.zeros(3))
    runner.advance("settle", disturbance.settle, check_drop=True)


def run_trial_and_report(trial: GraspTrial, out_dir) -> TrialResult:
    """Run ``trial`` with a Meshcat recording; write ``replay.html``, ``summary.json``,
    ``summary.txt`` and ``logs.csv`` into ``out_dir``; return the result."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    trial.replay_path = str(out / "replay.html")
    result = run_grasp_trial(trial)
    summary = result.summary()
    summary["trial"] = asdict(trial)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    result.logs.to_csv(out / "logs.csv", index=False)
    lines = [f"{key}: {value}" for key, value in result.summary().items()]
    (out / "summary.txt").write_text("\n".join(lines) + "\n")
    return result
