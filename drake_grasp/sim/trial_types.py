"""The data of a grasp trial: :class:`GraspTrial` (the configuration, readable from YAML with
``pydrake.common.yaml.yaml_load_typed``), :class:`Disturbance`, and the outcome types
:class:`TrialResult` and :class:`RegraspResult` (definitions: :mod:`drake_grasp.sim.trial`).
"""

from dataclasses import dataclass, field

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
from drake_grasp.mechanics.wrenches import GRAVITY
from drake_grasp.sim.contracts import Hand
from drake_grasp.sim.graded import GRADED_COLUMNS
from drake_grasp.sim.object_spec import ObjectSpec
from drake_grasp.sim.protocols import Disturb6, ProtocolOutcome, Shake, check_protocol
from drake_grasp.sim.scene import SCENE_KINDS

#: Default :attr:`GraspTrial.max_steps`: 1e7 steps are 2.8 simulated hours at 1 ms, a few CPU
#: hours at the real-time rates of benchmarks/RESULTS.md "simulation"; a default trial takes
#: 4,700.
MAX_STEPS = 10_000_000

#: The values of :attr:`GraspTrial.object_during_closing`.
OBJECT_DURING_CLOSING = ("free", "held")
#: The values of :attr:`GraspTrial.start_collision`.
START_COLLISION = ("refuse", "fail")
#: ``ProtocolOutcome.failed_at`` of a grasp failed for its open hand's overlap with the object
#: at the grasp pose (``start_collision="fail"``).
COLLISION_AT_START = "collision at start"


@dataclass
class Disturbance:
    """A constant wrench on the object at its centre of mass, in W, for ``duration`` seconds
    after the hold (then ``settle`` seconds with no wrench before ``held`` is judged)."""

    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    duration: float = 0.2
    settle: float = 0.3


@dataclass
class GraspTrial(ObjectSpec):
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
    (GraspInputError), never clipped. The object, its overrides and the hand are the
    :class:`~drake_grasp.sim.object_spec.ObjectSpec` fields: ``friction`` and ``mass`` override
    the object's (None: its own) in the simulated physics and in the force controller alike.
    """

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
    #: grasp is not simulated and ``start_collision`` says what it gets.
    max_initial_penetration: float = 0.005
    #: A grasp whose open hand overlaps the object deeper than ``max_initial_penetration``
    #: (:data:`START_COLLISION`): ``"refuse"`` (no verdict: ``status`` says why, ``held``
    #: False) or ``"fail"`` (a verdict, as the field counts a gripper that intersects the
    #: object: ``status`` "ok", ``held`` False, ``outcome.failed_at``
    #: :data:`COLLISION_AT_START`, the depth in ``penetration_initial``, no motion simulated;
    #: the label's choice). docs/simulation.md, "A collision at the start".
    start_collision: str = "refuse"
    #: The free scene's object while the fingers close (:data:`OBJECT_DURING_CLOSING`):
    #: ``"free"`` (its weight cancelled until the closing ends, as the field's simulators close
    #: on a floating object: the pads may push it) or ``"held"`` (its joint locked until the
    #: closing ends: it cannot move before the protocol). docs/simulation.md, "The 6-DoF
    #: closing".
    object_during_closing: str = "free"
    #: The 6-DoF closing (a ``hand_pose`` in the free scene) squeezes until the fingers stop
    #: (every finger slower than ``FINGER_STOP_SPEED``) or for at most this long [s].
    close_timeout: float = 1.0
    #: The 6-DoF closing's speed limit [m/s per finger]; None: the finger joints' velocity
    #: limit in the hand's model (the Panda's URDF: 0.2 m/s; none when the model has none).
    #: Drake does not enforce a joint's velocity limit, so while the fingers close each
    #: finger joint gets the viscous damping b = squeeze_force / closing_speed: the squeeze
    #: drives it at most at this speed, a finger stalled on the object feels none of it, and
    #: it is removed when the closing ends.
    closing_speed: float | None = None
    #: Back the hand off along its approach by up to this much [m] (0.5 mm steps) until the
    #: open hand's palm clears the object at the grasp, and (in the table scene, approaching
    #: downward) until the open hand clears the table top (0: take the pose as given, as a
    #: labeller must). The pipeline allows 2 cm: the Panda's palm would otherwise touch a 5 cm cube
    #: grasped at its centre, and a grasp planned below the pads' lowest height would be refused
    #: (docs/hands.md).
    max_back_off: float = 0.0
    squeeze_force: float = 40.0
    #: p_OR [m]: the point of the object, in O, whose displacement the graded linear motions
    #: (``motion_closing_linear``, ``motion_protocol_linear``) measure; None: O's origin. The
    #: labeller sets it to the origin of the grasp file's object frame, the point ACRONYM's
    #: FleX motions follow (docs/simulation.md, "Graded labels").
    motion_point: list[float] | None = None
    #: How the fingers' forces are chosen: ``"squeeze"`` (every prismatic finger squeezes with
    #: ``squeeze_force``; a fingertip hand's fingers in the internal-force pattern of a thumb
    #: against the others, the largest ``squeeze_force``) or ``"optimized"`` (a fingertip
    #: hand: the force optimiser's fingertip forces for the weight, planned with
    #: mu / (1 + ``safety_margin``), :mod:`drake_grasp.sim.fingertip_plan`).
    force_mode: str = "squeeze"
    #: The force optimiser's objective for ``force_mode="optimized"``.
    force_objective: str = "l2"
    #: Multiplies a fingertip hand's planned forces (the bracket: too little force drops).
    force_scale: float = 1.0
    #: Re-plan the optimised forces with the contacts measured when the fingers have closed.
    replan: bool = True
    #: |g| [m/s^2] along -W_z in the scene (disturb6 turns it off whatever this says). 0: a
    #: weightless object, as a FleX grasp scene of ACRONYM's group runs (docs/labelling.md,
    #: "The `acronym` preset"): the lift and the shake's accelerations are then the only loads.
    gravity: float = GRAVITY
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

    def validated(self, hand: Hand, rest_opening: float) -> "GraspTrial":
        """Return self after checking every field (GraspInputError names the bad value).
        ``hand``: the resolved hand ``self.hand`` names; ``rest_opening`` as for
        :meth:`~drake_grasp.sim.object_spec.ObjectSpec.grasp_object`."""
        from drake_grasp.typed_config import check_fields

        check_fields(self, GraspTrial, "GraspTrial")
        self.check_step_budget()
        self.grasp_object(hand, rest_opening)
        hand.check_squeeze(self.squeeze_force)
        choose(self.force_mode, "force_mode", {"squeeze", "optimized"})
        choose(self.force_objective, "force_objective", {"seed", "l2", "normal_sum"})
        as_nonnegative_float(self.force_scale, "force_scale")
        hand.check_trial(self)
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
        if self.motion_point is not None:
            as_finite_array(self.motion_point, "motion_point", shape=(3,))
        self.shake.validated()
        self.disturb6.validated()
        if self.protocol == "disturb6" and (self.scene != "free" or self.disturbance is not None):
            raise GraspInputError(
                "protocol 'disturb6' turns gravity off and pushes the object itself: it needs "
                "scene='free' and no disturbance"
            )
        as_nonnegative_float(self.max_initial_penetration, "max_initial_penetration")
        choose(self.start_collision, "start_collision", set(START_COLLISION))
        choose(self.object_during_closing, "object_during_closing", set(OBJECT_DURING_CLOSING))
        as_positive_float(self.close_timeout, "close_timeout")
        if self.closing_speed is not None:
            as_positive_float(self.closing_speed, "closing_speed")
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
            "gravity",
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
        names += ["close_timeout"] if self.hand_pose is not None and self.scene == "free" else []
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
    #: A torque-limited hand (the Allegro): whether any joint torque was clipped at its limit
    #: from the squeeze on, and which joints.
    torque_limit_binding: bool = False
    binding_joints: list = field(default_factory=list)
    #: A fingertip hand: the IK's fingertip-centre errors [m] of the pre-grasp and contact
    #: configurations, and whether the optimised forces were re-planned from the measured
    #: contacts.
    ik_errors: dict = field(default_factory=dict)
    replanned: bool = False
    #: The graded labels (docs/simulation.md, "Graded labels"): the object's motion relative
    #: to the hand [m, rad] from the grasp pose to the end of the closing and from there to
    #: the end of the protocol or its failure; the failure's time [s into the protocol, NaN
    #: when held or without a verdict]; the largest protocol load [N] survived.
    motion_closing_linear: float = float("nan")
    motion_closing_angular: float = float("nan")
    motion_protocol_linear: float = float("nan")
    motion_protocol_angular: float = float("nan")
    failure_time: float = float("nan")
    load_survived: float = float("nan")
    #: How long [s] the closing squeezed, and whether the fingers stopped before its timeout
    #: (the 6-DoF closing; the fixed close phase otherwise).
    closing_duration: float = float("nan")
    closing_stopped: bool = False

    def graded_labels(self) -> dict:
        """The graded labels by their column names (:data:`GRADED_COLUMNS`)."""
        return {name: float(getattr(self, name)) for name in GRADED_COLUMNS}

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
            **self.graded_labels(),
            "closing_duration_s": float(self.closing_duration),
            "closing_stopped": bool(self.closing_stopped),
        }


__all__ = [
    "COLLISION_AT_START",
    "GRADED_COLUMNS",
    "MAX_STEPS",
    "OBJECT_DURING_CLOSING",
    "START_COLLISION",
    "Disturbance",
    "GraspTrial",
    "RegraspResult",
    "TrialResult",
]
