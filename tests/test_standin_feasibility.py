"""The stand-in proposes only grasps the hand can make (issue 24 item 6): on two meshes made
here (benchmarks/new_user_meshes.py: an L-bracket, a bottle) every stand-in grasp of the
parallel jaw has its centre in the object, the object within the opening less the margin and
the open pads clear of the object and the table, checked here by an independent formulation
(the shapes' own signed distances, a union of boxes and a revolved profile, and the pads'
numbers from models/README_parallel_jaw_gripper.md);
no simulation (the full runs are the benchmark's, benchmarks/end_to_end/unseen_meshes.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from new_user_meshes import BOTTLE_PROFILE, write

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.initial.feasibility import (
    STANDIN_OPENING_MARGIN,
    sampled_pose_in_object_frame,
    standin_pose_feasibility,
)
from drake_grasp.initial.standin import sample_initial_poses
from drake_grasp.pipeline.config import PipelineConfig
from drake_grasp.pipeline.run import _half_extent, build_jobs

#: The meshes as the solids they tessellate (benchmarks/new_user_meshes.py), in the file's
#: frame: the bracket's foot and upright as boxes (lo, hi); the bottle's wall profile (r, z) is
#: the module's BOTTLE_PROFILE (its signed distance is computed here, independently).
BRACKET_BOXES = (
    ((-0.035, -0.02, 0.0), (0.035, 0.02, 0.02)),
    ((-0.035, -0.02, 0.02), (-0.015, 0.02, 0.07)),
)


def _box_sdf(points, lo, hi):
    centre, half = 0.5 * (np.add(lo, hi)), 0.5 * (np.subtract(hi, lo))
    q = np.abs(points - centre) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(q.max(axis=1), 0.0)


def _polygon_sdf(points2, polygon):
    """Signed distance (negative inside) of 2-D points to a closed polygon."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    best = np.full(len(points2), np.inf)
    inside = np.zeros(len(points2), dtype=bool)
    for p0, p1 in zip(a, b):
        e = p1 - p0
        t = np.clip(((points2 - p0) @ e) / (e @ e), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points2 - (p0 + t[:, None] * e), axis=1))
        crosses = (p0[1] > points2[:, 1]) != (p1[1] > points2[:, 1])
        x = p0[0] + (points2[:, 1] - p0[1]) * e[0] / np.where(e[1] == 0.0, 1.0, e[1])
        inside ^= crosses & (points2[:, 0] < x)
    return np.where(inside, -best, best)


def signed_distance(name, points):
    """The solid's signed distance (negative inside) at ``points`` (k, 3) in the file frame."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if name == "bracket":
        return np.min([_box_sdf(p, lo, hi) for lo, hi in BRACKET_BOXES], axis=0)
    rz = np.stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]], axis=1)
    mirrored = np.concatenate([BOTTLE_PROFILE, (BOTTLE_PROFILE[::-1] * [-1.0, 1.0])[1:-1]])
    return _polygon_sdf(rz, mirrored)


#: The parallel jaw's pads (models/README_parallel_jaw_gripper.md): 2 x 2 spheres of radius
#: 2 mm, 16 mm apart, their centres 2 mm behind the pad face; fingers travel 0-4 cm.
PAD_RADIUS, PAD_HALF_SPACING, TRAVEL = 0.002, 0.008, 0.04


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    return write(tmp_path_factory.mktemp("meshes"))


def _config(path, grasps=3):
    run = {"grasps": grasps, "seed": 0, "object": str(path), "mass": 0.2, "out": None}
    return PipelineConfig.from_mapping({"run": run, "source": {"policy": "standin"}})


def test_the_jaw_reports_its_open_pads_from_its_model():
    centres, radii = load_hand("parallel_jaw").open_hand_spheres(0.03)
    np.testing.assert_allclose(radii, PAD_RADIUS)
    expected = sorted(
        (sx * PAD_HALF_SPACING, side * (0.03 + PAD_RADIUS), sz * PAD_HALF_SPACING)
        for side in (1, -1)
        for sx in (1, -1)
        for sz in (1, -1)
    )
    np.testing.assert_allclose(sorted(map(tuple, centres)), expected, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bracket", "bottle"])
def test_every_standin_grasp_is_one_the_jaw_can_make(meshes, name):
    config = _config(meshes[name])
    obj = config.grasp_object()
    mesh = trimesh.load(meshes[name])
    # the loaded shape in O is the file's mesh moved by its centre of mass
    offset = np.asarray(obj.shape.vertices).min(axis=0) - mesh.vertices.min(axis=0)
    R_WO = np.asarray(obj.rest_rotation)
    up_O = R_WO.T @ np.array([0.0, 0.0, 1.0])
    table = float(((mesh.vertices + offset) @ up_O).min())
    jobs = build_jobs(config)
    assert len(jobs) == 3
    for job in jobs:
        c = np.asarray(job.pose.pose[:3])
        yaw = obj.grasp_yaw + float(job.pose.pose[3])
        assert signed_distance(name, c - offset)[0] < 0.0
        closing = np.array([-math.sin(yaw), math.cos(yaw), 0.0]) @ R_WO  # P_y in O
        # the extent along the closing line, marched in 0.1 mm steps from the centre
        steps = np.arange(1, 800) * 1e-4
        half = 0.0
        for sign in (1.0, -1.0):
            line = c + sign * steps[:, None] * closing - offset
            inside = signed_distance(name, line) < 0.0
            half = max(half, float(steps[np.flatnonzero(inside)].max()))
        assert half <= TRAVEL - STANDIN_OPENING_MARGIN + 2e-4
        opening = min(half + 0.01, TRAVEL)
        across = np.array([math.cos(yaw), math.sin(yaw), 0.0]) @ R_WO  # P_x in O
        pads = [
            c
            + side * (opening + PAD_RADIUS) * closing
            + sx * PAD_HALF_SPACING * across
            + sz * PAD_HALF_SPACING * up_O
            for side in (1, -1)
            for sx in (1, -1)
            for sz in (1, -1)
        ]
        distance = signed_distance(name, np.array(pads) - offset)
        assert np.all(distance >= PAD_RADIUS - 2e-4)  # outside by at least the radius
        assert min(float(p @ up_O) for p in pads) - PAD_RADIUS >= table - 1e-9


@pytest.mark.slow
def test_the_bracket_needs_redraws_the_bottle_keeps_the_standins_grasps(meshes):
    hand = load_hand("parallel_jaw")
    reasons = {}
    for name in ("bracket", "bottle"):
        config = _config(meshes[name])
        obj = config.grasp_object()
        first = [
            sampled_pose_in_object_frame(p, obj.rest_rotation, obj.grasp_yaw)
            for p in sample_initial_poses(3, 0, half_extent=_half_extent(obj), max_yaw_deg=12.0)
        ]
        reasons[name] = [standin_pose_feasibility(obj, hand, p) for p in first]
        jobs = build_jobs(config)
        for pose, job, why in zip(first, jobs, reasons[name]):
            if why is None:  # a feasible draw is the stand-in's own grasp, unchanged
                np.testing.assert_array_equal(job.pose.pose, pose.pose)
            assert job.pose.squeeze_force == pose.squeeze_force
        again = build_jobs(config)  # seeded: the same grasps every time
        for a, b in zip(jobs, again):
            np.testing.assert_array_equal(a.pose.pose, b.pose.pose)
    # the bracket's centre of mass lies in the air of its inner corner, its 7 cm legs wider
    # than the opening: the stand-in's first draws miss; the bottle fits as drawn
    assert all(why is not None for why in reasons["bracket"])
    assert any("outside the object" in why for why in reasons["bracket"])
    assert any("opening" in why for why in reasons["bracket"])
    assert reasons["bottle"] == [None, None, None]


@pytest.mark.slow
def test_an_object_wider_than_the_opening_every_way_is_refused(tmp_path):
    path = tmp_path / "crate.obj"
    trimesh.creation.box([0.12, 0.12, 0.12]).export(path)
    with pytest.raises(GraspInputError, match="no stand-in grasp of the parallel_jaw fits"):
        build_jobs(_config(path, grasps=1))
