"""drake-grasp label: protocols as data, tasks and rows, the CLI's reading and validation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import h5py
import numpy as np
import pandas as pd
import pytest

from drake_grasp.cli import main
from drake_grasp.errors import GraspInputError
from drake_grasp.field import read_grasps
from drake_grasp.field.label import (
    LabelOptions,
    build_tasks,
    object_frame_offset,
    row_from_result,
)
from drake_grasp.field.protocols import PROTOCOLS, ShakeMotion, load_protocol
from drake_grasp.hands import load_hand
from drake_grasp.sim.protocols import ProtocolOutcome
from drake_grasp.sim.trial import GraspTrial

# ----------------------------------------------------------------------------- protocols


def test_disturb6_is_dexgraspbench():
    spec = load_protocol("disturb6")
    assert not spec.gravity and spec.lift_height == 0.0
    assert spec.acceleration == 10.0 and spec.force_duration == 2.0
    directions = np.array(spec.force_directions)
    assert sorted(map(tuple, directions.tolist())) == sorted(
        map(tuple, np.vstack([np.eye(3), -np.eye(3)]).tolist())
    )
    # fc_mocap.py: xfrc_applied = 10 * direction * obj_mass [N], i.e. m x 10 m/s^2.
    forces = spec.disturbance_forces(0.2)
    np.testing.assert_allclose(np.linalg.norm(forces, axis=1), 10 * 0.2)
    np.testing.assert_allclose(forces / 2.0, directions)
    assert spec.max_displacement == 0.05 and math.degrees(spec.max_rotation) == pytest.approx(15)
    assert spec.duration == 12.0
    assert spec.failed(0.051, 0.0) and spec.failed(0.0, math.radians(15.1))
    assert not spec.failed(0.049, math.radians(14.9))


def test_lift_is_todays_trial_at_the_batch_settings():
    from drake_grasp.field.protocols import LABEL_TRIAL

    spec, trial = load_protocol("lift"), GraspTrial()
    assert spec.lift_height == trial.lift_height
    assert (spec.lift_duration, spec.hold_duration) == (1.0, 1.0)
    assert (LABEL_TRIAL["lift_duration"], LABEL_TRIAL["hold_duration"]) == (1.0, 1.0)
    assert spec.gravity and not spec.failed(1.0, 1.0)  # judged by held alone


def test_shake_motion_is_smooth_and_as_documented():
    spec = load_protocol("shake")
    assert [(m.kind, m.axis) for m in spec.shake] == [
        ("translation", 0),
        ("translation", 1),
        ("translation", 2),
        ("rotation", 0),
        ("rotation", 1),
        ("rotation", 2),
    ]
    assert spec.duration == pytest.approx(2.0 + 5.0)  # lift 1 + hold 1, shake 3 x 2/3 + 3 x 1
    leg = spec.shake[0]
    dt = 1e-5
    t = np.arange(0.0, leg.duration + dt / 2, dt)
    x = leg.offset(t)
    v = np.gradient(x, dt)
    a = np.gradient(v, dt)
    assert x[0] == 0.0 and abs(x[-1]) < 1e-12 and x.max() == pytest.approx(0.05, abs=1e-9)
    assert abs(v[1]) < 1e-3 and abs(v[-2]) < 1e-3
    # (A/2)(2 pi f)^2 = 0.025 (6 pi)^2 = 8.883 m/s^2, 0.91 g.
    assert leg.peak_acceleration == pytest.approx(0.025 * (6 * math.pi) ** 2)
    assert np.abs(a[5:-5]).max() == pytest.approx(leg.peak_acceleration, rel=1e-3)
    assert leg.peak_acceleration / 9.81 == pytest.approx(0.906, abs=1e-3)
    rot = spec.shake[3]
    assert rot.peak_acceleration == pytest.approx(0.25 * (4 * math.pi) ** 2)
    np.testing.assert_allclose(rot.twist_offset(1 / (4 * rot.frequency)), [0.25, 0, 0, 0, 0, 0])
    assert ShakeMotion("translation", 2, 0.05, 3.0).twist_offset(1 / 6)[5] == pytest.approx(0.05)
    assert leg.offset(-0.1) == 0.0 and leg.offset(leg.duration + 0.1) == 0.0


def test_unknown_protocol():
    assert set(PROTOCOLS) == {"lift", "shake", "disturb6"}
    with pytest.raises(GraspInputError, match="unknown protocol 'wiggle'"):
        load_protocol("wiggle")


# ----------------------------------------------------------------------------- tasks


@pytest.fixture
def box_h5(tmp_path):
    """An ACRONYM-layout file: a 4 x 5 x 6 (cm at scale 0.01) box mesh whose frame is offset
    from its centre by (1, 2, 3) mesh units, three grasps, FleX labels 1, 0, 1."""
    import trimesh

    root = tmp_path / "root"
    (root / "meshes").mkdir(parents=True)
    box = trimesh.creation.box([4.0, 5.0, 6.0])
    box.apply_translation([1.0, 2.0, 3.0])
    box.export(str(root / "meshes" / "box.obj"))
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, 0, 3] = [0.0, 0.01, 0.02]
    path = tmp_path / "box.h5"
    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = poses
        h5["grasps/qualities/flex/object_in_gripper"] = [1, 0, 1]
        h5["object/file"] = np.bytes_("meshes/box.obj")
        h5["object/scale"] = 0.01
        h5["object/mass"] = 0.3
        h5["object/friction"] = 0.7
    return SimpleNamespace(path=path, root=root, poses=poses, mesh=root / "meshes" / "box.obj")


def test_object_frame_offset_moves_to_the_centre_of_mass(box_h5, tmp_path):
    X = object_frame_offset(str(box_h5.mesh), 0.01)
    np.testing.assert_allclose(X[:3, 3], [-0.01, -0.02, -0.03], atol=1e-12)
    np.testing.assert_allclose(X[:3, :3], np.eye(3))
    sdf = tmp_path / "thing.sdf"
    sdf.write_text("<sdf/>")
    np.testing.assert_array_equal(object_frame_offset(str(sdf)), np.eye(4))


def test_build_tasks_from_an_acronym_file(box_h5):
    grasps = read_grasps(box_h5.path, mesh_root=box_h5.root)
    tasks = build_tasks(grasps, LabelOptions(hand="parallel_jaw", protocol="disturb6"))
    assert [t.grasp_index for t in tasks] == [0, 1, 2]
    assert [t.source_label for t in tasks] == [1, 0, 1]
    assert tasks[0].object == str(box_h5.mesh) and tasks[0].scale == 0.01
    assert (tasks[0].mass, tasks[0].friction) == (0.3, 0.7)
    assert tasks[0].squeeze == load_hand("parallel_jaw").max_force  # the effort limit
    # X_OH = X_OM X_MH: the mesh frame is 1, 2, 3 cm off the centre of mass.
    np.testing.assert_allclose(np.array(tasks[1].X_OH)[:3, 3], [0.0, -0.02, -0.03], atol=1e-12)
    # The linear motions follow the file frame's origin, p_OM = (-1, -2, -3) cm, and the trial
    # the label builds measures them there.
    np.testing.assert_allclose(tasks[1].motion_point, [-0.01, -0.02, -0.03], atol=1e-12)
    from drake_grasp.field.label_task import task_preset, trial_for

    trial = trial_for(tasks[1], task_preset(tasks[1]), tasks[1].squeeze)
    np.testing.assert_allclose(trial.motion_point, [-0.01, -0.02, -0.03], atol=1e-12)
    sampled = build_tasks(grasps.sample(2, seed=1), LabelOptions(hand="parallel_jaw"))
    assert len(sampled) == 2 and all(t.grasp_index in (0, 1, 2) for t in sampled)


def test_build_tasks_refuses_what_cannot_run(box_h5):
    grasps = read_grasps(box_h5.path, mesh_root=box_h5.root)
    limit = load_hand("parallel_jaw").max_force
    with pytest.raises(GraspInputError, match="exceeds"):
        build_tasks(grasps, LabelOptions(hand="parallel_jaw", squeeze=limit * 2))
    with pytest.raises(GraspInputError, match="unknown hand 'no_such_hand'"):
        build_tasks(grasps, LabelOptions(hand="no_such_hand"))
    with pytest.raises(GraspInputError, match="unknown protocol"):
        build_tasks(grasps, LabelOptions(hand="parallel_jaw", protocol="wiggle"))
    bare = read_grasps(box_h5.path, mesh_root=box_h5.root.parent, require_mesh=False)
    with pytest.raises(GraspInputError, match="names no object: give --object"):
        build_tasks(bare, LabelOptions(hand="parallel_jaw"))


# ----------------------------------------------------------------------------- rows


def _contact(position, normal, in_contact=True):
    return SimpleNamespace(
        position=np.array(position, float),
        normal=np.array(normal, float),
        in_contact=in_contact,
        normal_force=10.0,
        points=None,
    )


def _result(held=True, status="ok", displacement=0.001, rotation=0.01, contacts=None):
    if contacts is None:
        contacts = [_contact([0.025, 0, 0], [1, 0, 0]), _contact([-0.025, 0, 0], [-1, 0, 0])]
    return SimpleNamespace(
        held=held,
        status=status,
        contacts=contacts,
        normal_forces=np.array([10.0, 10.0]),
        hold_contacts=[],
        outcome=ProtocolOutcome(displacement=displacement, rotation=rotation),
        penetration_initial=0.0005,
        motion_closing_linear=0.002,
        motion_closing_angular=0.03,
        motion_protocol_linear=displacement,
        motion_protocol_angular=rotation,
        failure_time=float("nan") if held else 0.4,
        load_survived=4.9,
    )


def _task(protocol="lift"):
    from drake_grasp.field.label import LabelTask

    return LabelTask(7, 7, np.eye(4).tolist(), 1, "cube", 1.0, None, None, "x", protocol, 50.0)


def test_row_from_result_maps_the_verdicts():
    from drake_grasp.objects.load import load_object

    cube = load_object("cube")
    row = row_from_result(_task(), load_protocol("lift"), _result(), cube, 50.0)
    assert row["held_lift"] is True and row["status"] == "ok"
    assert (row["grasp_index"], row["source_label"], row["squeeze_force"]) == (7, 1, 50.0)
    assert row["penetration_start"] == 0.0005
    # Two opposed soft fingers on the cube resist every wrench (torsion about their axis too).
    assert row["force_closure"] is True and row["q_msv"] > 0.0 and row["epsilon"] > 0.0
    # disturb6 judges by the object's motion: 6 cm > 5 cm fails even if the fingers touch.
    moved = _result(displacement=0.06)
    row = row_from_result(_task("disturb6"), load_protocol("disturb6"), moved, cube, 50.0)
    assert row["held_disturb6"] is False
    failed = _result(held=False, status="deep penetration at the start: 12 mm")
    row = row_from_result(_task(), load_protocol("lift"), failed, cube, 50.0)
    assert row["held_lift"] is None and row["status"].startswith("deep penetration")
    loose = _result(
        contacts=[_contact([0.025, 0, 0], [1, 0, 0]), _contact([0, 0, 0], [0, 0, 1], False)]
    )
    row = row_from_result(_task(), load_protocol("lift"), loose, cube, 50.0)
    assert row["q_msv"] is None and row["force_closure"] is None


def test_row_from_result_names_missing_result_fields():
    from drake_grasp.objects.load import load_object

    result = _result()
    del result.outcome
    with pytest.raises(AttributeError, match="outcome"):
        row_from_result(_task(), load_protocol("lift"), result, load_object("cube"), 50.0)


def test_protocol_loads_by_hand():
    """The loads the refined squeeze is sized for, 2 kg: lift the weight (0, 0, -19.62) N;
    disturb6 six pushes of 10 m/s^2 x 2 kg = 20 N; shake the weight plus 2 kg x 8.883 m/s^2
    (the translation legs' peak, (A/2)(2 pi f)^2 at 5 cm and 3 Hz) along each of +-x, +-y,
    +-z."""
    from drake_grasp.sim.protocols import protocol_loads

    (weight,) = protocol_loads("lift", 2.0, 9.81)
    np.testing.assert_allclose(weight, [0.0, 0.0, -19.62])
    pushes = np.array(protocol_loads("disturb6", 2.0, 9.81))
    np.testing.assert_allclose(np.sort(np.abs(pushes).sum(axis=1)), np.full(6, 20.0))
    np.testing.assert_allclose(pushes.sum(axis=0), 0.0, atol=1e-12)
    shake = np.array(protocol_loads("shake", 2.0, 9.81))
    peak = 2.0 * 0.025 * (6 * math.pi) ** 2
    assert len(shake) == 7
    np.testing.assert_allclose(shake[0], [0, 0, -19.62])
    np.testing.assert_allclose(np.abs(shake[1] - shake[0]).max(), peak)
    np.testing.assert_allclose(shake[5], [0, 0, -19.62 + peak])


def test_the_pipelines_squeeze_covers_the_protocol_loads():
    """Two soft fingers across x at the cube's mid-height (2 kg, mu 0.33): against the weight
    the optimum is m g / (2 mu) = 29.73 N; against disturb6's 20 N pushes across the closing
    axis friction must carry them: 2 mu f = 20 N, f = 30.30 N = (10 / 9.81) 29.73 N."""
    from types import SimpleNamespace

    from drake_grasp.mechanics.contact import Contact
    from drake_grasp.mechanics.grasp import Grasp
    from drake_grasp.objects.load import load_object
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.state import GraspState
    from drake_grasp.pipeline.targets import protocol_squeeze

    cube = load_object("cube")
    grasp = Grasp(
        [Contact([0.025, 0, 0], [1, 0, 0]), Contact([-0.025, 0, 0], [-1, 0, 0])],
        cube.friction,
        cube.torsional_friction,
    )
    for protocol, expected in (("lift", None), ("disturb6", 10.0 / 9.81 * cube.two_finger_bound())):
        config = PipelineConfig.from_mapping(
            {"run": {"simulate": False}, "trial": {"options": {"protocol": protocol}}}
        )
        state = GraspState(SimpleNamespace(grasp_id=0), config, None, {})
        state.grasp_object, state.hand = cube, load_hand("parallel_jaw")
        need = protocol_squeeze(state, grasp)
        assert need == (None if expected is None else pytest.approx(expected, rel=1e-4))


# ----------------------------------------------------------------------------- the interface


# ----------------------------------------------------------------------------- the CLI


def _box_files(box_h5, tmp_path):
    """The same three poses as a Contact-GraspNet npz, a graspnetAPI npy and a CSV."""
    poses = box_h5.poses
    np.savez(tmp_path / "p.npz", pred_grasps_cam={-1: poses}, scores={-1: np.ones(3)})
    rows = [
        np.concatenate([[0.9, 0.05, 0.02, 0.02], np.eye(3).reshape(-1), P[:3, 3], [0]])
        for P in poses
    ]
    np.save(tmp_path / "g.npy", np.array(rows))
    frame = pd.DataFrame(
        poses.reshape(3, 16), columns=[f"m{i}{j}" for i in range(4) for j in range(4)]
    )
    frame.insert(0, "grasp_id", [0, 1, 2])
    frame.to_csv(tmp_path / "p.csv", index=False)
    return tmp_path / "p.npz", tmp_path / "g.npy", tmp_path / "p.csv"


def test_cli_check_reads_each_format(box_h5, tmp_path, capsys):
    npz, npy, csv = _box_files(box_h5, tmp_path)
    obj = ["--object", str(box_h5.mesh), "--scale", "0.01", "--mass", "0.3"]
    cases = [
        [str(box_h5.path), "--mesh-root", str(box_h5.root)],
        [str(npz), *obj, "--camera-pose", "0,0,0,0,0,0"],
        [str(npy), *obj, "--camera-pose=-0.1,0,0,0,0,0"],
        [str(csv), *obj],
    ]
    for case in cases:
        assert main(["label", *case, "--hand", "parallel_jaw", "--check"]) == 0
        out = capsys.readouterr().out
        assert out.startswith("3 grasps") and "protocol lift" in out
    assert (
        main(["label", str(csv), *obj, "--hand", "parallel_jaw", "--grasps", "2", "--check"]) == 0
    )
    assert capsys.readouterr().out.startswith("2 grasps")


def test_cli_bad_input_exits_2_with_one_line_and_writes_nothing(box_h5, tmp_path, capsys):
    out = tmp_path / "labels"
    base = ["--hand", "parallel_jaw", "--out", str(out)]
    npz, _, csv = _box_files(box_h5, tmp_path)
    with h5py.File(tmp_path / "nan.h5", "w") as h5:
        poses = box_h5.poses.copy()
        poses[1, 2, 2] = np.nan
        h5["grasps/transforms"] = poses
        h5["object/file"] = np.bytes_("meshes/box.obj")
        h5["object/scale"] = 0.01
    cases = [
        ([str(tmp_path / "nan.h5"), "--mesh-root", str(box_h5.root)], r"grasps/transforms[1]"),
        ([str(box_h5.path), "--mesh-root", str(tmp_path)], "not found under --mesh-root"),
        ([str(npz), "--object", str(box_h5.mesh), "--mass", "0.3"], "give --camera-pose"),
        ([str(csv), "--object", str(tmp_path / "none.obj"), "--mass", "1"], "none.obj"),
        ([str(tmp_path / "none.h5")], "no such file"),
    ]
    for args, needle in cases:
        assert main(["label", *args, *base]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("drake-grasp label: error:"), err
        assert needle in err, err
        assert not out.exists()
