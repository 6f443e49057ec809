"""Tests for drake_grasp.initial.standin: the stand-in sampler, the kinematic closing, loaders."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.initial.standin import (
    POSE_COLUMNS,
    InitialPose,
    closing_contacts,
    kinematic_closing,
    load_contacts,
    load_gripper_poses,
    pose_from_matrix,
    sample_initial_poses,
)

H = 0.025


# ----------------------------------------------------------------------------- sampler


def test_sampler_is_seeded_and_prefix_stable():
    a = sample_initial_poses(8, seed=3)
    b = sample_initial_poses(8, seed=3)
    c = sample_initial_poses(3, seed=3)
    d = sample_initial_poses(8, seed=4)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.pose, y.pose)
        assert x.squeeze_force == y.squeeze_force
    for x, y in zip(a, c):  # growing a batch keeps the grasps already drawn
        np.testing.assert_array_equal(x.pose, y.pose)
    assert not np.allclose(a[0].pose, d[0].pose)
    assert [p.grasp_id for p in a] == list(range(8))


def test_sampler_spread_matches_its_bounds():
    poses = sample_initial_poses(400, seed=0)
    pose = np.array([p.pose for p in poses])
    squeeze = np.array([p.squeeze_force for p in poses])
    assert np.all(np.abs(pose[:, [0, 2]]) <= 0.4 * H)
    assert np.all(pose[:, 1] == 0.0)
    assert np.all(np.abs(pose[:, 3]) <= math.radians(12.0))
    assert squeeze.min() >= 75.0 and squeeze.max() <= 160.0
    # Uniform draws use most of the range (400 samples: the extremes are within 2 %).
    assert np.abs(pose[:, 0]).max() > 0.38 * H
    assert squeeze.min() < 78.0 and squeeze.max() > 157.0
    # The mean of U(-a, a) is 0 with std a/sqrt(3): 400 samples put it within 4 sigma/20.
    assert abs(pose[:, 0].mean()) < 4 * (0.4 * H / math.sqrt(3)) / 20


@pytest.mark.parametrize(
    "kwargs",
    [{"num_grasps": -1}, {"num_grasps": 2.5}, {"seed": -2}, {"squeeze_range": (100.0, 50.0)}],
)
def test_sampler_rejects_bad_input(kwargs):
    args = {"num_grasps": 2, "seed": 0, **kwargs}
    with pytest.raises(GraspInputError):
        sample_initial_poses(**args)


# ----------------------------------------------------------------------------- kinematic closing


def test_kinematic_closing_centred_and_yawed_by_hand():
    centred = kinematic_closing(InitialPose(0, np.zeros(4), 80.0))
    np.testing.assert_allclose(centred.positions, [[0, H, 0], [0, -H, 0]], atol=1e-15)
    np.testing.assert_allclose(centred.normals, [[0, 1, 0], [0, -1, 0]])
    np.testing.assert_allclose(centred.normal_forces, [80.0, 80.0])
    # Yaw psi about z from the centre: the axis (-sin psi, cos psi, 0) meets y = +-H at
    # x = -+H tan(psi).
    psi = math.radians(10.0)
    yawed = kinematic_closing(InitialPose(1, np.array([0.004, 0.0, -0.003, psi]), 80.0))
    x_plus = 0.004 - H * math.tan(psi)
    x_minus = 0.004 + H * math.tan(psi)
    np.testing.assert_allclose(
        yawed.positions, [[x_plus, H, -0.003], [x_minus, -H, -0.003]], atol=1e-15
    )


def test_kinematic_closing_large_yaw_meets_the_side_face():
    # At 80 degrees the closing axis is nearly along -x: the fingers meet the x faces.
    grasp = kinematic_closing(InitialPose(0, np.array([0.0, 0.0, 0.0, math.radians(80)]), 1.0))
    np.testing.assert_allclose(grasp.normals, [[-1, 0, 0], [1, 0, 0]])
    np.testing.assert_allclose(np.abs(grasp.positions[:, 0]), H)


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-math.radians(40), math.radians(40))
)
def test_kinematic_closing_contacts_lie_on_the_surface_along_the_axis(dx, dz, psi):
    grasp = kinematic_closing(InitialPose(0, np.array([dx, 0.0, dz, psi]), 1.0))
    for p, n in zip(grasp.positions, grasp.normals):
        assert np.max(np.abs(p)) == pytest.approx(H, abs=1e-12)  # on the boundary
        assert float(p @ n) == pytest.approx(H, abs=1e-12)  # on the face of that normal
    d = grasp.positions[0] - grasp.positions[1]
    axis = np.array([-math.sin(psi), math.cos(psi), 0.0])
    assert np.linalg.norm(np.cross(d, axis)) < 1e-12  # both on the closing line


# ----------------------------------------------------------------------------- contact loader


def _contact_rows():
    return [
        {"grasp_id": 7, "finger": 1, "px": 0.0, "py": -H, "pz": 0.0, "nx": 0, "ny": -2, "nz": 0},
        {"grasp_id": 7, "finger": 0, "px": 0.0, "py": H, "pz": 0.0, "nx": 0, "ny": 1, "nz": 0},
        {"grasp_id": 9, "finger": 0, "px": 0.01, "py": H, "pz": 0.0, "nx": 0, "ny": 1, "nz": 0},
        {"grasp_id": 9, "finger": 1, "px": 0.0, "py": -H, "pz": 0.0, "nx": 0, "ny": -1, "nz": 0},
    ]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_load_contacts_normal_force_column(tmp_path, suffix):
    frame = pd.DataFrame(_contact_rows())
    frame["normal_force"] = [41.0, 40.0, 30.0, 31.0]
    path = tmp_path / f"contacts{suffix}"
    frame.to_csv(path, index=False) if suffix == ".csv" else frame.to_parquet(path)
    grasps = load_contacts(path)
    assert [g.grasp_id for g in grasps] == [7, 9]
    first = grasps[0]  # sorted by finger, normal normalised
    np.testing.assert_allclose(first.positions, [[0, H, 0], [0, -H, 0]])
    np.testing.assert_allclose(first.normals, [[0, 1, 0], [0, -1, 0]])
    np.testing.assert_allclose(first.normal_forces, [40.0, 41.0])


def test_load_contacts_force_vector_gives_compressive_normal_force(tmp_path):
    frame = pd.DataFrame(_contact_rows())
    # Finger 0 at +y pushes along -y with 40 N and lifts 9.81 N: f_n = -f.n = 40.
    frame["fx"] = [0.0, 0.0, 0.0, 0.0]
    frame["fy"] = [35.0, -40.0, -20.0, 20.0]
    frame["fz"] = [9.81, 9.81, 1.0, 1.0]
    path = tmp_path / "contacts.csv"
    frame.to_csv(path, index=False)
    grasps = load_contacts(path)
    np.testing.assert_allclose(grasps[0].normal_forces, [40.0, 35.0])
    np.testing.assert_allclose(grasps[1].normal_forces, [20.0, 20.0])


def test_load_contacts_without_forces_gives_nan(tmp_path):
    path = tmp_path / "contacts.csv"
    pd.DataFrame(_contact_rows()).to_csv(path, index=False)
    assert np.all(np.isnan(load_contacts(path)[0].normal_forces))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda f: f.drop(columns=["nz"]), "missing column"),
        (lambda f: f.assign(px=[0.0, "abc", 0.0, 0.0]), "row 2: column 'px'"),
        (lambda f: f.assign(pz=[0.0, 0.0, np.inf, 0.0]), "row 3: column 'pz'"),
        (lambda f: f.assign(nx=0.0, ny=[1, 0, 1, -1], nz=0.0), "row 2: the normal"),
        (lambda f: f.assign(finger=[0, 0, 0, 1]), "row 2: grasp 7 lists finger 0 twice"),
        (lambda f: f.assign(normal_force=[1.0, 2.0, -3.0, 1.0]), "row 3: the normal force"),
        (lambda f: f.assign(fx=0.0, fy=0.0), "force vector columns"),
    ],
)
def test_load_contacts_malformed_rows_are_named(tmp_path, edit, message):
    path = tmp_path / "bad.csv"
    edit(pd.DataFrame(_contact_rows())).to_csv(path, index=False)
    with pytest.raises(GraspInputError, match=message):
        load_contacts(path)


def test_load_contacts_bad_files(tmp_path):
    with pytest.raises(GraspInputError, match="no such file"):
        load_contacts(tmp_path / "missing.csv")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(GraspInputError, match=r"expected a \.csv or \.parquet"):
        load_contacts(tmp_path / "x.json")
    (tmp_path / "empty.csv").write_text("grasp_id,finger,px,py,pz,nx,ny,nz\n")
    with pytest.raises(GraspInputError, match="no rows"):
        load_contacts(tmp_path / "empty.csv")


# ----------------------------------------------------------------------------- pose loader


def _yaw_matrix(x, y, z, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, z], [0, 0, 0, 1.0]])


def test_pose_from_matrix_round_trip():
    pose = pose_from_matrix(_yaw_matrix(0.01, 0.0, -0.004, -0.3))
    np.testing.assert_allclose(pose, [0.01, 0.0, -0.004, -0.3], atol=1e-15)


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        (np.eye(3), "shape"),
        (np.diag([1.0, 1.0, 1.0, 2.0]), "last row"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "not a proper rotation"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), "not a proper rotation"),
        (np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]]), "only yaws"),
    ],
)
def test_pose_from_matrix_rejects(matrix, message):
    with pytest.raises(GraspInputError, match=message):
        pose_from_matrix(matrix)


def test_load_gripper_poses(tmp_path):
    rows = []
    for grasp_id, args in (("a", (0.0, 0.0, 0.0, 0.0)), ("b", (0.005, 0.0, 0.002, 0.1))):
        row = dict(zip(POSE_COLUMNS, _yaw_matrix(*args).ravel()))
        rows.append({"grasp_id": grasp_id, **row, "squeeze_force": 90.0})
    path = tmp_path / "poses.parquet"
    pd.DataFrame(rows).to_parquet(path)
    poses = load_gripper_poses(path)
    assert [p.grasp_id for p in poses] == ["a", "b"]
    np.testing.assert_allclose(poses[1].pose, [0.005, 0.0, 0.002, 0.1], atol=1e-15)
    assert poses[1].squeeze_force == 90.0

    rows[1]["m22"] = 0.5
    pd.DataFrame(rows).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(GraspInputError, match="row 2"):
        load_gripper_poses(tmp_path / "bad.csv")
    rows[1] = dict(rows[0])
    pd.DataFrame(rows).to_csv(tmp_path / "dup.csv", index=False)
    with pytest.raises(GraspInputError, match="row 2: duplicate grasp_id 'a'"):
        load_gripper_poses(tmp_path / "dup.csv")


@settings(max_examples=25, deadline=None)
@given(
    st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-math.radians(40), math.radians(40))
)
def test_closing_on_a_box_shape_agrees_with_the_slab_method(dx, dz, psi):
    from drake_grasp.geometry.box import Box

    pose = InitialPose(0, np.array([dx, 0.0, dz, psi]), 1.0)
    generic = closing_contacts(Box(2 * H), pose)
    slab = kinematic_closing(pose)
    np.testing.assert_allclose(generic.positions, slab.positions, atol=1e-12)
    np.testing.assert_allclose(generic.normals, slab.normals, atol=1e-12)


@pytest.mark.slow
def test_simulated_closing_agrees_with_the_kinematic_one_without_yaw():
    pytest.importorskip("pydrake.systems.analysis")
    from drake_grasp.initial.standin import close_in_simulation

    pose = InitialPose(3, np.array([0.005, 0.0, 0.003, 0.0]), 90.0)
    measured = close_in_simulation(pose)
    expected = kinematic_closing(pose)
    assert measured.source == "simulation" and measured.grasp_id == 3
    # The pads are symmetric 2x2 sphere patches: the force-weighted contact point is the
    # kinematic one up to the contact penetration (well under a millimetre).
    np.testing.assert_allclose(measured.positions, expected.positions, atol=5e-4)
    np.testing.assert_allclose(measured.normals, expected.normals, atol=1e-6)
    np.testing.assert_allclose(measured.normal_forces, 90.0, rtol=0.03)
    # the pad points behind each summary contact: their force-weighted mean is the contact
    assert measured.points is not None and len(measured.points) == 2
    assert measured.hold_points is None  # a closing only: no hold
    for finger, points in enumerate(measured.points):
        assert len(points.normal_forces) == 4
        np.testing.assert_allclose(
            points.normal_forces @ points.positions / points.normal_forces.sum(),
            measured.positions[finger],
            atol=1e-12,
        )
