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
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp._validation import (
    as_finite_array,
    as_nonnegative_float,
    as_positive_float,
    check_rigid_transform,
    choose,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.hands import DEFAULT_HAND
from drake_grasp.mechanics.wrenches import GRAVITY
from drake_grasp.sim.grasp_pose import (
    check_table_clearance,
    closing_half_width,
    expected_contacts,
    grasp_pose,
    hand_object_penetration,
)
from drake_grasp.sim.palm_carriage import set_hand_orientation
from drake_grasp.sim.protocols import (
    Disturb6,
    ProtocolOutcome,
    Shake,
    check_protocol,
    disturb6,
    object_in_hand,
    relative_motion,
    shake,
)
from drake_grasp.sim.scene import (
    FINGER_FORCE,
    FINGER_FORCE_INPUT,
    FINGER_POSITION,
    SCENE_KINDS,
    Scene,
    SceneConfig,
    build_scene,
    object_pose_transform,
)
from drake_grasp.sim.trial_runner import Dropped, PhysicsFailure, TrialRunner

#: Default :attr:`GraspTrial.max_steps`: 1e7 steps are 2.8 simulated hours at 1 ms, about
#: 3 CPU hours at the measured 1x real-time rate; a default trial takes 4,700.
MAX_STEPS = 10_000_000


@dataclass
class Disturbance:
    """A constant wrench on the object at its centre of mass, in W, for ``duration`` seconds
    after the hold (then ``settle`` seconds with no wrench before ``held`` is judged)."""

    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    duration: float = 0.2
    settle: float = 0.3


@dataclass
class GraspTrial:
    """One grasp trial (readable from YAML with ``pydrake.common.yaml.yaml_load_typed``).

    ``initial_gripper_pose`` is [x, y, z, yaw] of the grasp centre F (the pad midpoint) in the
    object's frame at rest (yaw about O's z; [0, 0, 0, 0] = centred, finger 0 closing along
    -O_y). ``contact_targets`` (n x 3 in O, one per finger) is an alternative: the gripper is
    put so that its fingers close on the targets (the hand's
    ``grasp_centre_for_targets``: for the parallel jaw the midpoint and the yaw of T1 - T2 in
    the horizontal plane; for a radial hand the least-squares palm pose whose closing lines
    pass nearest the targets, its RMS distance in ``TrialResult.target_residual``).
    ``squeeze_force`` [N per finger] is the command while closing and, unless the force
    controller is on, for the rest of the trial; above the hand's force limit it is refused
    (GraspInputError), never clipped. ``object`` and ``hand`` name the descriptions
    (:func:`drake_grasp.load_object`, :func:`drake_grasp.hands.load_hand`); ``friction`` and
    ``mass`` override the object's (None: its own) in the simulated physics and in the force
    controller alike.
    """

    object: str = "cube"
    hand: str = DEFAULT_HAND
    #: Mesh units to metres, for a mesh-file ``object``.
    scale: float = 1.0
    friction: float | None = None
    mass: float | None = None
    initial_gripper_pose: list[float] | None = None
    contact_targets: list[list[float]] | None = None
    #: X_OH (4 x 4): the hand frame in the object frame at rest (``pose_convention`` says
    #: which gripper frame it is); any orientation. The grasp of the field's 6-DoF tools.
    hand_pose: list[list[float]] | None = None
    #: ``"hand"`` (the hand's own frame H) or a convention the hand knows (``"acronym"``).
    pose_convention: str = "hand"
    #: ``"table"`` or ``"free"`` (:data:`drake_grasp.sim.scene.SCENE_KINDS`).
    scene: str = "table"
    #: The free scene's object pose X_WO as [x, y, z, roll, pitch, yaw] (None: its rest pose);
    #: the grasp (hand_pose, contact_targets) is relative to it, so a turned object with the
    #: same hand_pose is the same grasp under a turned gravity.
    object_pose: list[float] | None = None
    #: What follows the closing: ``"lift"``, ``"shake"`` or ``"disturb6"``
    #: (:mod:`drake_grasp.sim.protocols`; disturb6 needs the free scene).
    protocol: str = "lift"
    shake: Shake = field(default_factory=Shake)
    disturb6: Disturb6 = field(default_factory=Disturb6)
    #: The open hand may overlap the object by this much [m] at the grasp pose; deeper, the
    #: grasp is not simulated (its ``status`` says so).
    max_initial_penetration: float = 0.005
    #: Back the hand off along its approach by up to this much [m] (0.5 mm steps) until the
    #: open hand's palm clears the object at the grasp (0: take the pose as given, as a
    #: labeller must). The pipeline allows 2 cm: the Panda's palm would otherwise touch a 5 cm cube
    #: grasped at its centre (docs/hands.md).
    max_back_off: float = 0.0
    squeeze_force: float = 40.0
    lift_height: float = 0.10
    lift_duration: float = 2.0
    hold_duration: float = 2.0
    disturbance: Disturbance | None = None
    safety_margin: float = 0.08
    use_residual_controller: bool = False
    use_force_controller: bool = False
    meshcat: bool = False
    replay_path: str | None = None
    time_step: float = 1e-3
    approach_height: float = 0.03
    approach_duration: float = 0.3
    close_duration: float = 0.4
    opening_clearance: float = 0.01
    regrasp_timeout: float = 3.0
    force_settle_duration: float = 0.3
    log_period: float = 0.02
    max_object_speed: float = 5.0
    held_tolerance: float = 0.02
    stop_on_drop: bool = True
    #: Reuse the scene built for the same scene configuration in this process (a fresh
    #: context, the same trial bitwise; controllers and Meshcat always build their own).
    #: Batches turn it on; off by default so that a changed system class takes effect.
    reuse_scene: bool = False
    #: Most simulated steps (of ``time_step``, or of ``log_period`` if shorter) the trial may
    #: take; more is refused before simulating (GraspInputError). Raise it for long trials.
    max_steps: int = MAX_STEPS

    def validated(self) -> "GraspTrial":
        """Return self after checking every field (GraspInputError names the bad value)."""
        from drake_grasp.hands import load_hand
        from drake_grasp.typed_config import check_fields

        check_fields(self, GraspTrial, "GraspTrial")
        self.check_step_budget()
        self.grasp_object()
        hand = load_hand(self.hand)
        hand.check_squeeze(self.squeeze_force)
        given = [
            name
            for name in ("initial_gripper_pose", "contact_targets", "hand_pose")
            if getattr(self, name) is not None
        ]
        if len(given) > 1:
            raise GraspInputError(f"give one of {given}, not several")
        choose(self.scene, "scene", set(SCENE_KINDS))
        check_protocol(self.protocol)
        if self.object_pose is not None:
            as_finite_array(self.object_pose, "object_pose", shape=(6,))
            if self.scene != "free":
                raise GraspInputError("object_pose places the object in the free scene only")
        self.shake.validated()
        self.disturb6.validated()
        if self.protocol == "disturb6" and (self.scene != "free" or self.disturbance is not None):
            raise GraspInputError(
                "protocol 'disturb6' turns gravity off and pushes the object itself: it needs "
                "scene='free' and no disturbance"
            )
        as_nonnegative_float(self.max_initial_penetration, "max_initial_penetration")
        as_nonnegative_float(self.max_back_off, "max_back_off")
        if self.hand_pose is not None:
            pose = as_finite_array(self.hand_pose, "hand_pose", shape=(4, 4))
            check_rigid_transform(pose, "hand_pose")
            hand.hand_frame_of(pose, self.pose_convention)
        elif self.pose_convention != "hand":
            raise GraspInputError("pose_convention applies to hand_pose only")
        if self.use_residual_controller and (self.hand_pose is not None or self.scene != "table"):
            raise GraspInputError(
                "use_residual_controller moves a top-down palm over the table; "
                "it takes no hand_pose and no free scene"
            )
        if self.initial_gripper_pose is not None:
            as_finite_array(self.initial_gripper_pose, "initial_gripper_pose", shape=(4,))
        if self.contact_targets is not None:
            as_finite_array(self.contact_targets, "contact_targets", shape=(hand.num_fingers, 3))
        if self.use_residual_controller and hand.squeeze_along_closing_lines:
            raise GraspInputError(
                f"use_residual_controller drives a parallel jaw; the {hand.name} has none"
            )
        for name in (
            "squeeze_force",
            "lift_height",
            "hold_duration",
            "safety_margin",
            "approach_height",
            "opening_clearance",
            "regrasp_timeout",
            "force_settle_duration",
            "held_tolerance",
        ):
            as_nonnegative_float(getattr(self, name), name)
        for name in (
            "lift_duration",
            "time_step",
            "approach_duration",
            "close_duration",
            "log_period",
            "max_object_speed",
        ):
            as_positive_float(getattr(self, name), name)
        if self.disturbance is not None:
            as_finite_array(self.disturbance.force, "disturbance.force", shape=(3,))
            as_finite_array(self.disturbance.torque, "disturbance.torque", shape=(3,))
            as_nonnegative_float(self.disturbance.duration, "disturbance.duration")
            as_nonnegative_float(self.disturbance.settle, "disturbance.settle")
        return self

    def check_step_budget(self) -> None:
        """GraspInputError when the phases' durations at ``time_step`` (or ``log_period``)
        need more than ``max_steps`` steps (``hold_duration: 1e9`` at ``time_step: 1e-9``
        would run for ever)."""
        names = ["approach_duration", "close_duration", "lift_duration", "hold_duration"]
        names += ["regrasp_timeout"] if self.use_residual_controller else []
        names += ["force_settle_duration"] if self.use_force_controller else []
        phases = {name: as_nonnegative_float(getattr(self, name), name) for name in names}
        if self.disturbance is not None:
            for name in ("duration", "settle"):
                value = getattr(self.disturbance, name)
                phases[f"disturbance.{name}"] = as_nonnegative_float(value, f"disturbance.{name}")
        step = min(
            as_positive_float(self.time_step, "time_step"),
            as_positive_float(self.log_period, "log_period"),
        )
        if isinstance(self.max_steps, bool) or not self.max_steps >= 1:
            raise GraspInputError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")
        total = sum(phases.values())
        steps = total / step
        if steps > self.max_steps:
            longest = max(phases, key=phases.get)
            raise GraspInputError(
                f"the trial simulates {total:.6g} s ({longest} {phases[longest]:.6g} s) at "
                f"time_step {self.time_step:g} s (log_period {self.log_period:g} s): "
                f"{steps:.3g} steps, more than max_steps {self.max_steps:,} (raise max_steps "
                "to allow it)"
            )

    def grasp_object(self):
        """The object description with this trial's overrides."""
        from drake_grasp.objects import load_object

        return load_object(self.object, mass=self.mass, friction=self.friction, scale=self.scale)


@dataclass
class RegraspResult:
    """What the ResidualGraspController did: targets in O before / after, steps, convergence."""

    converged: bool
    duration_s: float
    initial_targets: np.ndarray
    final_targets: np.ndarray


@dataclass
class TrialResult:
    """Outcome of :func:`run_grasp_trial` (see the module docstring for the definitions).

    ``contacts`` is the sensor's ``list[drake_grasp.sim.contact_sensor.FingerContact]`` read at
    the end of the closing (after the regrasp when the residual controller runs), one per finger;
    each carries the finger's individual contact points in ``.points``
    (:class:`drake_grasp.sim.contact_sensor.ContactPoints`, in the object frame O). Empty if the
    trial failed before the closing ended.
    """

    held: bool
    slip: float
    contacts: list
    normal_forces: np.ndarray
    peak_forces: np.ndarray
    commanded_forces: np.ndarray
    real_time_rate: float
    wall_time_s: float
    status: str
    logs: pd.DataFrame
    regrasp: RegraspResult | None = None
    #: The sensor's readings at the end of the hold (before any disturbance), with their
    #: points: the contacts that carried the lifted object. Empty without a hold or if it
    #: dropped.
    hold_contacts: list = field(default_factory=list)
    lift: float = float("nan")
    slip_angle: float = float("nan")
    simulated_time_s: float = 0.0
    #: Simulated seconds per CPU second of this process in the simulation loop (less sensitive
    #: than ``real_time_rate`` to other processes on a shared machine).
    cpu_real_time_rate: float = float("nan")
    #: RMS distance [m] of ``contact_targets`` from the fingers' closing lines (0 without).
    target_residual: float = 0.0
    #: The protocol run after the closing and the object's motion relative to the hand from
    #: its start to its end or failure (:class:`~drake_grasp.sim.protocols.ProtocolOutcome`).
    protocol: str = "lift"
    outcome: ProtocolOutcome = field(default_factory=ProtocolOutcome)
    #: How deep [m] the open hand overlapped the object at the grasp pose (0: clear), after
    #: the hand was backed off by ``back_off`` [m] along its approach (``max_back_off``).
    penetration_initial: float = 0.0
    back_off: float = 0.0

    def summary(self) -> dict:
        """Plain-number summary (JSON-serialisable)."""
        return {
            "status": self.status,
            "held": bool(self.held),
            "slip_m": float(self.slip),
            "slip_angle_rad": float(self.slip_angle),
            "lift_m": float(self.lift),
            "normal_forces_N": [float(f) for f in self.normal_forces],
            "commanded_forces_N": [float(f) for f in self.commanded_forces],
            "peak_forces_N": [float(f) for f in self.peak_forces],
            "real_time_rate": float(self.real_time_rate),
            "cpu_real_time_rate": float(self.cpu_real_time_rate),
            "wall_time_s": float(self.wall_time_s),
            "simulated_time_s": float(self.simulated_time_s),
            "regrasp_converged": None if self.regrasp is None else bool(self.regrasp.converged),
            "protocol": self.protocol,
            "displacement_m": float(self.outcome.displacement),
            "rotation_rad": float(self.outcome.rotation),
            "failed_at": self.outcome.failed_at,
            "penetration_initial_m": float(self.penetration_initial),
        }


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

    if load_hand(trial.hand).drive == "fingertips":
        return _fingertip_trial(trial)
    trial = trial.validated()
    wall_start = time.perf_counter()
    grasp_object = trial.grasp_object()
    from drake_grasp.hands import load_hand

    hand = load_hand(trial.hand)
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
    if scene_config.kind == "table":
        check_table_clearance(scene, pctx, grasp_q, q0)
    # Back off while the palm (not a finger: a finger in the object is the opening's
    # matter, and backing off would only make it miss) overlaps the object.
    approach_W = grasp.R_WH @ hand.approach_direction_H()
    back_off = 0.0
    if trial.max_back_off > 0.0:
        palm = hand_object_penetration(scene, pctx, grasp_q, q0, palm_only=True)
        while palm > 0.0 and back_off + BACK_OFF_STEP <= trial.max_back_off + 1e-12:
            back_off += BACK_OFF_STEP
            moved = _backed_off(grasp_q, approach_W, back_off)
            palm = hand_object_penetration(scene, pctx, moved, q0, palm_only=True)
    grasp_q = _backed_off(grasp_q, approach_W, back_off)
    penetration = hand_object_penetration(scene, pctx, grasp_q, q0)
    above_q = _backed_off(above_q, approach_W, back_off)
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


#: The step [m] of the back-off that clears the open hand of the object.
BACK_OFF_STEP = 5e-4


def _backed_off(q_palm, approach_W, distance: float) -> np.ndarray:
    """Carriage coordinates moved back by ``distance`` against the approach direction."""
    q = np.array(q_palm, dtype=float)
    q[:3] -= distance * np.asarray(approach_W, dtype=float)
    return q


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
            object=trial.object,
            scale=trial.scale,
            mass=trial.mass,
            friction=trial.friction,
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
    from drake_grasp.hands import load_hand

    hand = load_hand(trial.hand)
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
