"""Evaluation protocols after the fingers have closed: lift, shake and disturb6 (docs/labelling.md).

* ``lift`` (this package's trial, thesis Ch. 5): lift ``lift_height`` in ``lift_duration``,
  hold ``hold_duration``; held when the object followed the hand.
* ``shake`` (after ACRONYM, Eppner et al. 2021, whose FleX evaluation closes the gripper and
  then shakes the object; their amplitudes are not published): lift and hold as ``lift``,
  then the hand oscillates along each of its axes H_x, H_y, H_z (one sine period of
  ``period`` each, amplitude ``translation``) and about each (amplitude ``rotation``), about
  the hand origin. Defaults 2 cm and 0.2 rad at 2 Hz: peak accelerations 0.32 g and
  32 rad/s^2, the order of a quick arm motion. Held when the object is still in the hand.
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
  15 degrees are measured from the pose before the first push.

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


@dataclass
class Shake:
    """The shake protocol's motion (module docstring): per axis one period [s]."""

    translation: float = 0.02
    rotation: float = 0.2
    period: float = 0.5

    def validated(self) -> Shake:
        for name in ("translation", "rotation", "period"):
            as_positive_float(getattr(self, name), f"shake.{name}")
        return self


@dataclass
class Disturb6:
    """The six-direction disturbance test (module docstring)."""

    #: The push is mass x acceleration [m/s^2] (module docstring).
    acceleration: float = 10.0
    duration: float = 2.0
    max_translation: float = 0.05
    max_rotation_deg: float = 15.0

    def validated(self) -> Disturb6:
        for name in ("acceleration", "duration", "max_translation", "max_rotation_deg"):
            as_positive_float(getattr(self, name), f"disturb6.{name}")
        return self


@dataclass
class ProtocolOutcome:
    """The object's motion relative to the hand from the protocol's start to its end (or the
    failure): displacement [m] and rotation [rad]; ``failed_at`` names the phase that failed
    (None if none did)."""

    displacement: float = 0.0
    rotation: float = 0.0
    failed_at: str | None = None
    phases: list = field(default_factory=list)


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


def relative_motion(X_start, X_now) -> tuple[float, float]:
    """(|dp|, angle) between two object poses."""
    dp = float(np.linalg.norm(X_now.translation() - X_start.translation()))
    angle = float((X_start.rotation().inverse() @ X_now.rotation()).ToAngleAxis().angle())
    return dp, angle


def shake(runner, settings: Shake, R_WH) -> ProtocolOutcome:
    """Oscillate the hand along and about its axes (module docstring), from where it is."""
    start = object_in_hand(runner)
    centre = runner.palm_reference()
    R_WH = np.asarray(R_WH, dtype=float)
    omega = 2.0 * math.pi / settings.period
    outcome = ProtocolOutcome()
    for kind in ("translate", "rotate"):
        for axis in range(3):
            a_W = R_WH[:, axis]
            delta = np.zeros(6)
            if kind == "translate":
                delta[:3] = settings.translation * a_W
            else:  # small rotation vector a theta as [yaw, pitch, roll] = theta (a_z, a_y, a_x)
                delta[3:] = settings.rotation * a_W[::-1]
            t0 = runner.root.get_time()
            times = t0 + np.linspace(0.0, settings.period, 33)
            phase = omega * (times - t0)
            q = centre[:, None] + delta[:, None] * np.sin(phase)[None, :]
            v = delta[:, None] * (omega * np.cos(phase))[None, :]
            runner.scene.driver.set_palm_samples(runner.root, times, q, v)
            name = f"shake_{kind}_{'xyz'[axis]}"
            outcome.phases.append(name)
            runner.advance(name, settings.period, check_drop=True)
    runner.scene.driver.set_palm_segment(runner.root, centre, centre, 0.0, 1.0)
    outcome.displacement, outcome.rotation = relative_motion(start, object_in_hand(runner))
    return outcome


def disturb6(runner, settings: Disturb6, mass: float) -> ProtocolOutcome:
    """Push the object with m x acceleration along +-x, +-y, +-z of W in turn (module
    docstring)."""
    wrench = runner.scene.wrench
    ctx = wrench.GetMyMutableContextFromRoot(runner.root)
    plant = runner.scene.plant
    X_start = plant.EvalBodyPoseInWorld(runner.plant_context, runner.scene.object_body)
    start_in_hand = object_in_hand(runner)
    magnitude = settings.acceleration * mass
    limit = math.radians(settings.max_rotation_deg)
    outcome = ProtocolOutcome()
    for label, direction in (("+x", 0), ("-x", 0), ("+y", 1), ("-y", 1), ("+z", 2), ("-z", 2)):
        force = np.zeros(3)
        force[direction] = magnitude if label[0] == "+" else -magnitude
        wrench.set_wrench(ctx, np.zeros(3), force)
        name = f"disturb{label}"
        outcome.phases.append(name)

        def moved_too_far():
            X = plant.EvalBodyPoseInWorld(runner.plant_context, runner.scene.object_body)
            dp, angle = relative_motion(X_start, X)
            return dp > settings.max_translation or angle > limit

        if runner.advance(name, settings.duration, until=moved_too_far):
            outcome.failed_at = name
            break
    wrench.set_wrench(ctx, np.zeros(3), np.zeros(3))
    outcome.displacement, outcome.rotation = relative_motion(start_in_hand, object_in_hand(runner))
    return outcome


__all__ = [
    "PROTOCOLS",
    "Disturb6",
    "ProtocolOutcome",
    "Shake",
    "check_protocol",
    "disturb6",
    "object_in_hand",
    "relative_motion",
    "shake",
]
