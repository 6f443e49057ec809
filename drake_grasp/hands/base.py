"""The hand interface: what the scene, the trial and the pipeline ask of a hand (docs/hands.md).

A hand is a description read from its model file (the one source of its limits). The scene
loads ``model_url``, attaches the body ``base_body`` (its frame is the hand frame H) to the free
palm carriage (:mod:`drake_grasp.sim.palm_carriage`) and sets the friction of ``finger_bodies``;
everything else the code needs of a hand goes through the members below, so that nothing
outside ``hands/`` names one. A grasp is a hand pose X_OH (the hand frame in the object frame)
plus the opening and the squeeze; ``pose_conventions`` maps other conventions' gripper frames to
H (e.g. ACRONYM's for the Panda hand).

The grasp frame G of a two-finger hand (:attr:`Hand.X_HG`, docs/hands.md "The grasp frame G"):
origin midway between the two pads' face centres (read from the model, fingers as in the
model file), **z the approach**, **x the closing axis**, pointing from the first finger's pad
towards the second's (``finger_bodies`` order), y = z x x. Every file convention of a
two-finger hand is an X_HA; ``"grasp_centre"`` (A = G) is accepted by every hand that has a G,
so one X_OG means the same grasp for every two-finger hand: X_OH = X_OG inv(X_HG).

Frames: H the hand frame (the base body's), F the grasp centre (between the fingertips when they
close), ``p_HF`` in H. ``top_down_rotation`` is R_WH of the hand's top-down grasp at yaw 0
(fingers pointing down, closing along W_y): the special case of the table scene's
``[x, y, z, yaw]`` poses.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from drake_grasp._validation import as_nonnegative_float
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.transforms import rotation_z


class Hand(ABC):
    """The interface every hand implements (module docstring).

    Data members each hand provides: ``name``, ``model_url``, ``base_body``, ``finger_joints``,
    ``finger_bodies``, ``finger_labels`` (log-column prefixes), ``max_force`` [N],
    ``finger_travel`` [m], ``contact_model`` (the force optimiser's model of one fingertip),
    ``takes_gripper_poses`` (True: the hand is placed by a gripper pose and one squeeze, the
    grasps that contacts files, poses files and policies describe; False: jointed fingers
    driven by fingertip forces, which start from the stand-in's pinches).

    What the scene, the trial and the pipeline ask of every hand (each a method, so that no
    code outside ``hands/`` branches on the hand): :meth:`add_driver` (its systems in the scene
    and the driver object the trial commands them with), :meth:`closing` (how a trial puts the
    hand on the object and closes it: the closing lines of a radial hand, the fingertip IK of
    a fingertip hand), :meth:`contact_body_groups` (which bodies are each finger for the
    contact sensor), :meth:`check_trial` (the trial options it refuses),
    :meth:`standin_grasp` (the trial fields of a stand-in pose) and the data members above.
    """

    #: The hand's own links collide with each other (False: the scene filters every pair
    #: within the hand, e.g. the Allegro's knuckle boxes, which overlap in its SDF).
    self_collisions: ClassVar[bool] = True
    #: The pipeline's position search for this hand (pipeline/stages.py): ``"contacts"`` (the
    #: switching controller on the contacts), ``"palm_pose"`` (a radial hand's palm pose along
    #: its closing lines) or ``"pinch"`` (a thumb against a virtual finger).
    position_search: ClassVar[str] = "contacts"
    #: The trial plans each fingertip's force vector itself (GraspTrial.force_mode
    #: ``"optimized"``) instead of a common squeeze.
    plans_fingertip_forces: ClassVar[bool] = False

    #: Frames of other grasp conventions: name -> X_HA (4 x 4) of that convention's gripper
    #: frame A in H. "hand" (A = H) is always accepted, "grasp_centre" (A = G) by every hand
    #: with a grasp frame (:attr:`X_HG`).
    pose_conventions: ClassVar[dict] = {}

    @property
    def X_HG(self) -> np.ndarray | None:
        """The grasp frame G in H (4 x 4; module docstring), or None for a hand without one
        (more than two fingers: no closing axis)."""
        return None

    def frame_conventions(self) -> dict:
        """Every convention this hand takes besides "hand": name -> X_HA (4 x 4)."""
        conventions = dict(self.pose_conventions)
        if self.X_HG is not None:
            conventions[GRASP_CENTRE] = np.asarray(self.X_HG, dtype=float)
        return conventions

    @property
    @abstractmethod
    def num_fingers(self) -> int:
        """How many fingers touch the object."""

    @abstractmethod
    def top_down_rotation(self) -> np.ndarray:
        """R_WH (3 x 3) of the top-down grasp at yaw 0."""

    @abstractmethod
    def grasp_centre_H(self) -> np.ndarray:
        """p_HF [m]: the grasp centre in the hand frame."""

    @abstractmethod
    def approach_direction_H(self) -> np.ndarray:
        """The unit direction (in H) along which the hand moves onto the object."""

    @abstractmethod
    def add_driver(self, parts):
        """Add the hand's command systems to a scene being built (``parts``: a
        :class:`~drake_grasp.sim.scene.SceneParts`) and return its
        :class:`~drake_grasp.sim.gripper_driver.DriverParts`, whose ``driver(diagram)`` is a
        :class:`~drake_grasp.sim.contracts.Driver`."""

    @abstractmethod
    def closing(self, trial, grasp_object, X_WO):
        """The trial's approach and closing for this hand (a
        :class:`~drake_grasp.sim.contracts.Closing`)."""

    def contact_body_groups(self) -> tuple[tuple[str, ...], ...]:
        """Per finger, the bodies whose contacts with the object are that finger's."""
        return tuple((body,) for body in self.finger_bodies)

    def friction_bodies(self) -> tuple[str, ...]:
        """The hand's bodies that get the object's friction coefficient."""
        return tuple(body for group in self.contact_body_groups() for body in group)

    def hydroelastic_pads(self) -> bool:
        """True when the hand's pads are compliant hydroelastic geometry: the scene then makes
        the object rigid hydroelastic, so that pad-object contacts are pressure patches (False:
        point contact, Drake's fallback for every pair without hydroelastic properties)."""
        return False

    def check_trial(self, trial) -> None:  # noqa: B027 (a hook: every option by default)
        """GraspInputError for a trial option this hand does not take (none by default)."""

    def signs(self) -> np.ndarray:
        """Per prismatic finger, the sign of its joint coordinate's opening direction."""
        return np.ones(self.num_fingers)

    def standin_grasp(self, grasp_object, pose) -> dict:
        """The trial fields that put the hand at a stand-in pose (``pose.pose`` = [x, y, z,
        yaw] of the grasp centre in O at rest)."""
        return {"initial_gripper_pose": [float(v) for v in pose.pose]}

    def open_hand_spheres(self, opening: float) -> tuple[np.ndarray, np.ndarray]:
        """A proxy of the open hand's collision geometry for the stand-in's feasibility check
        (:func:`drake_grasp.initial.feasibility.standin_pose_feasibility`): spheres whose centres
        (k, 3) are relative to the grasp centre F in H and radii (k,), the fingers opened to
        ``opening`` [m]. None known (empty): the open hand is not checked before the trial."""
        return np.zeros((0, 3)), np.zeros(0)

    def standin_contacts(self, grasp_object, pose):
        """(positions, normals, normal forces) of a stand-in pose closed without simulation,
        or None when the pipeline's closing model for the hand's family applies."""
        return None

    def check_squeeze(self, force: float, name: str = "squeeze_force") -> float:
        """``force`` [N per finger] if the fingers can apply it, else GraspInputError naming
        the limit (a squeeze is never clipped silently)."""
        value = as_nonnegative_float(force, name)
        if value > self.max_force:
            raise GraspInputError(
                f"{name} {value:g} N exceeds the {self.name} finger force limit "
                f"{self.max_force:g} N"
            )
        return value

    def hand_frame_of(self, X_OA, convention: str = "hand") -> np.ndarray:
        """X_OH (4 x 4) of a gripper pose X_OA given in ``convention``."""
        X_OA = np.asarray(X_OA, dtype=float)
        if convention == "hand":
            return X_OA
        if convention in self.pose_conventions:
            return X_OA @ rigid_inverse(self.pose_conventions[convention])
        conventions = self.frame_conventions()  # X_HG is built only when a pose needs it
        if convention not in conventions:
            known = ["hand", *sorted(conventions)]
            raise GraspInputError(
                f"the {self.name} hand has no pose convention {convention!r}; it takes {known} "
                "(grasps recorded for another gripper: `drake-grasp label --source-hand NAME` "
                "relabels them through the grasp frame)"
            )
        return X_OA @ rigid_inverse(conventions[convention])

    def grasp_frame_of(self, X_OA, convention: str = "hand") -> np.ndarray:
        """X_OG (4 x 4): the grasp frame of a gripper pose X_OA given in ``convention``
        (GraspInputError for a hand without a grasp frame)."""
        if self.X_HG is None:
            raise GraspInputError(
                f"the {self.name} hand has no grasp frame G (two-finger hands only): its "
                "poses cannot be given for another hand"
            )
        return self.hand_frame_of(X_OA, convention) @ np.asarray(self.X_HG, dtype=float)

    def top_down_hand_pose(self, p_WF, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """(p_WH, R_WH) of the top-down grasp with its grasp centre at ``p_WF``, yawed."""
        R_WH = rotation_z(float(yaw)) @ self.top_down_rotation()
        p_WH = np.asarray(p_WF, dtype=float) - R_WH @ self.grasp_centre_H()
        return p_WH, R_WH


#: The convention name of the grasp frame G (pose_convention="grasp_centre").
GRASP_CENTRE = "grasp_centre"


def rigid_inverse(X) -> np.ndarray:
    """The inverse of a 4 x 4 rigid transform (R^T, -R^T p): exact to round-off, unlike a
    general matrix inverse."""
    X = np.asarray(X, dtype=float)
    out = np.eye(4)
    out[:3, :3] = X[:3, :3].T
    out[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return out


def grasp_frame(origin, approach, closing) -> np.ndarray:
    """X_HG (4 x 4) from G's origin, approach (G_z) and closing axis (G_x), all in H
    (GraspInputError unless both axes are unit and orthogonal to 1e-9)."""
    z = np.asarray(approach, dtype=float)
    x = np.asarray(closing, dtype=float)
    if (
        abs(np.linalg.norm(z) - 1.0) > 1e-9
        or abs(np.linalg.norm(x) - 1.0) > 1e-9
        or abs(x @ z) > 1e-9
    ):
        raise GraspInputError(
            f"a grasp frame needs a unit approach and a unit closing axis orthogonal to it, got "
            f"approach {z.tolist()} and closing axis {x.tolist()}"
        )
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = np.asarray(origin, dtype=float)
    return X


def offset_along_approach(X_HG, depth: float) -> np.ndarray:
    """X_HA of a convention whose frame A has G's axes and lies ``depth`` [m] behind G along
    the approach (X_AG = a translation by ``depth`` along A_z: GraspGen's base link to TCP)."""
    X_GA = np.eye(4)
    X_GA[2, 3] = -float(depth)
    return np.asarray(X_HG, dtype=float) @ X_GA


__all__ = ["GRASP_CENTRE", "Hand", "grasp_frame", "offset_along_approach", "rigid_inverse"]
