"""Rest poses: how an object from a file stands on the table top, for the hand that grasps it.

The registered objects carry their own rest pose (:mod:`drake_grasp.objects.registry`). A
file's object rests on a face of its bounding box (:func:`standing_rest_pose`): the side across
the closing axis must fit the hand's opening (:func:`hand_opening`: its fingers' travel less
5 mm of clearance per finger), a pose whose centre of mass lies outside its support (the
object would tip over by itself) only when no other fits, then the lowest pose that stands at
least 4 cm tall (two pad heights) is taken; :func:`rest_poses` gives that pose and the stable
one (the centre of mass inside the support polygon, for a hand whose grasp pushes the object
sideways). The hand is an argument: nothing here knows which hand is the default.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import GraspInputError

#: Clearance per finger [m] between an open finger and the object's side across the closing.
OPENING_CLEARANCE = 0.005

#: Pads 20 mm square: an object standing lower than twice that is grasped near the table.
_MIN_HEIGHT = 0.04
#: A rest pose is stable when the centre of mass lies this far inside the support polygon
#: (the points within :data:`_SUPPORT_TOLERANCE` of the table): a cylinder lying on its side
#: touches along a line (margin 0) and rolls under the first unbalanced touch.
_MIN_SUPPORT_MARGIN = 0.005
_SUPPORT_TOLERANCE = 1e-4


def support_margin(points_W: np.ndarray, com_W: np.ndarray) -> float:
    """How far [m] the centre of mass ``com_W`` lies inside the support polygon of an object
    bounded by ``points_W`` resting on its lowest points: positive inside, 0 on a support line
    (a cylinder lying on its side), negative outside (minus the distance to the support: the
    object tips over by itself, as a bowl lying on its rim does)."""
    from scipy.spatial import ConvexHull, QhullError

    low = points_W[points_W[:, 2] <= points_W[:, 2].min() + _SUPPORT_TOLERANCE][:, :2]
    c = np.asarray(com_W, dtype=float)[:2]
    try:
        hull = ConvexHull(low)
    except (QhullError, ValueError):  # fewer than 3 points or all on a line
        return -_distance_to_segment(low, c)
    # hull.equations: n . x + d <= 0 inside, n unit: the margin is the least -(n . c + d)
    return float(np.min(-(hull.equations[:, :2] @ c + hull.equations[:, 2])))


def _distance_to_segment(points: np.ndarray, c: np.ndarray) -> float:
    """The distance of ``c`` from the segment spanned by collinear 2-D ``points`` (a point
    when they coincide); 0 on it, below :data:`_SUPPORT_TOLERANCE` rounded to 0."""
    start = points[0]
    spread = points - start
    direction = spread[np.argmax(np.linalg.norm(spread, axis=1))]
    length = float(np.linalg.norm(direction))
    if length <= _SUPPORT_TOLERANCE:
        distance = float(np.linalg.norm(c - start))
    else:
        u = direction / length
        s = spread @ u
        along = float(np.clip((c - start) @ u, s.min(), s.max()))
        distance = float(np.linalg.norm(c - (start + along * u)))
    return 0.0 if distance <= _SUPPORT_TOLERANCE else distance


def standing_rest_pose(
    points: np.ndarray, max_width: float, center_of_mass=(0.0, 0.0, 0.0), stable: bool = False
) -> tuple[tuple[float, ...], float]:
    """The rest pose X_WO [x, y, z, roll, pitch, yaw] on the table top (z = 0) and the grasp
    yaw (0: closing along W's y) for an object bounded by ``points`` (in O).

    The object rests on a face of its bounding box: among the three choices of vertical axis,
    those whose thinner horizontal side fits in ``max_width`` (the hand's opening, inf: any);
    of these the ones whose centre of mass lies over the support first (an object whose
    centre of mass lies outside, such as a bowl on its side resting on its rim, tips over
    before a hand arrives), then (with ``stable``) the stable ones (the centre of mass at
    least 5 mm inside the support polygon: a can stands rather than lying on its side), then
    the lowest that stands at least 4 cm (two pad heights) tall, else the lowest. The thinner
    horizontal side lies along W's y, the closing axis. GraspInputError when no side fits."""
    from pydrake.math import RollPitchYaw, RotationMatrix

    extent = np.ptp(points, axis=0)
    com = np.asarray(center_of_mass, dtype=float)
    choices = []
    for up in range(3):
        across, along = sorted((a for a in range(3) if a != up), key=lambda a: extent[a])
        if extent[across] > max_width:
            continue
        R_WO = _rest_rotation(up, across, along)
        margin = support_margin(points @ R_WO.T, R_WO @ com)
        falls = margin < 0.0  # the centre of mass outside the support: it tips by itself
        unstable = bool(stable) and margin < _MIN_SUPPORT_MARGIN
        choices.append((falls, unstable, extent[up] < _MIN_HEIGHT, extent[up], up, R_WO))
    if not choices:
        raise GraspInputError(
            f"the object ({extent[0]:.3f} x {extent[1]:.3f} x {extent[2]:.3f} m) is wider than "
            f"the hand opens ({max_width:.3f} m) on every side"
        )
    R_WO = min(choices, key=lambda c: c[:5])[5]
    z = -float((points @ R_WO.T)[:, 2].min())
    rpy = RollPitchYaw(RotationMatrix(R_WO)).vector()
    return (0.0, 0.0, z, *(float(a) for a in rpy)), 0.0


def _rest_rotation(up: int, across: int, along: int) -> np.ndarray:
    """R_WO with O's ``up`` axis along W's z, ``across`` along W's y, ``along`` along W's x
    (turned to a proper rotation by flipping W's x if needed)."""
    R_OW = np.zeros((3, 3))  # columns: W's x, y, z axes in O
    R_OW[along, 0] = 1.0
    R_OW[across, 1] = 1.0
    R_OW[up, 2] = 1.0
    if np.linalg.det(R_OW) < 0:
        R_OW[:, 0] *= -1.0
    return R_OW.T


def hand_opening(hand) -> float:
    """The widest object side [m] ``hand`` closes across at rest: twice its fingers' travel
    less :data:`OPENING_CLEARANCE` per finger; infinite for None (no hand: no limit) or a hand
    without a finger travel (fingertips placed by inverse kinematics)."""
    if isinstance(hand, str):
        raise GraspInputError(
            f"hand must be a hand description (drake_grasp.hands.load_hand({hand!r})), not a name"
        )
    travel = None if hand is None else getattr(hand, "finger_travel", None)
    if travel is None:
        return float("inf")
    return 2.0 * float(travel) - 2.0 * OPENING_CLEARANCE


def rest_poses(
    points: np.ndarray, center_of_mass, max_width: float
) -> tuple[tuple[float, ...], float, tuple[float, ...]]:
    """The rest pose, its grasp yaw and the stable rest pose of an object bounded by
    ``points`` (in O) for a hand opening ``max_width`` (:func:`hand_opening`), as
    :func:`standing_rest_pose` chooses them."""
    rest_pose, grasp_yaw = standing_rest_pose(points, max_width, center_of_mass)
    stable_pose, _ = standing_rest_pose(points, max_width, center_of_mass, stable=True)
    return rest_pose, grasp_yaw, stable_pose


def mesh_rest_pose(vertices: np.ndarray, max_width: float) -> tuple[tuple[float, ...], float]:
    """A bare mesh's rest pose: as :func:`standing_rest_pose`, or (a mesh no side of which
    fits the hand: it can still be position-optimised) upright in its own frame."""
    try:
        return standing_rest_pose(vertices, max_width)
    except GraspInputError:
        return (0.0, 0.0, -float(vertices[:, 2].min()), 0.0, 0.0, 0.0), 0.0
