"""The Allegro hand (right) from Drake's model package, as a hand description.

Model: ``package://drake_models/allegro_hand_description/sdf/allegro_hand_description_right.sdf``
(16 revolute joints, four fingers of four joints each; models/README_allegro.md). Its base
``hand_root`` is welded to our palm carriage (``package://drake_grasp/allegro_carriage.sdf``,
three prismatic and three revolute joints, PD position-controlled), so the palm is free-floating
and position-controlled as the parallel jaw's is.

Frames (monogram notation): W world, H the hand's ``hand_root`` frame (fingers extend along
+H_z and curl towards +H_x, the palm faces +H_x, the thumb sits on the +H_y side), B_i the
distal link of finger i (``link_3``, ``link_7``, ``link_11``, ``link_15``), T_i the centre
of finger i's fingertip sphere, p_B_iT_i = (0, 0, tip_offset_i) in B_i. All limits are read
from the SDF: the joint position limits and the effort limits (0.7 N m on every joint, the
manufacturer's figure quoted in the SDF's header).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import ContactModel

MODEL_URL = "package://drake_models/allegro_hand_description/sdf/allegro_hand_description_right.sdf"
CARRIAGE_URL = "package://drake_grasp/allegro_carriage.sdf"
#: Finger name -> its four joints (proximal to distal) and distal link.
FINGERS = {
    "index": (("joint_0", "joint_1", "joint_2", "joint_3"), "link_3"),
    "middle": (("joint_4", "joint_5", "joint_6", "joint_7"), "link_7"),
    "ring": (("joint_8", "joint_9", "joint_10", "joint_11"), "link_11"),
    "thumb": (("joint_12", "joint_13", "joint_14", "joint_15"), "link_15"),
}
PALM_JOINTS = ("palm_x", "palm_y", "palm_z", "palm_roll", "palm_pitch", "palm_yaw")
#: The fingers that grasp, thumb first: a thumb against index and middle (the ring is idle).
DEFAULT_FINGERS = ("thumb", "index", "middle")


@dataclass(frozen=True)
class AllegroFinger:
    """One finger: its joints (proximal first), distal body, fingertip sphere centre in the
    distal body frame p_BT [m] and sphere radius [m]."""

    name: str
    joints: tuple[str, ...]
    body: str
    p_BT: tuple[float, float, float]
    tip_radius: float


@dataclass(frozen=True)
class AllegroHand:
    """The right Allegro hand on a free-floating position-controlled palm.

    Attributes:
        model_url, carriage_url: the hand's and the palm carriage's SDF.
        fingers: every finger (index, middle, ring, thumb), read from the SDF.
        joint_names: the 16 hand joints in the model's order (= the plant's actuator order).
        lower, upper: joint position limits [rad] (16,), from the SDF.
        torque_limits: |tau| limits [N m] (16,), the SDF's ``<effort>``.
        contact_model: the force optimiser's model of a fingertip contact: point contact with
            friction (a rigid 12 mm sphere touches in one point and transmits no useful
            torsional moment; docs/allegro.md).
    """

    model_url: str
    carriage_url: str
    fingers: tuple[AllegroFinger, ...]
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    torque_limits: np.ndarray
    palm_joints: tuple[str, ...] = PALM_JOINTS
    contact_model: ContactModel = ContactModel.POINT_WITH_FRICTION
    name: str = "allegro"
    #: The pipeline's grasp: these fingers (thumb first) in a pinch.
    grasp_fingers: tuple[str, ...] = DEFAULT_FINGERS
    #: Half the index-middle spacing of the pinch [m] (the virtual finger's split,
    #: :mod:`drake_grasp.position.virtual_finger`): the fingertips' 12 mm radius, so that the
    #: two spheres sit side by side (24 mm apart) without touching.
    pinch_spread: float = 0.012
    #: The stand-in's spread of the pinch direction about the object's thinnest [deg].
    standin_max_yaw_deg: float = 20.0
    #: The stand-in's squeeze [N, the largest fingertip force]: too large, as the learned
    #: grasps' 75-160 N are for the parallel jaw, and above what the validation plans (1.15 x
    #: the thumb's bound on the 0.3 kg cube: 5.1 N); the 0.7 N m joints bind from about 10 N
    #: (reported, benchmarks/RESULTS.md "allegro").
    standin_squeeze_range: tuple[float, float] = (6.0, 10.0)
    #: m of the validation trials' forces, planned with mu / (1 + m) (docs/allegro.md; the
    #: 0.3 kg cube holds at m = 0.15 and drops with 0.8 x those forces).
    friction_margin: float = 0.15
    #: The trials' time step [s]: the one the Allegro's trials were measured with (the
    #: batch's 3 ms was validated for the radial hands only).
    trial_time_step: float = 1e-3
    #: How the pipeline drives this hand (:mod:`drake_grasp.pipeline.fingertip_stages`).
    drive = "fingertips"
    #: The object rests where it cannot roll (GraspObject.stable_rest_pose): the fingertips
    #: touch one after the other, and a can lying on its side rolled away (1 of 8 held).
    stable_rest = True
    #: Fingertips push along the optimised forces, not along fixed closing lines.
    squeeze_along_closing_lines = False

    @classmethod
    def from_model(cls, model_url: str = MODEL_URL) -> AllegroHand:
        """Read the fingers, tip spheres and limits from the model file."""
        from drake_grasp.model_io.sdf import read_sdf

        facts = read_sdf(model_url)
        fingers = []
        for name, (joints, body) in FINGERS.items():
            tips = [g for g in facts.link(body).collisions if g.kind == "sphere"]
            if len(tips) != 1:
                raise GraspInputError(f"{model_url}: {body!r} must have one tip sphere")
            tip = tips[0]
            fingers.append(
                AllegroFinger(name, joints, body, tuple(float(v) for v in tip.pose[:3]), tip.radius)
            )
        names = tuple(j for f in fingers for j in f.joints)
        # The model's joint order is index, middle, ring, thumb in file order; keep file order.
        order = [n for n in facts.joints if n in names]
        joints = [facts.joint(n) for n in order]
        effort = np.array([j.effort for j in joints])
        if not np.all(np.isfinite(effort) & (effort > 0)):
            raise GraspInputError(f"{model_url}: every hand joint needs an effort limit")
        return cls(
            model_url=model_url,
            carriage_url=CARRIAGE_URL,
            fingers=tuple(fingers),
            joint_names=tuple(order),
            lower=np.array([j.lower for j in joints]),
            upper=np.array([j.upper for j in joints]),
            torque_limits=effort,
        )

    @property
    def num_fingers(self) -> int:
        return len(self.fingers)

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
