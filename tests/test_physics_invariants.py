"""Physics invariants of ``drake-grasp label`` (issue 24 item 4), through the public label API
(:func:`drake_grasp.field.label.label_grasps` on tiny ACRONYM-layout grasp files):

(a) a force-closure grasp at mu = 1 with a squeeze 50 times the load holds with protocol
    motion under 1 mm;
(b) the verdicts and motions do not change with the object's model frame (the mesh turned
    and moved, the grasps transformed with it);
(c) nor with the order the grasps are labelled in (one worker reusing its scene);
(d) nor with the worker count (1 and 2).

The grasps (``_box_grasps``) are Panda poses on a 4 x 5 x 6 cm box of 0.1 kg at its rest pose
(the 4 cm side vertical): closing across the 5 cm side from above, the pads centred (held),
1.5 cm off centre along the 6 cm side (held), and 4.5 cm short of the box (the fingers close
on nothing: dropped), so that the same verdicts are not all alike.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from drake_grasp.field import read_grasps
from drake_grasp.field.label import LabelOptions, label_grasps
from drake_grasp.mechanics.wrenches import GRAVITY
from drake_grasp.trials import grasp_object

#: The pads' centre along the approach in the ACRONYM frame [m] (Franka's TCP).
TCP_Z = 0.1034


def _pose(closing, approach, tcp) -> np.ndarray:
    X = np.eye(4)
    X[:3, 0], X[:3, 2] = closing, approach
    X[:3, 1] = np.cross(approach, closing)
    X[:3, 3] = np.asarray(tcp, float) - TCP_Z * np.asarray(approach, float)
    return X


def _gravity_in_object(mesh: Path, mass: float, friction: float) -> np.ndarray:
    """W's -z in the object's frame at the rest pose the label simulates."""
    from pydrake.math import RollPitchYaw

    from drake_grasp.sim.trial_types import GraspTrial

    rest = GraspTrial(object=str(mesh), mass=mass, friction=friction, hand="panda")
    R_WO = RollPitchYaw(grasp_object(rest).rest_pose[3:]).ToRotationMatrix().matrix()
    return R_WO.T @ np.array([0.0, 0.0, -1.0])


def _write(folder: Path, name: str, mesh, poses, mass: float, friction: float) -> Path:
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    mesh.export(str(folder / "meshes" / f"{name}.obj"))
    path = folder / f"{name}.h5"
    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = np.asarray(poses)
        h5["object/file"] = np.bytes_(f"meshes/{name}.obj")
        h5["object/scale"] = 1.0
        h5["object/mass"] = mass
        h5["object/friction"] = friction
    return path


def _label(path: Path, protocol: str, squeeze: float, workers: int = 1, order=None):
    grasps = read_grasps(path)
    if order is not None:
        grasps = grasps.subset(order)
    options = LabelOptions(protocol=protocol, hand="panda", squeeze=squeeze, workers=workers)
    return {int(r["grasp_index"]): r for r in label_grasps(grasps, options)}


def _motion(row: dict) -> tuple[float, float]:
    """The protocol's motion (m, rad): the graded columns, else the trial's displacement."""
    linear = row.get("motion_protocol_linear", row.get("object_displacement"))
    angular = row.get("motion_protocol_angular", row.get("object_rotation"))
    return float(linear), float(angular)


BOX = (0.04, 0.05, 0.06)
BOX_MASS, BOX_MU, BOX_SQUEEZE = 0.1, 0.5, 5.0


def _box_grasps(folder: Path, name: str = "box", transform=None) -> Path:
    """The three box grasps (module docstring); with ``transform`` (4 x 4) the mesh and the
    grasps are both moved by it (the same grasps in another model frame)."""
    import trimesh

    mesh = trimesh.creation.box(BOX)
    _write(folder, name, mesh, [np.eye(4)], BOX_MASS, BOX_MU)
    down = _gravity_in_object(folder / "meshes" / f"{name}.obj", BOX_MASS, BOX_MU)
    assert np.allclose(np.abs(down), [1.0, 0.0, 0.0], atol=1e-9)  # the 4 cm side vertical
    across = np.array([0.0, 1.0, 0.0])
    poses = [
        _pose(across, down, [0.0, 0.0, 0.0]),
        _pose(across, down, [0.0, 0.0, 0.015]),
        _pose(across, down, -0.045 * down),
    ]
    if transform is not None:
        mesh.apply_transform(transform)
        poses = [transform @ X for X in poses]
    return _write(folder, name, mesh, poses, BOX_MASS, BOX_MU)


@pytest.fixture(scope="module")
def box_labels(tmp_path_factory):
    """The box grasps labelled once (lift, one worker, file order): the reference."""
    folder = tmp_path_factory.mktemp("box")
    path = _box_grasps(folder)
    rows = _label(path, "lift", BOX_SQUEEZE)
    verdicts = [rows[i]["held_lift"] for i in range(3)]
    assert verdicts == [True, True, False], verdicts  # a mix, so agreement is not trivial
    return path, rows


def _same(rows_a: dict, rows_b: dict, tolerance=(0.0, 0.0)) -> None:
    assert sorted(rows_a) == sorted(rows_b)
    for i in rows_a:
        a, b = rows_a[i], rows_b[i]
        assert a["held_lift"] == b["held_lift"], i
        assert a["status"] == b["status"], i
        if a["held_lift"]:
            (la, aa), (lb, ab) = _motion(a), _motion(b)
            assert abs(la - lb) <= tolerance[0] and abs(aa - ab) <= tolerance[1], (i, a, b)


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_force_closure_grasp_at_mu_1_and_50x_the_load_holds_within_1_mm(tmp_path):
    """A 4 cm cube of 40 g, mu = 1, gripped across two faces from above at its centre:
    the squeeze 50 m g = 19.6 N per finger (within the Panda's limit) holds it through the
    lift with the object moving less than 1 mm and 0.01 rad relative to the hand."""
    import trimesh

    mass, squeeze = 0.04, 50 * 0.04 * GRAVITY
    mesh = trimesh.creation.box([0.04, 0.04, 0.04])
    _write(tmp_path, "cube", mesh, [np.eye(4)], mass, 1.0)
    down = _gravity_in_object(tmp_path / "meshes" / "cube.obj", mass, 1.0)
    across = np.cross(down, [0.0, 0.0, 1.0]) if abs(down[2]) < 0.9 else np.array([1.0, 0, 0])
    across /= np.linalg.norm(across)
    path = _write(tmp_path, "cube", mesh, [_pose(across, down, [0, 0, 0])], mass, 1.0)
    row = _label(path, "lift", squeeze)[0]
    assert row["status"] == "ok" and row["held_lift"] is True
    linear, angular = _motion(row)
    assert linear < 1e-3 and angular < 0.01


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_verdicts_do_not_depend_on_the_object_frame(box_labels, tmp_path):
    """The mesh turned 90 degrees about its vertical axis and moved by (0.1, -0.05, 0.2) m,
    the grasps with it: the same physical grasps (the rest pose keeps the 4 cm side
    vertical), so the same verdicts and motions within 0.1 mm / 2 mrad (the rounding differs
    with the frame, and the off-centre grasp, which pivots 7 mrad on its point pads, amplifies
    it: 0.7 mrad apart, measured)."""
    _, reference = box_labels
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # about the box's x, vertical at rest
    T[:3, 3] = [0.1, -0.05, 0.2]
    moved = _box_grasps(tmp_path, "box_moved", T)
    down = _gravity_in_object(tmp_path / "meshes" / "box_moved.obj", BOX_MASS, BOX_MU)
    assert np.allclose(down, T[:3, :3] @ [-1.0, 0.0, 0.0], atol=1e-9)  # the same rest pose
    rows = _label(moved, "lift", BOX_SQUEEZE)
    _same(reference, rows, tolerance=(1e-4, 2e-3))


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_verdicts_do_not_depend_on_the_grasp_order(box_labels):
    """The same grasps labelled in reverse order by one worker (which reuses its scene for
    every grasp): the same rows per grasp_index, bitwise."""
    path, reference = box_labels
    _same(reference, _label(path, "lift", BOX_SQUEEZE, order=[2, 1, 0]))


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_verdicts_do_not_depend_on_the_worker_count(box_labels):
    """The same grasps labelled by two worker processes: the same rows per grasp_index."""
    path, reference = box_labels
    _same(reference, _label(path, "lift", BOX_SQUEEZE, workers=2))


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_force_closure_grasp_at_50x_the_load_holds_the_shake_within_1_mm(tmp_path):
    """The invariant under the shake: the 4 cm cube of 40 g, mu = 1, 50 m g, approached
    horizontally (gravity across the pads' width): held, protocol motion under 1 mm."""
    import trimesh

    mass, squeeze = 0.04, 50 * 0.04 * GRAVITY
    mesh = trimesh.creation.box([0.04, 0.04, 0.04])
    _write(tmp_path, "cube", mesh, [np.eye(4)], mass, 1.0)
    down = _gravity_in_object(tmp_path / "meshes" / "cube.obj", mass, 1.0)
    across = np.cross(down, [0.0, 0.0, 1.0]) if abs(down[2]) < 0.9 else np.array([1.0, 0, 0])
    across /= np.linalg.norm(across)
    path = _write(
        tmp_path, "cube", mesh, [_pose(across, np.cross(down, across), [0, 0, 0])], mass, 1.0
    )
    row = _label(path, "shake", squeeze)[0]
    assert row["status"] == "ok" and row["held_shake"] is True
    assert _motion(row)[0] < 1e-3
