"""The Franka Emika Panda hand from Drake's model package, as a hand description.

Model: ``package://drake_models/franka_description/urdf/panda_hand.urdf`` (models/README_panda.md):
the base ``panda_hand`` and two prismatic fingers, each actuated on its own (Drake has no
``<mimic>``), effort limit 20 N, travel 0.045 m each, collision spheres only (per finger a 9 mm
and a 12 mm sphere and four 1 mm pad spheres; four 5 cm spheres on the hand body). Everything
below is read from the URDF.

Frames: H = ``panda_hand``: the fingers extend along +H_z and close along H_y;
``panda_finger_joint2`` (the left finger, +H_y) opens with growing q in [0, 0.045],
``panda_finger_joint1`` (the right finger, -H_y) with shrinking q in [-0.045, 0]. F, the grasp
centre, is the midpoint of the four pad spheres' centres of the two fingers, on the H_z axis:
p_HF = (0, 0, z_joint + mean z of the pad spheres) = (0, 0, 0.0584 + 0.045) m.

The ACRONYM / Contact-GraspNet gripper frame A (``pose_convention="acronym"``;
NVlabs/acronym ``acronym_tools/acronym.py``, ``create_gripper_marker``): z along the approach,
x along the closing axis, the open fingers at x = +-0.041 m, the pads between z = 0.066 and
0.112 m. It is H turned by 90 degrees about H_z (A_x = H_y, A_y = -H_x, A_z = H_z) with the same
origin: X_HA = [R_z(90 deg), 0].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.parallel_jaw import ParallelJawHand

MODEL_URL = "package://drake_models/franka_description/urdf/panda_hand.urdf"
#: Left (+H_y) finger first, as every parallel jaw lists them.
FINGER_JOINTS = ("panda_finger_joint2", "panda_finger_joint1")
#: X_HA of the ACRONYM gripper frame A (module docstring).
X_H_ACRONYM = np.array(
    [[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


@dataclass(frozen=True)
class PandaHand(ParallelJawHand):
    """The Panda hand: a parallel jaw whose fingers extend along +H_z (module docstring).

    Attributes (besides :class:`~drake_grasp.hands.parallel_jaw.ParallelJawHand`'s):
        grasp_centre: p_HF [m], read from the URDF.
    """

    name: str = "panda"
    base_body: str = "panda_hand"
    grasp_centre: tuple[float, float, float] = (0.0, 0.0, 0.1034)
    #: The stand-in's squeeze per finger [N]: up to the 20 N limit, from half of it.
    standin_squeeze_range = (10.0, 20.0)
    pose_conventions: ClassVar[dict] = {"acronym": X_H_ACRONYM}

    @classmethod
    def from_model(cls, model_url: str = MODEL_URL) -> PandaHand:
        """Read the fingers' joints, travel, force limit and pads from the URDF."""
        from drake_grasp.model_io.sdf import read_sdf

        facts = read_sdf(model_url)
        joints = [facts.joint(name) for name in FINGER_JOINTS]
        bodies = tuple(j.child for j in joints)
        signs, travel, axes = [], set(), []
        for name, joint in zip(FINGER_JOINTS, joints):
            if joint.type != "prismatic" or joint.axis is None:
                raise GraspInputError(f"{model_url}: {name} must be a prismatic joint")
            sign = 1.0 if joint.upper > 0.0 else -1.0
            signs.append(sign)
            travel.add(round(max(abs(joint.lower), abs(joint.upper)), 12))
            axes.append(tuple(sign * float(v) for v in joint.axis))
        efforts = {j.effort for j in joints}
        if len(travel) != 1 or len(efforts) != 1:
            raise GraspInputError(f"{model_url}: the fingers must be alike")
        pads = [
            g.pose[2] + j.origin[2]
            for j, body in zip(joints, bodies)
            for g in facts.link(body).collisions
            if g.kind == "sphere" and g.radius <= 0.0015
        ]
        if not pads:
            raise GraspInputError(f"{model_url}: no pad spheres (radius <= 1.5 mm) on the fingers")
        return cls(
            model_url=model_url,
            finger_joints=FINGER_JOINTS,
            finger_bodies=bodies,
            finger_length=float(np.mean(pads)),
            finger_travel=travel.pop(),
            max_force=efforts.pop(),
            opening_axes=tuple(axes),
            finger_signs=tuple(signs),
            grasp_centre=(0.0, 0.0, float(np.mean(pads))),
        )

    @property
    def p_PF(self) -> tuple[float, float, float]:
        """The grasp centre F in the hand frame H [m] (the fingers extend along +H_z)."""
        return tuple(float(v) for v in self.grasp_centre)

    def top_down_rotation(self) -> np.ndarray:
        """R_WH = R_y(180 deg): the fingers point down, the left finger towards +W_y."""
        return np.diag([-1.0, 1.0, -1.0])

    def approach_direction_H(self) -> np.ndarray:
        return np.array([0.0, 0.0, 1.0])


__all__ = ["FINGER_JOINTS", "MODEL_URL", "X_H_ACRONYM", "PandaHand"]
