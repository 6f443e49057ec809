"""Evaluation protocols after the fingers have closed: lift, shake and disturb6 (docs/labelling.md).

* ``lift`` (this package's trial, thesis Ch. 5): lift ``lift_height`` in ``lift_duration``,
  hold ``hold_duration``; held when the object followed the hand.
* ``shake`` (after ACRONYM, Eppner et al. ICRA 2021: a grasp is a success when the object
  stays in the gripper after closing and a shaking motion; the FleX code and its shaking
  parameters were never released, NVlabs/6dof-graspnet#22): lift and hold as ``lift``, then
  the hand moves along each of its own axes H_x, H_y, H_z in turn and then turns about each
  (about the axis through the object's centre of mass, :attr:`Shake.pivot`), each leg
  ``cycles`` periods of (A/2)(1 - cos 2 pi f t): position and velocity continuous at both
  ends, the hand back where it started. Ours: stroke A = 5 cm at f = 3 Hz (peak
  (A/2)(2 pi f)^2 = 8.88 m/s^2 = 0.91 g: along the vertical the fingers carry 0.1 to 1.9
  times the weight) and 0.5 rad at 2 Hz (39.5 rad/s^2); 5 s in all.
  Held when the object is still in the hand at the end.
* ``disturb6`` (DexGraspBench / BODex's MuJoCo benchmark, ``fc_mocap.py`` with
  ``config/task/eval.yaml``): gravity off, close and squeeze, then an external force of
  m x ``acceleration`` on the object's centre of mass along +x, -x, +y, -y, +z, -z of W in
  turn, ``duration`` (2 s) each; the grasp fails when the object has moved more than
  ``max_translation`` (5 cm) or turned more than ``max_rotation_deg`` (15 degrees) from its
  pose when the disturbances began (the hand is held by its carriage, as DexGraspBench's
  mocap body holds it). The source applies ``10 * direction * obj_mass`` newtons, i.e.
  10 m/s^2 x m, about 1.02 m g (not 10 m g: with that, a 20 N Panda could hold nothing over
  0.13 kg); the default ``acceleration`` is that 10 m/s^2. The source resets the grasp before
  each direction; here they follow one another (a sixth of the set-up cost), so the 5 cm and
  15 degrees are measured from the pose before the first push. The same machinery takes other
  directions in the world, hand or object frame, optional thresholds and a settle before the
  first push (:class:`Disturb6`): the ``graspgen`` and ``dexgraspnet`` presets
  (:mod:`drake_grasp.field.presets`).

Every protocol reports the object's displacement and rotation relative to the hand at its
end (or at the failure): :class:`ProtocolOutcome`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_grasp._validation import as_positive_float
from drake_grasp.errors import GraspInputError

PROTOCOLS = ("lift", "shake", "disturb6")


@dataclass(frozen=True)
class ShakeMotion:
    """One leg of the shake: the hand moves along (``kind="translation"``, [m]) or about
    (``kind="rotation"``, [rad]) its own ``axis`` (0, 1, 2 = x, y, z of H) by
    ``offset(t) = (stroke / 2) (1 - cos 2 pi f t)`` for ``cycles`` periods."""

    kind: str
    axis: int
    stroke: float
    frequency: float
    cycles: int = 2

    @property
    def duration(self) -> float:
        return self.cycles / self.frequency

    @property
    def peak_acceleration(self) -> float:
        """(stroke / 2) (2 pi f)^2 [m/s^2 or rad/s^2]."""
        return 0.5 * self.stroke * (2.0 * math.pi * self.frequency) ** 2

    def offset(self, t) -> np.ndarray:
        """The displacement at times ``t`` (0 before 0 and after :attr:`duration`)."""
        t = np.asarray(t, dtype=float)
        inside = (t >= 0.0) & (t <= self.duration)
        value = 0.5 * self.stroke * (1.0 - np.cos(2.0 * math.pi * self.frequency * t))
        return np.where(inside, value, 0.0)

    def rate(self, t) -> np.ndarray:
        """d offset / dt at times ``t``."""
        t = np.asarray(t, dtype=float)
        inside = (t >= 0.0) & (t <= self.duration)
        w = 2.0 * math.pi * self.frequency
        return np.where(inside, 0.5 * self.stroke * w * np.sin(w * t), 0.0)

    def twist_offset(self, t: float) -> np.ndarray:
        """[rx, ry, rz, x, y, z] of the hand in its own frame at time ``t`` (Drake's
        rotation-first spatial order)."""
        out = np.zeros(6)
        out[self.axis + (0 if self.kind == "rotation" else 3)] = float(self.offset(t))
        return out


@dataclass
class Shake:
    """The shake protocol's motion (module docstring)."""

    translation_stroke: float = 0.05
    translation_frequency: float = 3.0
    rotation_stroke: float = 0.5
    rotation_frequency: float = 2.0
    cycles: int = 2
    #: The point the rotation legs turn about (:data:`SHAKE_PIVOTS`): ``"object"``, the
    #: object's centre of mass as the shake starts (it stays put while the hand turns about
    #: it: no chord drift, see below); ``"grasp_centre"``, the hand's grasp centre G between
    #: the pads; ``"hand"``, the hand frame's origin (~0.1 m behind the Panda's pads). Drake's
    #: discrete plant moves the free object along the chord of its arc each step, r (w h)^2 / 2
    #: outward for a centre of mass r from the pivot (docs/simulation.md, "Shake motion:
    #: where it comes from").
    pivot: str = "object"

    def validated(self) -> Shake:
        for name in ("translation_stroke", "translation_frequency", "rotation_stroke"):
            as_positive_float(getattr(self, name), f"shake.{name}")
        as_positive_float(self.rotation_frequency, "shake.rotation_frequency")
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, int) or self.cycles < 1:
            raise GraspInputError(f"shake.cycles must be a positive integer, got {self.cycles!r}")
        if self.pivot not in SHAKE_PIVOTS:
            raise GraspInputError(
                f"shake.pivot must be one of {list(SHAKE_PIVOTS)}, got {self.pivot!r}"
            )
        return self

    def pivot_H(self, hand, p_HC) -> np.ndarray:
        """p_HP [m]: the rotation legs' pivot in the hand frame; ``p_HC`` is the object's centre
        of mass in H as the shake starts."""
        if self.pivot == "object":
            return np.asarray(p_HC, dtype=float)
        if self.pivot == "grasp_centre":
            return np.asarray(hand.grasp_centre_H(), dtype=float)
        return np.zeros(3)

    def legs(self) -> tuple[ShakeMotion, ...]:
        """The six legs in order: along H_x, H_y, H_z, then about them."""
        along = tuple(
            ShakeMotion(
                "translation", a, self.translation_stroke, self.translation_frequency, self.cycles
            )
            for a in range(3)
        )
        about = tuple(
            ShakeMotion("rotation", a, self.rotation_stroke, self.rotation_frequency, self.cycles)
            for a in range(3)
        )
        return along + about


@dataclass
class Disturb6:
    """The six-direction disturbance test (module docstring), and the field's other
    constant-force protocols on the same machinery (gravity off, the hand held, a force of
    m x ``acceleration`` on the object's centre of mass along each direction in turn):
    GraspGen's tugs along five directions of the gripper frame, DexGraspNet's gravity from six
    directions of the object frame (:mod:`drake_grasp.field.presets`)."""

    #: The push is mass x acceleration [m/s^2] (module docstring).
    acceleration: float = 10.0
    #: Seconds each push acts.
    duration: float = 2.0
    #: Fail when the object has moved more than this [m] from its pose before the pushes
    #: (None: no motion threshold; the verdict is the trial's contact rule alone).
    max_translation: float | None = 0.05
    #: Fail when it has turned more than this [degrees] (None: no threshold).
    max_rotation_deg: float | None = 15.0
    #: The push directions, normalised here (empty: +x, -x, +y, -y, +z, -z).
    directions: list[list[float]] = field(default_factory=list)
    #: The frame of ``directions``: ``"world"`` (W), ``"hand"`` (the hand frame H) or
    #: ``"object"`` (the object frame O), each as it is when the first push begins.
    frame: str = "world"
    #: Seconds the grasp is held, gravity off, before the first push (after the trial's
    #: squeeze).
    settle: float = 0.0
    #: When given, the first push begins this many seconds after the fingers started closing
    #: (GraspGen's ``initial_grasp_duration``): the grasp is held for what is left of it, then
    #: for ``settle`` (None: no such wait).
    start_after_close: float | None = None

    def validated(self) -> Disturb6:
        for name in ("acceleration", "duration"):
            as_positive_float(getattr(self, name), f"disturb6.{name}")
        for name in ("max_translation", "max_rotation_deg"):
            if getattr(self, name) is not None:
                as_positive_float(getattr(self, name), f"disturb6.{name}")
        if self.frame not in DISTURB_FRAMES:
            raise GraspInputError(
                f"disturb6.frame must be one of {list(DISTURB_FRAMES)}, got {self.frame!r}"
            )
        if isinstance(self.settle, bool) or not np.isfinite(self.settle) or self.settle < 0.0:
            raise GraspInputError(f"disturb6.settle must be >= 0 s, got {self.settle!r}")
        wait = self.start_after_close
        if wait is not None and (isinstance(wait, bool) or not np.isfinite(wait) or wait < 0.0):
            raise GraspInputError(f"disturb6.start_after_close must be >= 0 s, got {wait!r}")
        self.unit_directions()
        return self

    def unit_directions(self) -> list[tuple[str, np.ndarray]]:
        """(label, unit direction in :attr:`frame`) in order; GraspInputError naming a
        direction that is not three finite numbers of non-zero length."""
        if not self.directions:
            return [
                (label, sign * np.eye(3)[axis])
                for label, axis, sign in (
                    ("+x", 0, 1.0),
                    ("-x", 0, -1.0),
                    ("+y", 1, 1.0),
                    ("-y", 1, -1.0),
                    ("+z", 2, 1.0),
                    ("-z", 2, -1.0),
                )
            ]
        out = []
        for index, raw in enumerate(self.directions):
            try:
                d = np.asarray(raw, dtype=float).reshape(3)
            except (TypeError, ValueError):
                raise GraspInputError(
                    f"disturb6.directions[{index}] must be three numbers, got {raw!r}"
                ) from None
            norm = float(np.linalg.norm(d))
            if not np.isfinite(norm) or norm == 0.0:
                raise GraspInputError(
                    f"disturb6.directions[{index}] must be finite and non-zero, got {raw!r}"
                )
            label = "[" + ",".join(f"{v:g}" for v in d) + "]"
            out.append((f"{self.frame}{label}", d / norm))
        return out

    def forces(self, mass: float, R_WF=None) -> list[tuple[str, np.ndarray]]:
        """The pushes in order, (label, force in W [N]): m x acceleration along each
        direction, turned from :attr:`frame` into W by ``R_WF`` (3 x 3; None: identity)."""
        R = np.eye(3) if R_WF is None else np.asarray(R_WF, dtype=float)
        scale = self.acceleration * float(mass)
        return [(label, scale * (R @ d)) for label, d in self.unit_directions()]


#: The frames a :class:`Disturb6`'s directions may be given in.
DISTURB_FRAMES = ("world", "hand", "object")

#: The points a :class:`Shake`'s rotation legs may turn about.
SHAKE_PIVOTS = ("object", "grasp_centre", "hand")


@dataclass
class ProtocolOutcome:
    """The object's motion relative to the hand from the protocol's start to its end (or the
    failure): displacement [m] and rotation [rad]; ``failed_at`` names the phase that failed
    (None if none did)."""

    displacement: float = 0.0
    rotation: float = 0.0
    failed_at: str | None = None
    phases: list = field(default_factory=list)


def protocol_loads(
    protocol: str, mass: float, gravity: float, shake_settings=None, disturb6_settings=None
) -> list[np.ndarray]:
    """The forces [N, in W] on the object's centre of mass a grasp must resist under
    ``protocol``, for sizing its squeeze: ``lift``, the weight; ``shake``, the weight with the
    legs' peak acceleration added along each of +-x, +-y, +-z of W (the hand's axes turn with
    the grasp, so every direction is taken); ``disturb6``, each push (gravity off)."""
    weight = np.array([0.0, 0.0, -float(mass) * float(gravity)])
    if check_protocol(protocol) == "lift":
        return [weight]
    if protocol == "disturb6":
        return [force for _, force in (disturb6_settings or Disturb6()).forces(mass)]
    peak = max(
        leg.peak_acceleration
        for leg in (shake_settings or Shake()).legs()
        if leg.kind == "translation"
    )
    loads = [weight]
    for axis in range(3):
        for sign in (1.0, -1.0):
            extra = np.zeros(3)
            extra[axis] = sign * float(mass) * peak
            loads.append(weight + extra)
    return loads


def check_protocol(name: str) -> str:
    if name not in PROTOCOLS:
        raise GraspInputError(f"unknown protocol {name!r}; expected one of {list(PROTOCOLS)}")
    return name


def object_in_hand(runner):
    """X_HO: the object's pose in the hand frame (RigidTransform)."""
    plant, ctx = runner.scene.plant, runner.plant_context
    hand_body = plant.GetBodyByName(runner.scene.hand.base_body, runner.scene.gripper)
    X_WH = plant.EvalBodyPoseInWorld(ctx, hand_body)
    return X_WH.inverse() @ plant.EvalBodyPoseInWorld(ctx, runner.scene.object_body)


def object_centre_in_hand(runner) -> np.ndarray:
    """p_HC: the object's centre of mass in the hand frame."""
    body = runner.scene.object_body
    return object_in_hand(runner) @ body.CalcCenterOfMassInBodyFrame(runner.plant_context)


def relative_motion(X_start, X_now, p_OR=None) -> tuple[float, float]:
    """(|dp|, angle) between two object poses: dp the displacement of the object's point
    ``p_OR`` (in its frame O; None: O's origin), the angle of the rotation between them."""
    p = np.zeros(3) if p_OR is None else np.asarray(p_OR, dtype=float)
    dp = float(np.linalg.norm(X_now.multiply(p) - X_start.multiply(p)))
    angle = float((X_start.rotation().inverse() @ X_now.rotation()).ToAngleAxis().angle())
    return dp, angle


def shake(runner, settings: Shake, R_WH) -> ProtocolOutcome:
    """Move the hand along and about its axes, leg after leg (module docstring); the rotation
    legs turn it about the axis through the settings' pivot (:meth:`Shake.pivot_H`), which is
    the carriage's rotation centre during the shake
    (:func:`~drake_grasp.sim.palm_carriage.set_rotation_pivot`: moved while the angles are
    zero, at both ends, so the hand does not jump)."""
    from drake_grasp.sim.palm_carriage import set_rotation_pivot

    centre = runner.palm_reference()
    R_WH = np.asarray(R_WH, dtype=float)
    plant, ctx = runner.scene.plant, runner.plant_context
    p_HP = settings.pivot_H(runner.scene.hand, object_centre_in_hand(runner))
    set_rotation_pivot(plant, ctx, p_HP)
    outcome = ProtocolOutcome()
    try:
        for leg in settings.legs():
            t0 = runner.root.get_time()
            local = np.linspace(0.0, leg.duration, 16 * leg.cycles + 1)
            if leg.kind == "translation":
                a_W = R_WH[:, leg.axis]
                q = np.repeat(centre[:, None], local.size, axis=1)
                v = np.zeros_like(q)
                q[:3] += a_W[:, None] * leg.offset(local)[None, :]
                v[:3] = a_W[:, None] * leg.rate(local)[None, :]
            else:
                q, v = rotation_samples(centre, R_WH[:, leg.axis], leg, local)
            runner.scene.driver.set_palm_samples(runner.root, t0 + local, q, v)
            kind = "translate" if leg.kind == "translation" else "rotate"
            name = f"shake_{kind}_{'xyz'[leg.axis]}"
            outcome.phases.append(name)
            runner.advance(name, leg.duration, check_drop=True)
    finally:
        set_rotation_pivot(plant, ctx, np.zeros(3))
    runner.scene.driver.set_palm_segment(runner.root, centre, centre, 0.0, 1.0)
    return outcome


def rotation_samples(centre, a_W, leg: ShakeMotion, local):
    """Carriage coordinates and rates (6 x T) that turn the hand by ``leg.offset`` about the
    world axis ``a_W`` through the carriage's pivot, from the pose ``centre``: the stages
    stay, the rotation R(t) = R_k(theta(t)) R_c0 goes in as yaw, pitch, roll (R = R_z R_y R_x,
    Drake's RollPitchYaw), the rates from the angular velocity theta' a_W."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RollPitchYaw, RotationMatrix

    a_W = np.asarray(a_W, dtype=float) / np.linalg.norm(a_W)
    centre = np.asarray(centre, dtype=float)
    yaw, pitch, roll = centre[3:6]
    R_c0 = RollPitchYaw(roll, pitch, yaw).ToRotationMatrix()
    q = np.repeat(centre[:, None], len(local), axis=1)
    v = np.zeros_like(q)
    for i, (theta, rate) in enumerate(zip(leg.offset(local), leg.rate(local))):
        rpy = RollPitchYaw(RotationMatrix(AngleAxis(float(theta), a_W)) @ R_c0)
        q[3:, i] = [rpy.yaw_angle(), rpy.pitch_angle(), rpy.roll_angle()]
        v[3:, i] = rpy.CalcRpyDtFromAngularVelocityInParent(float(rate) * a_W)[::-1]
    return q, v


def disturb6(runner, settings: Disturb6, mass: float) -> ProtocolOutcome:
    """Push the object with m x acceleration along each of the settings' directions in turn
    (module docstring; :class:`Disturb6` for the frames and the optional settle)."""
    wrench = runner.scene.wrench
    ctx = wrench.GetMyMutableContextFromRoot(runner.root)
    plant = runner.scene.plant
    outcome = ProtocolOutcome()
    settle = settings.settle
    if settings.start_after_close is not None:
        elapsed = runner.root.get_time() - closing_start(runner)
        settle += max(0.0, settings.start_after_close - elapsed)
    if settle > 0.0:
        outcome.phases.append("settle")
        runner.advance("settle", settle)
    X_start = plant.EvalBodyPoseInWorld(runner.plant_context, runner.scene.object_body)
    R_WF = disturbance_frame(runner, settings.frame)
    limit = None if settings.max_rotation_deg is None else math.radians(settings.max_rotation_deg)

    def moved_too_far():
        X = plant.EvalBodyPoseInWorld(runner.plant_context, runner.scene.object_body)
        dp, angle = relative_motion(X_start, X)
        far = settings.max_translation is not None and dp > settings.max_translation
        return far or (limit is not None and angle > limit)

    thresholds = settings.max_translation is not None or limit is not None
    for label, force in settings.forces(mass, R_WF):
        wrench.set_wrench(ctx, np.zeros(3), force)
        name = f"disturb{label}"
        outcome.phases.append(name)
        if runner.advance(name, settings.duration, until=moved_too_far if thresholds else None):
            outcome.failed_at = name
            break
    wrench.set_wrench(ctx, np.zeros(3), np.zeros(3))
    return outcome


def closing_start(runner) -> float:
    """The time [s] the fingers started closing: the end of the phase before the first
    ``close`` row of the runner's log (0 when the log has none)."""
    times = [row["time"] for row in runner.rows]
    phases = [row["phase"] for row in runner.rows]
    if "close" not in phases:
        return 0.0
    first = phases.index("close")
    return float(times[first - 1]) if first > 0 else 0.0


def disturbance_frame(runner, frame: str) -> np.ndarray:
    """R_WF (3 x 3) of a :class:`Disturb6` ``frame`` now: W, the hand frame or the object's."""
    if frame == "world":
        return np.eye(3)
    plant, ctx = runner.scene.plant, runner.plant_context
    if frame == "hand":
        body = plant.GetBodyByName(runner.scene.hand.base_body, runner.scene.gripper)
    else:
        body = runner.scene.object_body
    return plant.EvalBodyPoseInWorld(ctx, body).rotation().matrix()


__all__ = [
    "DISTURB_FRAMES",
    "PROTOCOLS",
    "Disturb6",
    "ProtocolOutcome",
    "Shake",
    "ShakeMotion",
    "check_protocol",
    "closing_start",
    "disturb6",
    "disturbance_frame",
    "object_centre_in_hand",
    "object_in_hand",
    "protocol_loads",
    "relative_motion",
    "rotation_samples",
    "shake",
]
