"""The graded labels beside a trial's verdict: motions, the time of failure, the load survived.

Definitions (docs/simulation.md, "Graded labels"; X_HO is the object's pose in the hand frame,
:func:`~drake_grasp.sim.protocols.object_in_hand`):

* ``motion_closing_linear`` / ``_angular`` [m, rad]: |dp| and the rotation angle between X_HO
  at the grasp pose (the hand where the grasp puts it, the object at rest, before anything
  moves) and X_HO when the closing ends (the fingers stopped, before the object's weight comes
  on). ACRONYM's ``object_motion_during_closing_linear`` / ``_angular`` for FleX.
* ``motion_protocol_linear`` / ``_angular``: the same from the end of the closing to the end of
  the protocol or its failure (the release of the object into the fingers included).
  ACRONYM's ``object_motion_during_shaking_*`` integrate the object's speed instead
  (NVlabs/acronym#14): ours are the net displacement, a lower bound of theirs.
* dp in both is the displacement of the object's point ``GraspTrial.motion_point`` (O's
  origin by default; the labeller's: the origin of the grasp file's object frame, the point
  FleX's linear motions follow, docs/labelling.md "Against FleX: the ACRONYM table").
* ``failure_time`` [s]: from the end of the closing to the failure: the drop check or the
  disturbance's limit firing, or the end of the protocol when the verdict fails only there
  (the held rule's final forces or lift); NaN when held or without a verdict.
* ``load_survived`` [N]: the largest :func:`phase_load` among the protocol's load phases
  (:data:`LOAD_PHASES`: lift, hold, shake legs, pushes, disturbance) that ended before the
  failure (every one when held; 0 when the first one failed). A phase's load is the force
  the fingers must apply to make the object follow the hand at the phase's peak: m |a - g|
  with a the object's commanded acceleration (rigidly in the hand), plus any push.
"""

from __future__ import annotations

import math

import numpy as np

#: The graded labels' names (TrialResult fields and the label's result columns).
GRADED_COLUMNS = (
    "motion_closing_linear",
    "motion_closing_angular",
    "motion_protocol_linear",
    "motion_protocol_angular",
    "failure_time",
    "load_survived",
)

#: Peak of the minimum-jerk blend's second derivative, max |sigma''(s)| = 10 / sqrt(3) at
#: s = (3 -+ sqrt 3) / 6 (sigma = 10 s^3 - 15 s^4 + 6 s^5): a lift of h in T peaks at
#: 5.7735 h / T^2.
MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)

#: Samples per shake leg for its peak load.
_LEG_SAMPLES = 257


def is_load_phase(name: str) -> bool:
    """Whether the phase ``name`` loads the grasp by the protocol's design (:data:`LOAD_PHASES`)."""
    return name in LOAD_PHASES or name.startswith(("shake_", "disturb"))


#: The protocol phases whose loads count for ``load_survived`` (shake legs ``shake_*`` and
#: disturb6's pushes ``disturb*`` too); the release and the squeeze before the pushes do not.
LOAD_PHASES = ("lift", "hold", "disturbance", "settle")


def phase_load(name: str, trial, mass: float, gravity: float, R_WH, p_HO) -> float:
    """The load [N] of the protocol phase ``name`` (module docstring). ``gravity`` [m/s^2]
    is the scene's, ``R_WH`` the hand's orientation as the protocol starts, ``p_HO`` [m] the
    object's centre then, in the hand frame, from the point the shake's rotation legs turn
    about (:meth:`~drake_grasp.sim.protocols.Shake.pivot_H`)."""
    g_W = np.array([0.0, 0.0, -float(gravity)])
    m = float(mass)
    if name == "lift":
        a = MIN_JERK_PEAK * trial.lift_height / trial.lift_duration**2
        return m * float(np.linalg.norm(g_W - np.array([0.0, 0.0, a])))
    if name.startswith("shake_"):
        return m * _leg_peak(name, trial.shake, g_W, np.asarray(R_WH, float), np.asarray(p_HO))
    if name.startswith("disturb") and name != "disturbance":
        push = dict(trial.disturb6.forces(m))[name[len("disturb") :]]
        return float(np.linalg.norm(push + m * g_W))
    if name == "disturbance" and trial.disturbance is not None:
        return float(np.linalg.norm(np.asarray(trial.disturbance.force, float) + m * g_W))
    return m * float(gravity)


def _leg_peak(name: str, shake, g_W, R_WH, p_HO) -> float:
    """max_t |a(t) - g| [m/s^2] of the shake leg ``name`` (``shake_translate_x`` ...)."""
    kind = "translation" if "_translate_" in name else "rotation"
    axis = "xyz".index(name[-1])
    leg = next(leg for leg in shake.legs() if leg.kind == kind and leg.axis == axis)
    t = np.linspace(0.0, leg.duration, _LEG_SAMPLES)
    w = 2.0 * math.pi * leg.frequency
    k_W = R_WH[:, axis]
    second = 0.5 * leg.stroke * w**2 * np.cos(w * t)  # d^2 offset / dt^2
    if kind == "translation":
        a_W = second[:, None] * k_W[None, :]
    else:  # the object at r from the pivot, turned by theta(t) about k
        rate = leg.rate(t)
        r0 = R_WH @ p_HO
        a_W = np.empty((t.size, 3))
        for i, theta in enumerate(leg.offset(t)):
            r = _rotate(r0, k_W, float(theta))
            a_W[i] = second[i] * np.cross(k_W, r) - rate[i] ** 2 * (r - k_W * (k_W @ r))
    return float(np.max(np.linalg.norm(a_W - g_W[None, :], axis=1)))


def _rotate(v, k, theta: float) -> np.ndarray:
    """Rodrigues: v turned by theta about the unit axis k."""
    c, s = math.cos(theta), math.sin(theta)
    return v * c + np.cross(k, v) * s + k * (k @ v) * (1.0 - c)


def load_survived(phases: list[str], failed_phase: str | None, loads: dict) -> float:
    """The largest load among the load phases before ``failed_phase`` (all of them when it
    is None); ``phases`` in order, ``loads`` by name; 0 when none ended before the failure."""
    survived = 0.0
    for name in phases:
        if name == failed_phase:
            break
        if is_load_phase(name):
            survived = max(survived, float(loads[name]))
    return survived


def phases_after(rows: list[dict], t0: float) -> list[str]:
    """The phases logged after time ``t0``, in order, each once."""
    out: list[str] = []
    for row in rows:
        if row["time"] > t0 + 1e-12 and (not out or out[-1] != row["phase"]):
            if row["phase"] not in out:
                out.append(row["phase"])
    return out


__all__ = [
    "GRADED_COLUMNS",
    "LOAD_PHASES",
    "MIN_JERK_PEAK",
    "is_load_phase",
    "load_survived",
    "phase_load",
    "phases_after",
]
