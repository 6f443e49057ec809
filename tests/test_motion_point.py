"""The point the graded linear motions follow (GraspTrial.motion_point), and the lever that
names the point FleX's motions follow (benchmarks/studies/flex_motion_frame.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.errors import GraspInputError
from drake_grasp.sim.protocols import relative_motion
from drake_grasp.sim.trial import GraspTrial
from drake_grasp.trials import validated

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "studies"))
from flex_motion_frame import levers


def turn_about(axis, centre, angle) -> RigidTransform:
    """The rigid motion turning by ``angle`` about the line through ``centre`` along ``axis``."""
    R = RotationMatrix(AngleAxis(angle, np.asarray(axis, float) / np.linalg.norm(axis)))
    c = np.asarray(centre, dtype=float)
    return RigidTransform(R, c - R.multiply(c))


def test_a_turn_moves_a_point_by_its_chord():
    # 0.3 rad about the z axis through (0, 0.1, 0): the origin is 0.1 m from the axis and
    # moves 2 (0.1) sin(0.15); the point (0, 0.1, 0.5) lies on the axis and stays.
    start = RigidTransform()
    end = turn_about([0, 0, 1], [0, 0.1, 0], 0.3)
    linear, angular = relative_motion(start, end)
    assert angular == pytest.approx(0.3)
    assert linear == pytest.approx(0.2 * math.sin(0.15))
    assert relative_motion(start, end, [0, 0.1, 0.5])[0] == pytest.approx(0.0, abs=1e-15)
    # 3 m out along x, 3 m from the axis: 30 times the origin's motion.
    assert relative_motion(start, end, [3.0, 0.1, 0.0])[0] == pytest.approx(6 * math.sin(0.15))


@settings(max_examples=40, deadline=None)
@given(
    axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
        lambda a: np.linalg.norm(a) > 0.1
    ),
    centre=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    angle=st.floats(0.01, 1.0),
)
def test_the_lever_is_the_points_distance_from_the_axis(axis, centre, angle):
    motion = turn_about(axis, centre, angle)
    linear, angular = relative_motion(RigidTransform(), motion)
    a = np.asarray(axis) / np.linalg.norm(axis)
    distance = np.linalg.norm(np.cross(a, -np.asarray(centre)))  # of the origin from the axis
    assert levers([linear], [angular], min_angle=0.0)[0] == pytest.approx(distance, abs=1e-9)


def test_levers_skip_motions_that_did_not_turn():
    np.testing.assert_allclose(levers([0.1, 0.2], [0.0, 0.2]), [0.2 / (2 * math.sin(0.1))])


def test_a_motion_point_must_be_three_finite_numbers():
    with pytest.raises(GraspInputError, match="motion_point"):
        validated(GraspTrial(motion_point=[0.0, float("nan"), 0.0]))
    with pytest.raises(GraspInputError, match="motion_point"):
        validated(GraspTrial(motion_point=[0.0, 0.0]))
    assert validated(GraspTrial(motion_point=[0.0, 0.01, 0.0])).motion_point == [0.0, 0.01, 0.0]
