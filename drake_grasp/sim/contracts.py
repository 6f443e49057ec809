"""The contracts between the hand-agnostic trial and a hand, its closing and its driver.

:class:`Hand` is what ``sim/`` asks of the resolved hand it is given (it never looks one up by
name: docs/architecture.md, "The sim/hands boundary"); every
:class:`drake_grasp.hands.base.Hand` satisfies it.

:func:`~drake_grasp.sim.trial.run_grasp_trial` is the same for every hand: it asks the hand
for a :class:`Closing` (``Hand.closing(trial, grasp_object, X_WO)``: how the hand is put on
the object and closed) and, through the scene, for a :class:`Driver`
(``Hand.add_driver(parts).driver(diagram)``: how the hand's command systems are set). These
Protocols are exactly what the hand-agnostic code (``sim/trial.py``, ``sim/trial_runner.py``,
``sim/protocols.py``) calls on them; what a closing calls on its own family's driver
(``hold``, ``set_fingers``, ...) stays between the two. A new closing family is a class with
these members (``tests/test_contracts.py`` checks every registered hand against them).

Shipped: :class:`~drake_grasp.sim.prismatic_closing.PrismaticClosing`,
:class:`~drake_grasp.sim.linkage_closing.LinkageClosing`,
:class:`~drake_grasp.sim.fingertip_closing.FingertipClosing`;
:class:`~drake_grasp.sim.gripper_driver.GripperDriver`,
:class:`~drake_grasp.sim.linkage_driver.LinkageDriver`,
:class:`~drake_grasp.sim.fingertip_driver.FingertipDriver`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Hand(Protocol):
    """The resolved hand, as the hand-agnostic trial, scene and configs use it
    (``sim/trial.py``, ``trial_types.py``, ``scene.py``, ``object_spec.py``,
    ``trial_runner.py``, ``protocols.py``); a closing family may ask more of its own hands.
    The members are documented on :class:`drake_grasp.hands.base.Hand`."""

    name: str
    model_url: str
    base_body: str
    finger_bodies: Any
    finger_labels: Any
    num_fingers: int
    self_collisions: bool
    stable_rest: bool
    squeeze_along_closing_lines: bool

    def top_down_rotation(self) -> np.ndarray:
        """R_WH (3 x 3) of the top-down grasp at yaw 0."""

    def contact_body_groups(self) -> tuple[tuple[str, ...], ...]:
        """Per finger, the bodies whose contacts with the object are that finger's."""

    def friction_bodies(self) -> tuple[str, ...]:
        """The hand's bodies that get the object's friction coefficient."""

    def grasp_centre_H(self) -> np.ndarray:
        """The point midway between the pads in H [m] (the shake's pivot ``grasp_centre``)."""

    def hydroelastic_pads(self) -> bool:
        """True when the scene makes the object rigid hydroelastic for compliant pads."""

    def signs(self) -> np.ndarray:
        """Per finger, the sign of its joint coordinate's opening direction."""

    def check_squeeze(self, force: float, name: str = "squeeze_force") -> float:
        """``force`` checked against the hand's limits (GraspInputError naming ``name``)."""

    def check_trial(self, trial) -> None:
        """GraspInputError for a trial option this hand does not take."""

    def hand_frame_of(self, X_OA, convention: str = "hand") -> np.ndarray:
        """X_OH of a grasp pose X_OA given in ``convention``."""

    def closing(self, trial, grasp_object, X_WO) -> Closing:
        """The trial's approach and closing (a :class:`Closing`)."""

    def add_driver(self, parts) -> Any:
        """Add the hand's command systems to a scene being built; the parts whose
        ``driver(diagram)`` is a :class:`Driver`."""


@runtime_checkable
class Closing(Protocol):
    """One trial's approach and closing for one hand (built before the scene: it checks the
    grasp, raising GraspInputError, and says which controllers the scene needs).

    Optional: ``finish(runner)``, called after the trial's last phase (a report of the
    closing's own, e.g. the fingertip hand's torque-limit binding)."""

    #: The hand's orientation in W at the grasp (the lift, shake and disturbance frame).
    R_WH: np.ndarray
    #: The contact-target fit's residual [m] (0 when the trial gives no contact targets).
    target_residual: float
    #: The open hand's deepest penetration into the object at the grasp pose [m].
    penetration: float
    #: How far [m] the grasp pose was backed off along the approach to clear table and palm.
    back_off: float
    #: The closing's own result fields (merged into the trial's result).
    report: dict

    def force_controller_factory(self) -> Callable[[], Any] | None:
        """A factory of the scene's force controller (None: the scene needs none)."""

    def residual_controller_factory(self) -> Callable[[], Any] | None:
        """A factory of the scene's residual controller (None: the scene needs none)."""

    def place(self, runner) -> str | None:
        """Put the open hand above its grasp pose; a status when the grasp is not
        simulated (None: go on)."""

    def close(self, runner) -> None:
        """Approach and close the hand on the object (advancing ``runner``)."""

    def after_close(self, runner, contacts: list) -> Any:
        """What follows the closing (a regrasp, the force controller); the regrasp's result
        or None."""


@runtime_checkable
class Driver(Protocol):
    """The command side of a built scene: what the hand-agnostic trial sets and reads. Every
    method takes the Diagram's root context ``root``."""

    def palm_reference(self, root) -> np.ndarray:
        """The carriage's commanded coordinates now (6: x, y, z, roll, pitch, yaw)."""

    def set_palm_segment(self, root, start, end, t0: float, t1: float) -> None:
        """Move the carriage from ``start`` to ``end`` over [t0, t1] (minimum jerk)."""

    def set_palm_samples(self, root, times, q, v) -> None:
        """Follow the carriage samples ``q``, ``v`` at ``times`` (the shake protocols)."""

    def observe(self, root) -> None:
        """Record what the driver reports after a logged chunk (e.g. a torque limit)."""

    def commanded_forces(self, root) -> np.ndarray:
        """The per-finger forces [N] the command systems ask for now."""


__all__ = ["Closing", "Driver", "Hand"]
