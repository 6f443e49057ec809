"""The Robotiq 2F-85: a parallel gripper whose pads ride on a four-bar linkage per side.

Model: ``package://drake_grasp/robotiq_2f_85/robotiq_2f_85.sdf`` (models/robotiq_2f_85/
README_robotiq_2f_85.md: every number's source in ROS-Industrial's BSD description). One
actuated joint, ``finger_joint`` (the left outer knuckle, q in [0, 0.8] rad, 0 open); the right
outer knuckle follows it (a coupler constraint, the xacro's mimic); on each side a ball
constraint closes the parallelogram outer knuckle - inner finger - inner knuckle - base, so the
inner finger (the pad) translates without turning. Everything below is read from the model
with Drake (joint frames, pad spheres, ball-constraint points, effort limit); what the model
cannot say is :class:`LinkageSpec`.

Frames: H = ``robotiq_arg2f_base_link`` (fingers along +H_z, closing along H_y; the right pad
at +H_y is finger 1, as every parallel jaw lists its +y finger first). Side s has its outer
knuckle pivot A_s, the inner finger's pivot C_s (on the outer finger) and its pad-face centre
P_s (the front of its sphere grid); turning the knuckle by q about its axis a_s moves C_s and,
the coupler translating, every point of the pad by (R(a_s, q) - I)(C_s - A_s). The half opening
h(q) is the pads' distance from the H_z axis; the pads also move along +H_z as they close
(13.9 mm over the stroke).

Grasp frame G (``X_HG``, ``pose_convention="grasp_centre"``, every two-finger hand's rule):
origin midway between the pad centres with the fingers fully open (q = 0), z the approach
(H_z), x the closing axis from the first pad (the right, +H_y) towards the second: -H_y.
GraspGen's convention (``pose_convention="graspgen"``): its gripper frame at the base link,
``depth`` = 0.130324 m behind the TCP along the approach (NVlabs/GraspGen
``config/grippers/robotiq_2f_85.yaml``: "base-link to TCP Z; matches
contact_points.location[2]"); the model's pads' centre is at that same height above
``robotiq_arg2f_base_link`` (0.130324 m), so A has H's origin and G's axes.
Because the pads rise as they close, the pads meet an object of half width h at
:meth:`RobotiqHand.grasp_centre_at` (h), not at G: a caller that wants the pads centred on a
contact pair places the hand with that point (docs/hands.md).

Force: by virtual work, a squeeze f per pad needs the driving torque
tau = f sum_s dh_s/dq (both knuckles turn with q), :meth:`RobotiqHand.squeeze_torque`. The
limit per pad is the SDF's effort over the largest sum_s dh_s/dq of the stroke.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import ClassVar

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.hands.base import offset_along_approach
from drake_grasp.hands.parallel_jaw import ParallelJawHand

MODEL_URL = "package://drake_grasp/robotiq_2f_85/robotiq_2f_85.sdf"
#: GraspGen's 2F-85 base link to TCP [m] (config/grippers/robotiq_2f_85.yaml ``depth``).
GRASPGEN_DEPTH = 0.130324


@dataclass(frozen=True)
class LinkageSpec:
    """What the 2F-85's model file cannot say (the rest is read from it).

    Attributes:
        name: the hand's name (log columns, messages).
        model_url: the SDF.
        base_body: the body the palm carriage drives (its frame is H).
        sides: per finger (right, +H_y, first), (outer-knuckle joint, inner knuckle body,
            inner finger body): the joint that turns the side's crank by q, the two bodies the
            side's ball constraint joins (the inner finger carries the pad).
        side_bodies: per finger, its bodies (the inner finger first): an object touching any
            of them touches that finger.
        driving_joint: the one actuated joint.
        joint_multipliers: every linkage joint's angle per unit of the driving angle q: the
            xacro's mimic multipliers (robotiq_arg2f_85_model_macro.xacro lines 146, 157, 190);
            the model enforces them by the coupler and the loops, the hand uses them to set a
            consistent configuration.
        pad_prefix: the name prefix of the pad spheres among the finger's collision geometry.
        finger_labels: log-column prefixes, per finger.
        grip_force_range: Robotiq's published grip force of the 2F-85 [N] (20-235 N); the
            upper end is the SDF effort's per-pad force, the pair is the stand-in's range.
    """

    name: str = "robotiq_2f_85"
    model_url: str = MODEL_URL
    base_body: str = "robotiq_arg2f_base_link"
    sides: tuple[tuple[str, str, str], ...] = (
        ("right_outer_knuckle_joint", "right_inner_knuckle", "right_inner_finger"),
        ("finger_joint", "left_inner_knuckle", "left_inner_finger"),
    )
    side_bodies: tuple[tuple[str, ...], ...] = tuple(
        tuple(
            f"{side}_{link}"
            for link in ("inner_finger", "inner_knuckle", "outer_finger", "outer_knuckle")
        )
        for side in ("right", "left")
    )
    driving_joint: str = "finger_joint"
    joint_multipliers: tuple[tuple[str, float], ...] = (
        ("finger_joint", 1.0),
        ("right_outer_knuckle_joint", 1.0),
        ("left_inner_knuckle_joint", 1.0),
        ("right_inner_knuckle_joint", 1.0),
        ("left_inner_finger_joint", -1.0),
        ("right_inner_finger_joint", -1.0),
    )
    pad_prefix: str = "pad_"
    finger_labels: tuple[str, ...] = ("right", "left")
    grip_force_range: tuple[float, float] = (20.0, 235.0)


@dataclass(frozen=True)
class FourBarSide:
    """One side's parallelogram in H at q = 0 (module docstring), read from the model.

    Attributes: ``pivot`` A, ``crank`` C - A, ``axis`` a (unit), ``pad`` P (the pad-face
    centre), ``normal`` n (the pad face's unit normal, towards the other pad), all in H [m].
    """

    pivot: tuple[float, float, float]
    crank: tuple[float, float, float]
    axis: tuple[float, float, float]
    pad: tuple[float, float, float]
    normal: tuple[float, float, float]

    def _arms(self) -> tuple[np.ndarray, np.ndarray]:
        """u = a x r and w = r - a (a . r) (r = C - A): R(a, q) r - r = (cos q - 1) w + sin q u."""
        a, r = np.asarray(self.axis), np.asarray(self.crank)
        return np.cross(a, r), r - a * float(a @ r)

    def pad_at(self, q: float) -> np.ndarray:
        """P(q) in H: the pad translated with the coupler."""
        u, w = self._arms()
        return np.asarray(self.pad) + (math.cos(q) - 1.0) * w + math.sin(q) * u

    def _rate(self, q: float, direction) -> float:
        """dP/dq . direction = cos q (u . d) - sin q (w . d), in plain floats (the driver
        evaluates it every step)."""
        a, r = self.axis, self.crank
        ar = a[0] * r[0] + a[1] * r[1] + a[2] * r[2]
        u = (a[1] * r[2] - a[2] * r[1], a[2] * r[0] - a[0] * r[2], a[0] * r[1] - a[1] * r[0])
        ud = u[0] * direction[0] + u[1] * direction[1] + u[2] * direction[2]
        wd = sum((r[i] - a[i] * ar) * direction[i] for i in range(3))
        return math.cos(q) * ud - math.sin(q) * wd

    def closing_rate(self, q: float) -> float:
        """n . dP/dq [m/rad]: how fast the pad closes per unit knuckle angle."""
        return self._rate(q, self.normal)

    def rise_rate(self, q: float) -> float:
        """dP/dq . H_z [m/rad]: how fast the pad moves along the approach per unit angle."""
        return self._rate(q, (0.0, 0.0, 1.0))

    def half_opening(self, q: float) -> float:
        """The pad face's distance [m] from the H_z axis, measured along -n."""
        return float(-np.asarray(self.normal) @ self.pad_at(q))


@dataclass(frozen=True)
class RobotiqHand(ParallelJawHand):
    """The 2F-85 (module docstring): a parallel jaw whose pads are driven by one joint through
    two four-bar linkages.

    Attributes (besides :class:`~drake_grasp.hands.parallel_jaw.ParallelJawHand`'s):
        spec: what the model cannot say (:class:`LinkageSpec`).
        sides: per finger, its :class:`FourBarSide`.
        joint_range: the driving joint's limits [rad].
        effort: the driving joint's torque limit [N m].
        grasp_centre: p_HG at q = 0 [m].
    """

    name: str = "robotiq_2f_85"
    base_body: str = "robotiq_arg2f_base_link"
    spec: LinkageSpec = field(default_factory=LinkageSpec)
    sides: tuple[FourBarSide, ...] = ()
    joint_range: tuple[float, float] = (0.0, 0.8)
    effort: float = 0.0
    grasp_centre: tuple[float, float, float] = (0.0, 0.0, 0.0)

    #: The linkage's links overlap at their pivots: no collisions within the hand.
    self_collisions: ClassVar[bool] = False
    #: The fingers stay parallel, so the parallel jaw's contact search applies.
    position_search: ClassVar[str] = "contacts"

    @classmethod
    def from_model(cls, spec: LinkageSpec | None = None) -> RobotiqHand:
        """Read the linkage, the pads and the limits from the model file (cached per model
        file: a hand is immutable)."""
        spec = spec or LinkageSpec()
        from drake_grasp.model_io.packages import resolve_url

        path = resolve_url(spec.model_url)
        return _hand_cached(cls, spec, str(path), path.stat().st_mtime)

    @classmethod
    def _from_facts(cls, spec: LinkageSpec, path: str) -> RobotiqHand:
        sides, joint_range, effort = _read_linkage(spec, path)
        hand = cls(
            model_url=spec.model_url,
            finger_joints=tuple(joint for joint, _, _ in spec.sides),
            finger_bodies=tuple(finger for _, _, finger in spec.sides),
            finger_length=0.0,
            finger_travel=0.0,
            max_force=0.0,
            opening_axes=tuple(tuple(-v for v in s.normal) for s in sides),
            finger_labels=spec.finger_labels,
            name=spec.name,
            base_body=spec.base_body,
            spec=spec,
            sides=sides,
            joint_range=joint_range,
            effort=effort,
        )
        rate = max(hand.closing_rate(q) for q in np.linspace(*joint_range, 801))
        open_half = hand.half_opening(joint_range[0])
        centre = tuple(float(v) for v in hand.grasp_centre_at(open_half))
        return replace(
            hand,
            finger_travel=open_half,
            max_force=effort / rate,
            grasp_centre=centre,
            finger_length=centre[2],
        )

    # -- the linkage's kinematics -------------------------------------------------------------
    def half_opening(self, q: float) -> float:
        """h(q) [m]: the mean of the pads' distances from the H_z axis."""
        return float(np.mean([s.half_opening(q) for s in self.sides]))

    def closing_rate(self, q: float) -> float:
        """sum_s dh_s/dq [m/rad]: both pads' closing speed per unit driving angle."""
        return float(sum(s.closing_rate(q) for s in self.sides))

    def normal_force(self, torque: float, q: float, loads=(0.0, 0.0)) -> float:
        """The pads' mean normal force [N] under a driving torque with the object pulling
        pad s along +H_z by ``loads[s]`` [N] (e.g. its weight carried by friction): virtual
        work, tau + sum_s t_s dz_s/dq = f_n sum_s dh_s/dq. A load along the approach changes
        the squeeze: the linkage is not a parallel slide."""
        work = float(torque) + sum(t * s.rise_rate(q) for t, s in zip(loads, self.sides))
        return work / self.closing_rate(q)

    def angle_for_half_opening(self, half: float) -> float:
        """The driving angle q [rad] at which the pads are ``half`` [m] from the axis
        (h decreases monotonically over the stroke: bisection); GraspInputError outside the
        stroke."""
        low, high = self.joint_range
        h_open, h_closed = self.half_opening(low), self.half_opening(high)
        if not h_closed - 1e-12 <= half <= h_open + 1e-12:
            raise GraspInputError(
                f"a half opening of {half:.4f} m is outside the {self.name}'s stroke "
                f"[{h_closed:.4f}, {h_open:.4f}] m"
            )
        for _ in range(60):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if self.half_opening(mid) > half else (low, mid)
        return 0.5 * (low + high)

    def grasp_centre_at(self, half: float) -> np.ndarray:
        """p_H of the midpoint of the pad-face centres when the pads are ``half`` apart [m]."""
        q = self.angle_for_half_opening(half)
        return np.mean([s.pad_at(q) for s in self.sides], axis=0)

    def squeeze_torque(self, force: float, q: float) -> float:
        """The driving torque [N m] that presses each pad with ``force`` [N] at angle ``q``:
        tau = f sum_s dh_s/dq (virtual work: tau dq = sum_s f dh_s)."""
        return float(force) * self.closing_rate(q)

    def pad_force(self, torque: float, q: float) -> float:
        """The squeeze per pad [N] a driving torque [N m] gives at angle ``q``."""
        return float(torque) / self.closing_rate(q)

    def joint_positions(self, q: float) -> dict[str, float]:
        """Every linkage joint's angle [rad] at driving angle ``q``."""
        return {joint: m * float(q) for joint, m in self.spec.joint_multipliers}

    # -- the Hand interface ---------------------------------------------------------------------
    @property
    def p_PF(self) -> tuple[float, float, float]:
        """G's origin in H [m] (the pads' centre, fully open)."""
        return tuple(float(v) for v in self.grasp_centre)

    @property
    def standin_squeeze_range(self) -> tuple[float, float]:
        """Robotiq's published grip force range [N]."""
        return self.spec.grip_force_range

    @property
    def pose_conventions(self) -> dict:
        """GraspGen's 2F-85 base link (module docstring)."""
        return {"graspgen": offset_along_approach(self.X_HG, GRASPGEN_DEPTH)}

    def top_down_rotation(self) -> np.ndarray:
        """R_WH = R_y(180 deg): the fingers point down, the right finger towards +W_y."""
        return np.diag([-1.0, 1.0, -1.0])

    def approach_direction_H(self) -> np.ndarray:
        return np.array([0.0, 0.0, 1.0])

    def contact_body_groups(self) -> tuple[tuple[str, ...], ...]:
        """Per finger, its inner finger (the pad) and the side's other links."""
        return self.spec.side_bodies

    def add_driver(self, parts):
        """One torque on the driving joint (:mod:`~drake_grasp.sim.linkage_driver`)."""
        from drake_grasp.sim.linkage_driver import add_linkage_driver

        return add_linkage_driver(parts, self)

    def closing(self, trial, grasp_object, X_WO):
        """Open, approach, squeeze (:mod:`~drake_grasp.sim.linkage_closing`)."""
        from drake_grasp.sim.linkage_closing import LinkageClosing

        return LinkageClosing(self, trial, grasp_object, X_WO)

    def check_trial(self, trial) -> None:
        """A squeeze only: no regrasp or force controller (both command each finger on its
        own, the linkage has one joint)."""
        super().check_trial(trial)
        if trial.use_residual_controller or trial.use_force_controller:
            raise GraspInputError(
                f"the {self.name}'s two pads are driven by one joint: "
                "use_residual_controller and use_force_controller need independent fingers"
            )


@lru_cache(maxsize=8)
def _hand_cached(cls, spec: LinkageSpec, path: str, mtime: float):
    del mtime  # part of the cache key only: an edited model is read again
    return cls._from_facts(spec, path)


def _read_linkage(spec: LinkageSpec, path: str):
    """(sides, joint range, effort) of ``spec``'s model (the file ``path``): build the hand
    alone in a plant at q = 0 and read each side's pivots, axis and pad; check that each side's
    ball constraint closes a parallelogram (else the pads would turn)."""
    from pydrake.geometry import SceneGraph, Sphere
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from drake_grasp.model_io.packages import configure_parser

    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (instance,) = configure_parser(Parser(plant)).AddModels(path)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    inspector = scene_graph.model_inspector()
    H = plant.GetBodyByName(spec.base_body, instance).body_frame()
    balls = _ball_constraints(path)

    def in_H(frame, p=(0.0, 0.0, 0.0)) -> np.ndarray:
        return plant.CalcRelativeTransform(context, H, frame) @ np.asarray(p, dtype=float)

    raw = []
    for joint_name, knuckle, finger in spec.sides:
        joint = plant.GetJointByName(joint_name, instance)
        X_HJ = plant.CalcRelativeTransform(context, H, joint.frame_on_parent())
        pivot, axis = X_HJ.translation(), X_HJ.rotation() @ joint.revolute_axis()
        finger_frame = plant.GetBodyByName(finger, instance).body_frame()
        centres, radii = [], []
        for gid in plant.GetCollisionGeometriesForBody(finger_frame.body()):
            shape = inspector.GetShape(gid)
            if inspector.GetName(gid).split("::")[-1].startswith(spec.pad_prefix):
                if not isinstance(shape, Sphere):
                    raise GraspInputError(f"{path}: pad geometry of {finger} must be spheres")
                centres.append(in_H(finger_frame, inspector.GetPoseInFrame(gid).translation()))
                radii.append(shape.radius())
        if not centres:
            raise GraspInputError(f"{path}: {finger} has no pad spheres ({spec.pad_prefix}*)")
        key = (knuckle, finger)
        if key not in balls:
            raise GraspInputError(f"{path}: no ball constraint between {knuckle} and {finger}")
        p_K, p_F = balls[key]
        knuckle_frame = plant.GetBodyByName(knuckle, instance).body_frame()
        D_K, D_F = in_H(knuckle_frame, p_K), in_H(finger_frame, p_F)
        B = in_H(knuckle_frame)
        C = in_H(finger_frame)
        if np.linalg.norm(D_K - D_F) > 1e-6 or np.linalg.norm((D_K - B) - (C - pivot)) > 1e-6:
            raise GraspInputError(
                f"{path}: the {finger} loop is not a closed parallelogram at q = 0 "
                f"(D from {knuckle} {D_K.round(5).tolist()}, from {finger} "
                f"{D_F.round(5).tolist()}, C - A {(C - pivot).round(5).tolist()})"
            )
        raw.append((pivot, C - pivot, axis, np.mean(centres, axis=0), float(np.mean(radii))))
    sides = []
    for k, (pivot, crank, axis, centre, radius) in enumerate(raw):
        other = raw[1 - k][3]
        normal = np.zeros(3)
        normal[1] = math.copysign(1.0, other[1] - centre[1])  # the closing axis is H_y
        sides.append(
            FourBarSide(
                *(tuple(float(v) for v in x) for x in (pivot, crank, axis)),
                pad=tuple(float(v) for v in centre + radius * normal),
                normal=tuple(float(v) for v in normal),
            )
        )
    joint = plant.GetJointByName(spec.driving_joint, instance)
    actuators = [
        plant.get_joint_actuator(i)
        for i in plant.GetJointActuatorIndices(instance)
        if plant.get_joint_actuator(i).joint().name() == spec.driving_joint
    ]
    if len(actuators) != 1 or plant.num_actuators() != 1:
        raise GraspInputError(f"{path}: expected one actuator, on {spec.driving_joint}")
    joint_range = (float(joint.position_lower_limits()[0]), float(joint.position_upper_limits()[0]))
    return tuple(sides), joint_range, float(actuators[0].effort_limit())


def _ball_constraints(path: str) -> dict:
    """(body_A, body_B) -> (p_AP, p_BQ) of the SDF's ``drake:ball_constraint`` elements
    (pydrake 1.51 does not expose the plant's constraint specs)."""
    text = Path(path).read_text(encoding="utf-8").replace("drake:", "drake_")
    found = {}
    for ball in ET.fromstring(text).iter("drake_ball_constraint"):
        a = ball.findtext("drake_ball_constraint_body_A", "").strip()
        b = ball.findtext("drake_ball_constraint_body_B", "").strip()
        p = [float(v) for v in ball.findtext("drake_ball_constraint_p_AP", "").split()]
        q = [float(v) for v in ball.findtext("drake_ball_constraint_p_BQ", "").split()]
        found[(a, b)] = (p, q)
    return found


__all__ = ["GRASPGEN_DEPTH", "MODEL_URL", "FourBarSide", "LinkageSpec", "RobotiqHand"]
