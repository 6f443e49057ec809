"""The observation and action of a grasping policy: one definition shared by the environment
(:class:`drake_grasp.learning.env.GraspEnv`), the trainer and the pipeline's policy source
(:func:`drake_grasp.initial.policy.policy_initial_poses`).

Observation (float32, shape ``(OBSERVATION_SIZE,)`` = (8,)), what a camera and the object's
catalogue entry give a policy, nothing computed from the grasp optimiser:

====  ==========================  =====================================================
 i    name                        meaning
====  ==========================  =====================================================
 0    ``object_x``                the object's position on the table, W x [m], in [-0.1, 0.1]
 1    ``object_y``                W y [m], in [-0.1, 0.1]
 2    ``object_cos_yaw``          cos of the object's yaw on the table
 3    ``object_sin_yaw``          sin of the object's yaw on the table
 4    ``extent_x``                half extent [m] along the grasp frame's x (along the face)
 5    ``extent_y``                half extent [m] along the closing axis
 6    ``extent_z``                half extent [m] along the vertical
 7    ``mass``                    the object's mass [kg] (its catalogue value)
====  ==========================  =====================================================

The half extents are measured from the centre of mass along the axes of the object's default
grasp frame G (x along the face, y the closing axis, z up; :func:`object_features`), the mean of
the distances to the surface in the + and - directions.

Action (float32, shape ``(ACTION_SIZE,)`` = (4,), every entry in [-1, 1]), the gripper pose
relative to the object in G and the squeeze, scaled to the hand's limits (:func:`action_to_pose`):

====  ==========  ==============================================================
 i    name        meaning
====  ==========  ==============================================================
 0    ``dx``      offset along the face: ``a0 * MAX_OFFSET_FRACTION * extent_x``
 1    ``dz``      height offset: ``a1 * MAX_OFFSET_FRACTION * extent_z``
 2    ``yaw``     palm yaw relative to the centred grasp: ``a2 * MAX_YAW`` [rad]
 3    ``squeeze`` per finger: ``(a3 + 1) / 2 * hand.max_force`` [N]
====  ==========  ==============================================================

The ranges cover the stand-in's (offsets up to 40 % of the half extent, yaw up to 12 degrees,
squeeze 75-160 N) so a policy can do everything the stand-in does.
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.geometry.rays import exit_distance
from drake_grasp.geometry.transforms import rotation_z

OBSERVATION_NAMES = (
    "object_x",
    "object_y",
    "object_cos_yaw",
    "object_sin_yaw",
    "extent_x",
    "extent_y",
    "extent_z",
    "mass",
)
ACTION_NAMES = ("dx", "dz", "yaw", "squeeze")
OBSERVATION_SIZE = len(OBSERVATION_NAMES)
ACTION_SIZE = len(ACTION_NAMES)

#: Bounds of the observation space (also the normalisation of the policies' inputs).
OBSERVATION_LOW = np.array([-0.1, -0.1, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32)
OBSERVATION_HIGH = np.array([0.1, 0.1, 1.0, 1.0, 0.1, 0.1, 0.1, 10.0], dtype=np.float32)
#: Where the object may stand on the table (uniform in x, y and yaw), [m].
TABLE_HALF_WIDTH = 0.1

MAX_OFFSET_FRACTION = 0.5
MAX_YAW = math.radians(15.0)


def grasp_frame_axes(grasp_object) -> np.ndarray:
    """The axes of the object's default grasp frame G expressed in O (rows x, y, z): x along
    the face, y the closing axis R_OW R_z(yaw_O + grasp_yaw) e_y, z the world vertical."""
    R = grasp_object.rest_rotation
    yaw = grasp_object.grasp_yaw  # at rest the object's heading is 0
    return (R.T @ rotation_z(yaw)).T


def object_features(grasp_object) -> np.ndarray:
    """[extent_x, extent_y, extent_z, mass] of ``grasp_object`` (a
    :class:`~drake_grasp.objects.description.GraspObject`): the mean distance from the centre of
    mass to the surface along -+ each axis of the grasp frame G [m], and the mass [kg]."""
    com = np.asarray(grasp_object.center_of_mass, dtype=float)
    extents = [
        0.5
        * (
            exit_distance(grasp_object.shape, com, axis)
            + exit_distance(grasp_object.shape, com, -np.asarray(axis))
        )
        for axis in grasp_frame_axes(grasp_object)
    ]
    return np.array([*extents, grasp_object.mass], dtype=float)


def make_observation(features, table_pose) -> np.ndarray:
    """The observation of an object with ``features`` (:func:`object_features`) standing at
    ``table_pose`` = (x, y, yaw) on the table."""
    x, y, yaw = (float(v) for v in table_pose)
    return np.array(
        [x, y, math.cos(yaw), math.sin(yaw), *np.asarray(features, dtype=float)],
        dtype=np.float32,
    )


def draw_table_pose(rng: np.random.Generator) -> np.ndarray:
    """Where the object stands: x, y uniform in +-TABLE_HALF_WIDTH, yaw uniform in [-pi, pi)."""
    x, y = rng.uniform(-TABLE_HALF_WIDTH, TABLE_HALF_WIDTH, size=2)
    return np.array([x, y, rng.uniform(-math.pi, math.pi)])


#: Standard deviations of the perception error (dx [m], dz [m], yaw [rad]) in G: the gripper
#: goes where the policy asked relative to the object as SEEN; the object is really elsewhere.
PERCEPTION_ERROR = (0.002, 0.001, math.radians(0.5))


def draw_perception_error(rng: np.random.Generator, std=PERCEPTION_ERROR) -> np.ndarray:
    """The pose error ``[dx, 0, dz, yaw]`` in G between the seen and the true object, normal
    with standard deviations ``std`` (dx, dz, yaw)."""
    dx, dz, yaw = rng.normal(0.0, 1.0, size=3) * np.asarray(std, dtype=float)
    return np.array([dx, 0.0, dz, yaw])


def action_to_pose(action, features, max_force: float) -> tuple[np.ndarray, float]:
    """(``[dx, 0, dz, yaw]`` in G, squeeze [N]) of an action (clipped to [-1, 1])."""
    a = np.clip(np.asarray(action, dtype=float).reshape(ACTION_SIZE), -1.0, 1.0)
    extent_x, _, extent_z = (float(v) for v in np.asarray(features)[:3])
    pose = np.array(
        [
            a[0] * MAX_OFFSET_FRACTION * extent_x,
            0.0,
            a[1] * MAX_OFFSET_FRACTION * extent_z,
            a[2] * MAX_YAW,
        ]
    )
    return pose, float(0.5 * (a[3] + 1.0) * float(max_force))


def pose_in_object_frame(pose_G, grasp_object) -> list[float]:
    """``[x, y, z, yaw]`` of a G pose in the object frame at rest (the convention of
    :class:`drake_grasp.sim.trial.GraspTrial`'s ``initial_gripper_pose``)."""
    offset_O = grasp_frame_axes(grasp_object).T @ np.asarray(pose_G[:3], dtype=float)
    return [*(float(v) for v in offset_O), float(pose_G[3])]
