"""Rotations from roll-pitch-yaw and about the vertical, in numpy (the math layers do not
import pydrake.math)."""

from __future__ import annotations

import math

import numpy as np


def rotation_z(yaw: float) -> np.ndarray:
    """R_z(yaw), 3 x 3: the rotation by ``yaw`` about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def closing_axis(yaw: float) -> np.ndarray:
    """R_z(yaw) e_y: the closing axis (a frame's y axis) of a grasp yawed by ``yaw`` about
    the vertical."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([-s, c, 0.0])


def heading(R_WO, R_WO_rest) -> float:
    """The object's heading: the angle about W's z of the rotation from its rest orientation
    ``R_WO_rest`` to ``R_WO`` (exact when the object sits in its rest orientation turned about
    the vertical; 0 at rest). Robust where a roll-pitch-yaw split is not (a rest pose with
    its x axis vertical has pitch -90 degrees, where yaw and roll trade off)."""
    M = np.asarray(R_WO, dtype=float) @ np.asarray(R_WO_rest, dtype=float).T
    return float(np.arctan2(M[1, 0], M[0, 0]))


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = R_z(yaw) R_y(pitch) R_x(roll), Drake's RollPitchYaw convention."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    rz = rotation_z(yaw)
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx
