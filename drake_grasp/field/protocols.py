"""The labelling protocols as data: what ``drake-grasp label --protocol`` simulates.

Each :class:`ProtocolSpec` is a plain, frozen description with its source; the simulation
(:mod:`drake_grasp.sim`) reads it, nothing here simulates. All three start the same way: the
hand is put at the grasp pose X_OH around the object floating in the free scene, the fingers
close with the squeeze F per finger (default: the hand's effort limit, as a real gripper
closes at its set force) and settle.

``lift`` (today's trial, :class:`drake_grasp.sim.trial.GraspTrial`'s defaults): gravity on,
lift 10 cm in 2 s, hold 2 s; held = the object followed the hand and every finger touches it.

``disturb6`` (BODex's MuJoCo benchmark, JYChen18/DexGraspBench ``src/task/eval_func/
fc_mocap.py``; ``src/util/hand_util.py``): gravity OFF (``mjDSBL_GRAVITY``), the hand held by
a mocap weld; after the squeeze an external force of k m g on the object (k = 10: ``10 *
external_force_direction[i] * obj_mass``) along -x, +x, -y, +y, -z, +z of the world in turn,
each for 2 s (10 x 50 steps of 0.004 s), the trial restarting from the grasp for each
direction; it fails as soon as the object has moved more than 5 cm or turned more than 15
degrees from its pose before the forces (the thresholds of the BODex paper, section VII-A,
and Dexonomy's ``config/op/eval.yaml`` ``trans_thre: 0.05``, ``rot_thre: 15``; DexGraspBench's
``config/task/eval.yaml`` at commit 0f4f657 ships looser ones, 0.10 m and 180 degrees).

``shake`` (ACRONYM, Eppner et al. ICRA 2021: a grasp is labelled a success when the object
stays in the gripper after closing and a shaking motion; the FleX code and its shaking
parameters were never released, NVlabs/6dof-graspnet#22, and the h5's
``object_motion_during_shaking_linear/angular`` integrate the object's speed during it,
NVlabs/acronym#14): our choice, after the ``lift``, the hand moves along each of its own axes
x, y, z in turn, then turns about each, each as :meth:`ShakeMotion.offset` (two cycles of
``(A/2) (1 - cos 2 pi f t)``: position and velocity continuous at both ends, the hand back
where it started). Translations: stroke A = 5 cm at f = 3 Hz, a peak acceleration of
(A/2)(2 pi f)^2 = 8.88 m/s^2 = 0.91 g: along the vertical the fingers carry between 0.1 and
1.9 times the weight, sideways the load turns by up to 42 degrees: a grasp whose friction
holds less than 1.9 times the object's weight slips, one with that margin does not.
Rotations: stroke 0.5 rad (29 degrees) at f = 2 Hz, a peak angular acceleration of
39.5 rad/s^2 (a centre of mass 5 cm from the rotation axis feels 0.2 g more).
3 x 2/3 s + 3 x 1 s = 5 s of shaking; held as for ``lift``, judged at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.wrenches import GRAVITY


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

    def twist_offset(self, t: float) -> np.ndarray:
        """[rx, ry, rz, x, y, z] of the hand in its own frame at time ``t`` (Drake's
        rotation-first spatial order)."""
        out = np.zeros(6)
        out[self.axis + (0 if self.kind == "rotation" else 3)] = float(self.offset(t))
        return out


def _shake_motions() -> tuple[ShakeMotion, ...]:
    return tuple(ShakeMotion("translation", a, 0.05, 3.0) for a in range(3)) + tuple(
        ShakeMotion("rotation", a, 0.5, 2.0) for a in range(3)
    )


@dataclass(frozen=True)
class ProtocolSpec:
    """A labelling protocol (module docstring for each one's numbers and sources).

    Attributes:
        name: ``"lift"``, ``"shake"`` or ``"disturb6"``; the results column is ``held_<name>``.
        gravity: gravity on during the protocol.
        lift_height, lift_duration, hold_duration: the lift after the squeeze [m, s, s]
            (0 for ``disturb6``).
        force_factor: k of the disturbance force k m g (``disturb6``), 0 otherwise.
        force_directions: the world directions of that force, in order.
        force_duration: seconds each force acts.
        max_displacement, max_rotation: the failure thresholds [m, rad] of the object's
            motion from its pose before the disturbances (``disturb6``; None: judged by
            ``held`` as the lift judges it).
        shake: the shake's legs in order (``shake``), empty otherwise.
        source: where the numbers come from.
    """

    name: str
    gravity: bool = True
    lift_height: float = 0.10
    lift_duration: float = 2.0
    hold_duration: float = 2.0
    force_factor: float = 0.0
    force_directions: tuple[tuple[float, float, float], ...] = ()
    force_duration: float = 0.0
    max_displacement: float | None = None
    max_rotation: float | None = None
    shake: tuple[ShakeMotion, ...] = field(default_factory=tuple)
    source: str = ""

    @property
    def column(self) -> str:
        return f"held_{self.name}"

    def disturbance_forces(self, mass: float, gravity: float = GRAVITY) -> np.ndarray:
        """(k, 3) the forces [N] on the object, in order: k m g along each direction."""
        return self.force_factor * float(mass) * gravity * np.asarray(self.force_directions)

    @property
    def duration(self) -> float:
        """Seconds of the protocol after the squeeze (each disturbance restarts from the
        grasp, so their durations add)."""
        lift = self.lift_duration + self.hold_duration if self.lift_height > 0.0 else 0.0
        forces = self.force_duration * len(self.force_directions)
        return lift + forces + sum(m.duration for m in self.shake)

    def failed(self, displacement: float, rotation: float) -> bool:
        """True when the object's motion exceeds a threshold (``disturb6``); False for a
        protocol without thresholds."""
        if self.max_displacement is not None and displacement > self.max_displacement:
            return True
        return self.max_rotation is not None and rotation > self.max_rotation


#: The protocols by name.
PROTOCOLS = {
    "lift": ProtocolSpec(
        name="lift",
        source="drake_grasp's trial: close, lift 10 cm in 2 s, hold 2 s (docs/simulation.md)",
    ),
    "disturb6": ProtocolSpec(
        name="disturb6",
        gravity=False,
        lift_height=0.0,
        lift_duration=0.0,
        hold_duration=0.0,
        force_factor=10.0,
        force_directions=(
            (-1.0, 0.0, 0.0),
            (1.0, 0.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 0.0, -1.0),
            (0.0, 0.0, 1.0),
        ),
        force_duration=2.0,
        max_displacement=0.05,
        max_rotation=math.radians(15.0),
        source="DexGraspBench src/task/eval_func/fc_mocap.py (10 m g, six directions, 2 s "
        "each, gravity off); 5 cm / 15 degrees: BODex section VII-A, Dexonomy "
        "config/op/eval.yaml",
    ),
    "shake": ProtocolSpec(
        name="shake",
        shake=_shake_motions(),
        source="ACRONYM (Eppner et al. 2021) closes then shakes; amplitude, frequency and "
        "duration are ours (module docstring): 5 cm at 3 Hz (0.91 g), 0.5 rad at 2 Hz",
    ),
}


def load_protocol(name: str) -> ProtocolSpec:
    """The protocol named ``name`` (GraspInputError listing the known ones otherwise)."""
    if name not in PROTOCOLS:
        raise GraspInputError(f"unknown protocol {name!r}; expected one of {sorted(PROTOCOLS)}")
    return PROTOCOLS[name]


__all__ = ["PROTOCOLS", "ProtocolSpec", "ShakeMotion", "load_protocol"]
