"""The free palm: a six-joint carriage that drives any hand's base in SE(3).

Every hand model is a hand only (its base body is free in its file); the scene attaches the
base to the world through this carriage, so every hand gets the same pose controller:

    world ─palm_x─▶ ─palm_y─▶ ─palm_z─▶ P ─palm_yaw─▶ ─palm_pitch─▶ ─palm_roll─▶ C ═ H

Three prismatic joints along W_x, W_y, W_z carry the hand origin's position p_WH; three revolute
joints about W_z, then the turned y, then the turned x (yaw, pitch, roll: R = R_z R_y R_x) turn
the hand about the pivot P; the last joint's child frame C is a frame on the hand base H whose
pose X_HC is a *parameter* of the plant context (:func:`set_hand_orientation`). A trial sets
R_HC = R_WH0^T for its grasp orientation R_WH0, so the carriage's joints are all zero at the grasp
and stay near zero while it approaches, lifts and shakes: the yaw-pitch-roll chart is far from
its singularity (pitch = +-90 degrees) whatever the grasp's orientation, and one built scene
serves every orientation (the scene is reused, only the parameter changes). A top-down grasp is
the special case R_WH0 = the hand's top-down rotation, the yaw joint carrying the yaw.

The pivot P is the point p_HP of the hand (a parameter too, :func:`set_rotation_pivot`; the
hand origin, p_HP = 0, unless set): P sits on the z stage at R_WH0 p_HP and C at p_HP on H, so
at zero angles p_WH is still the stages' position and a pivot can be moved while the angles
are zero without moving the hand. Why the pivot matters: Drake's discrete plant moves a free
object held in the hand along the tangent of its arc each step (q += h v) while the joints
turn the hand exactly, so an object at r from the revolute joints' axes ends each step
r (w h)^2 / 2 further out than the hand that holds it, whatever the commanded motion
(docs/simulation.md, "Shake motion: where it comes from"): the shake's rotation legs put the
pivot at the object's centre of mass.

The joints are actuated with PD gains that SAP integrates implicitly (GUIDE §4): stiff, and no
smaller time step. Gains: 40,000 N/m and 1,200 N s/m per translation, 2,000 N m/rad and 40 N m s
per rotation, effort limits 2,000 N and 200 N m (the parallel jaw's palm gains; their stiffness
under load is measured in benchmarks/RESULTS.md "free palm"). The carriage bodies weigh 0.2 kg
(translation stages) and 0.01 kg (the two intermediate rotation links); the hand instance's
gravity is off (the hand stands for a gravity-compensated arm).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)

#: The carriage's joints, in the order of the palm coordinates q_palm.
PALM_JOINTS = ("palm_x", "palm_y", "palm_z", "palm_yaw", "palm_pitch", "palm_roll")
_AXES = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (0, 1, 0), (1, 0, 0))
#: PD gains (p, d) per joint: translations [N/m, N s/m], rotations [N m/rad, N m s/rad],
#: and the actuators' effort limits [N, N m].
TRANSLATION_GAINS = (40000.0, 1200.0)
ROTATION_GAINS = (2000.0, 40.0)
EFFORT_LIMITS = (2000.0, 200.0)
_STAGE_MASS, _LINK_MASS = 0.2, 0.01
#: Joint limits [m] of the translation stages (the workspace around the world origin).
_TRAVEL = 2.0
HAND_MOUNT = "hand_mount"
#: The frame on the z stage the rotation joints turn about (:func:`set_rotation_pivot`).
PALM_PIVOT = "palm_pivot"


def add_palm_carriage(plant, instance, base_body, R_WH0=None) -> FixedOffsetFrame:
    """Add the carriage (module docstring) to ``plant`` in model ``instance``, ending on
    ``base_body`` (the hand's base H); return the frame C on H (pose X_HC a parameter, by
    default R_HC = ``R_WH0``^T: the hand's top-down orientation at zero carriage angles)."""
    links = [
        plant.AddRigidBody(
            f"{name}_stage",
            instance,
            SpatialInertia.SolidSphereWithMass(_STAGE_MASS if k < 3 else _LINK_MASS, 0.01),
        )
        for k, name in enumerate(PALM_JOINTS[:-1])
    ]
    R_HC = RotationMatrix() if R_WH0 is None else RotationMatrix(np.asarray(R_WH0, float)).inverse()
    X_HC = RigidTransform(R_HC, np.zeros(3))
    mount = plant.AddFrame(FixedOffsetFrame(HAND_MOUNT, base_body.body_frame(), X_HC))
    pivot = plant.AddFrame(FixedOffsetFrame(PALM_PIVOT, links[2].body_frame(), RigidTransform()))
    frames = [plant.world_frame()] + [link.body_frame() for link in links] + [mount]
    parents = [*frames[:3], pivot, *frames[4:-1]]
    for k, name in enumerate(PALM_JOINTS):
        if k < 3:
            joint = PrismaticJoint(
                name, parents[k], frames[k + 1], _AXES[k], -_TRAVEL, _TRAVEL, damping=0.0
            )
            gains, limit = TRANSLATION_GAINS, EFFORT_LIMITS[0]
        else:
            joint = RevoluteJoint(name, parents[k], frames[k + 1], _AXES[k], damping=0.0)
            gains, limit = ROTATION_GAINS, EFFORT_LIMITS[1]
        joint = plant.AddJoint(joint)
        actuator = plant.AddJointActuator(name, joint, effort_limit=limit)
        actuator.set_controller_gains(PdControllerGains(p=gains[0], d=gains[1]))
    return mount


def carriage_rotation(q_palm) -> np.ndarray:
    """R_z(yaw) R_y(pitch) R_x(roll) of the carriage's rotation joints (q_palm[3:6])."""
    from pydrake.math import RollPitchYaw

    yaw, pitch, roll = (float(v) for v in np.asarray(q_palm, dtype=float)[3:6])
    return RollPitchYaw(roll, pitch, yaw).ToRotationMatrix().matrix()


def set_hand_orientation(plant, plant_context, R_WH0, p_HP=None) -> None:
    """Make the carriage's zero rotation put the hand at orientation ``R_WH0`` (3 x 3), its
    rotation joints turning about the point ``p_HP`` [m] of the hand (None: its origin)."""
    R = RotationMatrix(np.asarray(R_WH0, dtype=float))
    p = np.zeros(3) if p_HP is None else np.asarray(p_HP, dtype=float)
    mount = plant.GetFrameByName(HAND_MOUNT)
    mount.SetPoseInParentFrame(plant_context, RigidTransform(R.inverse(), p))
    pivot = plant.GetFrameByName(PALM_PIVOT)
    pivot.SetPoseInParentFrame(plant_context, RigidTransform(R @ p))


def grasp_orientation(plant, plant_context) -> tuple[np.ndarray, np.ndarray]:
    """(R_WH0, p_HP): the orientation the carriage's zero rotation gives the hand and the
    rotation joints' pivot in H, as :func:`set_hand_orientation` set them."""
    X_HC = plant.GetFrameByName(HAND_MOUNT).GetPoseInParentFrame(plant_context)
    return X_HC.rotation().inverse().matrix(), np.asarray(X_HC.translation())


def set_rotation_pivot(plant, plant_context, p_HP) -> None:
    """Make the rotation joints turn the hand about its point ``p_HP`` [m] (the orientation
    kept). Done while the rotation angles are zero it leaves the hand where it is."""
    R_WH0, _ = grasp_orientation(plant, plant_context)
    set_hand_orientation(plant, plant_context, R_WH0, p_HP)


def hand_pose_in_world(R_WH0, q_palm, p_HP=None) -> RigidTransform:
    """X_WH of the hand for carriage coordinates ``q_palm``, grasp orientation ``R_WH0`` and
    rotation pivot ``p_HP`` (None: the hand origin): R = R(q) R_WH0 and
    p_WH = q[:3] + (R_WH0 - R) p_HP."""
    q = np.asarray(q_palm, dtype=float)
    R0 = np.asarray(R_WH0, dtype=float)
    R = carriage_rotation(q) @ R0
    p = np.zeros(3) if p_HP is None else np.asarray(p_HP, dtype=float)
    return RigidTransform(RotationMatrix(R), q[:3] + (R0 - R) @ p)


__all__ = [
    "HAND_MOUNT",
    "PALM_JOINTS",
    "PALM_PIVOT",
    "ROTATION_GAINS",
    "TRANSLATION_GAINS",
    "add_palm_carriage",
    "carriage_rotation",
    "grasp_orientation",
    "hand_pose_in_world",
    "set_hand_orientation",
    "set_rotation_pivot",
]
