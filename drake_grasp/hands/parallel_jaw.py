"""The parallel-jaw gripper (models/parallel_jaw_gripper.sdf) as a hand description.

Frames: P the palm (y = closing axis, fingers along -z), F the midpoint between the two pad
faces, ``p_PF = (0, 0, -finger_length)``. The palm's joints are ``[x, y, z, yaw]`` of P in W
(three carriages and a yaw joint starting at the world origin), position-controlled by the
model's PD gains; each finger is force-controlled along its opening axis (the actuation is the
force, negative squeezes), its joint coordinate the pad face's offset from the closing-axis
midpoint. Limits (finger travel, force) are the SDF's joint limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp._validation import as_finite_array, as_nonnegative_float
from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import ContactModel

MODEL_URL = "package://drake_grasp/parallel_jaw_gripper.sdf"


@dataclass(frozen=True)
class ParallelJawHand:
    """A two-finger parallel jaw.

    Attributes:
        model_url: the SDF the scene loads.
        palm_joints: the palm's joints in the order of the palm pose [x, y, z, yaw].
        finger_joints, finger_bodies: per finger (left = +P_y first), its prismatic joint and
            its body (whose collision geometry are the pads).
        finger_length: |p_PF| [m], palm origin to pad-face midpoint along -P_z.
        finger_travel: the joints' upper limit [m] (pad offset 0 .. travel per finger).
        max_force: the finger actuators' effort limit [N]: the largest squeeze.
        contact_model: the model the force optimiser uses for a finger (the thesis' soft
            finger: a pad of 2 x 2 spheres transmits a torsional moment).
    """

    model_url: str
    palm_joints: tuple[str, ...]
    finger_joints: tuple[str, ...]
    finger_bodies: tuple[str, ...]
    finger_length: float
    finger_travel: float
    max_force: float
    contact_model: ContactModel = ContactModel.SOFT_FINGER
    name: str = "parallel_jaw"

    @classmethod
    def from_model(cls, model_url: str = MODEL_URL) -> ParallelJawHand:
        """Read the geometry and limits from the model file."""
        from drake_grasp.model_files import read_sdf

        facts = read_sdf(model_url)
        finger_joints = ("left_finger_joint", "right_finger_joint")
        finger_bodies = ("left_finger", "right_finger")
        joints = [facts.joint(name) for name in finger_joints]
        travel = {j.upper for j in joints}
        effort = {j.effort for j in joints}
        length = {-float(facts.link(body).pose[2]) for body in finger_bodies}
        if len(travel) != 1 or len(effort) != 1 or len(length) != 1:
            raise GraspInputError(f"{model_url}: the two fingers must be symmetric")
        return cls(
            model_url=model_url,
            palm_joints=("palm_x", "palm_y", "palm_z", "palm_yaw"),
            finger_joints=finger_joints,
            finger_bodies=finger_bodies,
            finger_length=length.pop(),
            finger_travel=travel.pop(),
            max_force=effort.pop(),
        )

    @property
    def num_fingers(self) -> int:
        return len(self.finger_joints)

    @property
    def p_PF(self) -> tuple[float, float, float]:
        """The pad-face midpoint F in the palm frame P [m]."""
        return (0.0, 0.0, -self.finger_length)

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

    def palm_pose_for_midpoint(self, p_WF, yaw: float) -> np.ndarray:
        """Palm joint coordinates [x, y, z, yaw] that put F at ``p_WF``: the palm only yaws
        about the vertical, so p_WP = p_WF + (0, 0, finger_length)."""
        p = as_finite_array(p_WF, "p_WF", (3,))
        return np.array([p[0], p[1], p[2] + self.finger_length, float(yaw)])
