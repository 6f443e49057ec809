"""The Allegro hand (right) from Drake's model package: a fingertip hand on the free palm.

Model: ``package://drake_models/allegro_hand_description/sdf/allegro_hand_description_right.sdf``
(four fingers of four revolute joints each; models/README_allegro.md). Its base ``hand_root``
is the hand frame H, driven by the scene's six-joint carriage
(:mod:`drake_grasp.sim.palm_carriage`) as every hand's base is. The fingers, their joints and
their fingertip spheres are read from the model's kinematic tree: a finger is the chain of
joints from ``hand_root`` to a link with one collision sphere (its tip); the joint and torque
limits are the SDF's (0.7 N m on every joint, the manufacturer's figure quoted in its header).

Frames (monogram notation): W world, H the hand's ``hand_root`` frame (fingers extend along
+H_z and curl towards +H_x, the palm faces +H_x, the thumb sits on the +H_y side), B_i the
distal link of finger i, T_i the centre of finger i's fingertip sphere, p_B_iT_i in B_i.
The top-down grasp has R_WH = RotY(90 deg): the palm faces down, the fingers point along +W_x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.base import Hand
from drake_grasp.mechanics.contact import ContactModel

MODEL_URL = "package://drake_models/allegro_hand_description/sdf/allegro_hand_description_right.sdf"
#: The model's distal links -> the fingers' names (the model numbers its links only).
FINGER_NAMES = {"link_3": "index", "link_7": "middle", "link_11": "ring", "link_15": "thumb"}
#: The fingers that grasp, thumb first: a thumb against index and middle (the ring is idle).
DEFAULT_FINGERS = ("thumb", "index", "middle")
#: Where the top-down palm stands relative to the pinch centre (the IK's first guess):
#: ``height`` above it and ``reach`` back along the fingers (``top_grasp_palm_guess``).
PALM_HEIGHT, PALM_REACH = 0.08, 0.095


@dataclass(frozen=True)
class AllegroFinger:
    """One finger: its joints (proximal first), distal body, fingertip sphere centre in the
    distal body frame p_BT [m], sphere radius [m] and every link its joints move."""

    name: str
    joints: tuple[str, ...]
    body: str
    p_BT: tuple[float, float, float]
    tip_radius: float
    links: tuple[str, ...] = ()


def _finger_chains(facts, base: str):
    """(distal link, joints base-first, links base-first) of every chain from ``base`` to a
    link with exactly one collision sphere."""
    by_child = {j.child: (name, j) for name, j in facts.joints.items()}
    chains = []
    for link_name, link in facts.links.items():
        if sum(g.kind == "sphere" for g in link.collisions) != 1:
            continue
        joints, links, current = [], [], link_name
        while current != base and current in by_child:
            name, joint = by_child[current]
            joints.append(name)
            links.append(current)
            current = joint.parent
        if current == base and joints:
            chains.append((link_name, tuple(reversed(joints)), tuple(reversed(links))))
    return chains


@dataclass(frozen=True)
class AllegroHand(Hand):
    """The right Allegro hand on the free palm (module docstring).

    Attributes:
        model_url: the hand's SDF.
        fingers: every finger (index, middle, ring, thumb), read from the SDF.
        joint_names: the hand's joints in the model's order.
        lower, upper: joint position limits [rad], from the SDF.
        torque_limits: |tau| limits [N m], the SDF's ``<effort>``.
        contact_model: the force optimiser's model of a fingertip contact: point contact with
            friction (a rigid 12 mm sphere touches in one point and transmits no useful
            torsional moment; docs/allegro.md).
        grasp_fingers: the fingers that touch the object, thumb first.
    """

    model_url: str
    fingers: tuple[AllegroFinger, ...]
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    torque_limits: np.ndarray
    contact_model: ContactModel = ContactModel.POINT_WITH_FRICTION
    name: str = "allegro"
    grasp_fingers: tuple[str, ...] = DEFAULT_FINGERS
    base_body: str = "hand_root"
    #: Half the index-middle spacing of the pinch [m] (the virtual finger's split,
    #: :mod:`drake_grasp.position.virtual_finger`): the fingertips' 12 mm radius, so that the
    #: two spheres sit side by side (24 mm apart) without touching.
    pinch_spread: float = 0.012
    #: The stand-in's spread of the pinch direction about the object's thinnest [deg].
    standin_max_yaw_deg: float = 20.0
    #: The stand-in's squeeze [N, the largest fingertip force]: too large on purpose, as the
    #: learned grasps' are for the parallel jaw, and above what the validation plans; where the
    #: joints bind: docs/allegro.md, "In the pipeline", and benchmarks/RESULTS.md "allegro".
    standin_squeeze_range: tuple[float, float] = (6.0, 10.0)
    #: m of the validation trials' forces, planned with mu / (1 + m) (the bracket it was
    #: chosen by: docs/allegro.md, "Trial").
    friction_margin: float = 0.15

    #: Jointed fingers driven by fingertip forces: no gripper pose places it (Hand).
    takes_gripper_poses = False
    #: The object rests where it cannot roll (GraspObject.stable_rest_pose): the fingertips
    #: touch one after the other and would roll a lying can away (docs/allegro.md, "In the
    #: pipeline").
    stable_rest = True
    #: Fingertips push along the optimised forces, not along fixed closing lines.
    squeeze_along_closing_lines = False
    self_collisions: ClassVar[bool] = False
    position_search: ClassVar[str] = "pinch"
    plans_fingertip_forces: ClassVar[bool] = True
    #: No prismatic finger: no common squeeze limit (the joint torques are clipped at the
    #: SDF's effort and the trial reports it, TrialResult.torque_limit_binding).
    max_force: ClassVar[float] = math.inf

    @classmethod
    def from_model(cls, model_url: str = MODEL_URL, base_body: str = "hand_root") -> AllegroHand:
        """Read the fingers, tip spheres and limits from the model file."""
        from drake_grasp.model_io.sdf import read_sdf

        facts = read_sdf(model_url)
        fingers = []
        for body, joints, links in _finger_chains(facts, base_body):
            if body not in FINGER_NAMES:
                raise GraspInputError(f"{model_url}: unknown fingertip link {body!r}")
            (tip,) = [g for g in facts.link(body).collisions if g.kind == "sphere"]
            p_BT = tuple(float(v) for v in tip.pose[:3])
            fingers.append(AllegroFinger(FINGER_NAMES[body], joints, body, p_BT, tip.radius, links))
        if not fingers:
            raise GraspInputError(f"{model_url}: no finger ends in a tip sphere")
        names = {j for f in fingers for j in f.joints}
        order = [n for n in facts.joints if n in names]  # the model's file order
        joints = [facts.joint(n) for n in order]
        effort = np.array([j.effort for j in joints])
        if not np.all(np.isfinite(effort) & (effort > 0)):
            raise GraspInputError(f"{model_url}: every hand joint needs an effort limit")
        by_name = {f.name: f for f in fingers}
        return cls(
            model_url=model_url,
            fingers=tuple(by_name[n] for n in ("index", "middle", "ring", "thumb") if n in by_name),
            joint_names=tuple(order),
            lower=np.array([j.lower for j in joints]),
            upper=np.array([j.upper for j in joints]),
            torque_limits=effort,
            base_body=base_body,
        )

    # -- what touches -------------------------------------------------------------------------
    @property
    def num_fingers(self) -> int:
        """The contact fingers (``grasp_fingers``)."""
        return len(self.grasp_fingers)

    @property
    def contact_fingers(self) -> tuple[AllegroFinger, ...]:
        return self.select(self.grasp_fingers)

    @property
    def finger_bodies(self) -> tuple[str, ...]:
        """The contact fingers' distal links (the trial's slip and drop are measured on them)."""
        return tuple(f.body for f in self.contact_fingers)

    @property
    def finger_labels(self) -> tuple[str, ...]:
        return tuple(self.grasp_fingers)

    def contact_body_groups(self) -> tuple[tuple[str, ...], ...]:
        """Every link of each contact finger (a finger touches with any of them)."""
        return tuple(f.links for f in self.contact_fingers)

    def friction_bodies(self) -> tuple[str, ...]:
        return (self.base_body, *(link for f in self.fingers for link in f.links))

    def finger(self, name: str) -> AllegroFinger:
        for finger in self.fingers:
            if finger.name == name:
                return finger
        raise GraspInputError(
            f"unknown Allegro finger {name!r}; expected one of {[f.name for f in self.fingers]}"
        )

    def select(self, names) -> tuple[AllegroFinger, ...]:
        """The fingers named ``names`` in that order (GraspInputError for an unknown one or a
        repeated one)."""
        names = list(names)
        if len(set(names)) != len(names) or not names:
            raise GraspInputError(f"finger names must be distinct and non-empty, got {names!r}")
        return tuple(self.finger(n) for n in names)

    # -- the Hand interface -------------------------------------------------------------------
    def top_down_rotation(self) -> np.ndarray:
        """RotY(90 deg): x_H (the palm's normal) down, z_H (the fingers) along +W_x."""
        return np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

    def grasp_centre_H(self) -> np.ndarray:
        """The pinch centre of the IK's first guess: ``PALM_HEIGHT`` along the palm normal
        +H_x, ``PALM_REACH`` along the fingers +H_z."""
        return np.array([PALM_HEIGHT, 0.0, PALM_REACH])

    def approach_direction_H(self) -> np.ndarray:
        """The palm faces +H_x: it moves onto the object along it."""
        return np.array([1.0, 0.0, 0.0])

    def add_driver(self, parts):
        from drake_grasp.sim.fingertip_driver import add_fingertip_driver

        return add_fingertip_driver(parts, self)

    def closing(self, trial, grasp_object, X_WO):
        from drake_grasp.sim.fingertip_closing import FingertipClosing

        return FingertipClosing(self, trial, grasp_object, X_WO)

    def check_trial(self, trial) -> None:
        """The fingertips go to ``contact_targets`` (thumb first) by IK: the palm poses of the
        prismatic hands and their controllers do not apply."""
        options = ("initial_gripper_pose", "hand_pose", "use_residual_controller")
        options += ("use_force_controller",)
        given = [n for n in options if getattr(trial, n) not in (None, False)]
        if given:
            raise GraspInputError(f"the {self.name} hand's trial does not take {given}")
        if trial.contact_targets is None:
            raise GraspInputError(
                f"the {self.name} hand's trial needs contact_targets (thumb first)"
            )

    def standin_grasp(self, grasp_object, pose) -> dict:
        """The stand-in's pinch targets (:func:`~drake_grasp.sim.fingertip_plan.pinch_targets`)
        at the pose's centre offset and yaw."""
        return {"contact_targets": self.standin_targets(grasp_object, pose).tolist()}

    def standin_targets(self, grasp_object, pose) -> np.ndarray:
        from drake_grasp.sim.fingertip_plan import pinch_targets

        return pinch_targets(
            grasp_object, self.pinch_spread, offset_O=pose.pose[:3], yaw=float(pose.pose[3])
        )

    def standin_contacts(self, grasp_object, pose):
        """The pinch targets with the squeeze's internal-force pattern (no simulation)."""
        from drake_grasp.sim.fingertip_plan import fingertip_contacts, squeeze_forces

        targets = self.standin_targets(grasp_object, pose)
        contacts = fingertip_contacts(grasp_object, targets)
        forces = squeeze_forces(contacts, float(pose.squeeze_force))[:, 0]
        return targets, np.array([c.normal for c in contacts]), forces


__all__ = ["DEFAULT_FINGERS", "MODEL_URL", "AllegroFinger", "AllegroHand"]
