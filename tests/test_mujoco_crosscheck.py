"""The MuJoCo second opinion (benchmarks/crosscheck/mujoco_panda.py): its Panda is Franka's hand,
and one grasp gets the same verdict in MuJoCo and in Drake's label on both sides of the bound.

The grasp: a 4 cm cube of 0.2 kg, mu = 0.5, gripped from above at its centre across two faces;
gravity pulls it along the pads (the approach), so friction must carry its weight:
2 mu f >= m g, i.e. f* = m g / (2 mu) = 0.2 x 9.81 / 1.0 = 1.962 N per finger. At 5 f* both
simulators hold it through the lift; at f* / 2 both drop it.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

pytest.importorskip("mujoco")

_BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _mujoco_panda():
    name = "mujoco_panda"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, _BENCHMARKS / "crosscheck" / f"{name}.py"
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


mjp = _mujoco_panda()
needs_franka = pytest.mark.skipif(
    not (mjp.FRANKA_DESCRIPTION / mjp.PALM_MESH).is_file(),
    reason="no franka_description folder (set FRANKA_DESCRIPTION_PATH)",
)

MASS, MU = 0.2, 0.5
F_STAR = MASS * 9.81 / (2 * MU)


def _tiny_object() -> mjp.MujocoObject:
    """A 2 cm cube at the origin, its 8 corners as the one convex piece."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.01
    return mjp.MujocoObject(
        pieces=[(corners, None)],
        mass=0.01,
        inertia=np.eye(3) * 0.01 * 0.02**2 / 6,
        friction=0.5,
        torsional_friction=0.005,
        X_WO=np.eye(4),
    )


@needs_franka
def test_the_model_is_frankas_hand():
    """The compiled model's geometry against the xacro's numbers, derived by hand: the rubber
    tip spans z = 0.0584 + 0.04525 -+ 0.00925 = [0.09440, 0.11290] m in H, its inner face at
    |y| = 7.58 - 7.6 = -0.02 mm from the axis plus the travel; the palm (hand.stl) ends below
    z = 0.066 m, where ACRONYM's pads begin."""
    import mujoco

    scene = mjp.PandaScene(_tiny_object(), mjp.MujocoSettings(pads="box"))
    m, d = scene.model, scene.data
    scene.reset(np.eye(4), opening=mjp.FINGER_TRAVEL)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_rubber_tip")
        centre, half = d.geom_xpos[tip], m.geom_size[tip]
        assert centre[2] - half[2] == pytest.approx(0.09440, abs=1e-9)
        assert centre[2] + half[2] == pytest.approx(0.11290, abs=1e-9)
        assert sign * centre[1] - half[1] == pytest.approx(0.04 - 0.00002, abs=1e-9)
    palm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "palm")
    mesh = m.geom_dataid[palm]
    start, count = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
    vertices = m.mesh_vert[start : start + count]  # in the geom's frame (MuJoCo recentres)
    R = d.geom_xmat[palm].reshape(3, 3)
    top = (vertices @ R.T + d.geom_xpos[palm])[:, 2].max()
    assert 0.060 < top <= 0.066 + 1e-4


@needs_franka
def test_the_point_pads_are_drake_grasps():
    """The default pads are drake_grasp's (models/README_panda.md): per finger nine spheres of
    radius 1 mm whose innermost points lie on the tip's face (|y| = 0.04 - 0.00002 m open),
    centres at x = 0, +-(8.75 - 1) mm and z = 0.10365, 0.10365 +-(9.25 - 1) mm in H; the tip
    box stands 0.5 mm behind that face, its outer face and its z span unchanged."""
    import mujoco

    scene = mjp.PandaScene(_tiny_object())
    m, d = scene.model, scene.data
    scene.reset(np.eye(4), opening=mjp.FINGER_TRAVEL)
    face = 0.04 - 0.00002
    for side, sign in (("left", 1.0), ("right", -1.0)):
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_pad_{k}") for k in range(9)]
        centres = np.array([d.geom_xpos[i] for i in ids])
        assert all(m.geom_size[i][0] == pytest.approx(0.001) for i in ids)
        assert sign * centres[:, 1] - 0.001 == pytest.approx(np.full(9, face), abs=1e-9)
        assert sorted(set(np.round(centres[:, 0], 6))) == pytest.approx([-0.00775, 0.0, 0.00775])
        z = sorted(set(np.round(centres[:, 2], 6)))
        assert z == pytest.approx([0.10365 - 0.00825, 0.10365, 0.10365 + 0.00825], abs=1e-6)
        tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_rubber_tip")
        centre, half = d.geom_xpos[tip], m.geom_size[tip]
        assert sign * centre[1] - half[1] == pytest.approx(face + 0.0005, abs=1e-9)
        assert sign * centre[1] + half[1] == pytest.approx(face + 0.0152, abs=1e-9)


@needs_franka
def test_a_squeeze_above_the_limit_and_an_unknown_protocol_are_refused():
    scene = mjp.PandaScene(_tiny_object())
    with pytest.raises(ValueError, match="outside"):
        mjp.run_trial(scene, np.eye(4), mjp.FORCE_LIMIT + 1.0, "lift")
    with pytest.raises(ValueError, match="protocol"):
        mjp.run_trial(scene, np.eye(4), 10.0, "disturb6")


def _cube_grasp(folder: Path):
    """The cube mesh, its GraspObject and the grasp X_OA (module docstring)."""
    import trimesh
    from pydrake.math import RollPitchYaw

    from drake_grasp.sim.trial_types import GraspTrial
    from drake_grasp.trials import grasp_object as object_of

    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    mesh_path = folder / "meshes" / "cube.obj"
    trimesh.creation.box([0.04, 0.04, 0.04]).export(str(mesh_path))
    grasp_object = object_of(GraspTrial(object=str(mesh_path), mass=MASS, friction=MU))
    R_WO = RollPitchYaw(grasp_object.rest_pose[3:]).ToRotationMatrix().matrix()
    down = R_WO.T @ np.array([0.0, 0.0, -1.0])
    across = np.cross(down, [0.0, 0.0, 1.0]) if abs(down[2]) < 0.9 else np.array([1.0, 0, 0])
    across /= np.linalg.norm(across)
    X = np.eye(4)
    X[:3, 0], X[:3, 2], X[:3, 1] = across, down, np.cross(down, across)
    X[:3, 3] = -mjp.TCP_Z * down
    return mesh_path, grasp_object, X


@pytest.mark.slow
@needs_franka
@pytest.mark.usefixtures("drake_models_path")
@pytest.mark.parametrize(("factor", "held"), [(5.0, True), (0.5, False)])
def test_mujoco_and_drake_agree_on_the_centred_cube(tmp_path, factor, held):
    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, label_grasps

    _, grasp_object, X_OA = _cube_grasp(tmp_path)
    squeeze = factor * F_STAR
    scene = mjp.PandaScene(mjp.MujocoObject.from_grasp_object(grasp_object))
    outcome = mjp.run_trial(scene, X_OA, squeeze, "lift")
    assert outcome.status == "ok" and outcome.held is held
    if held:  # pressed at the squeeze, and still within a few mm of where it was gripped
        assert outcome.finger_forces == pytest.approx((squeeze, squeeze), rel=0.05)
        assert outcome.motion_protocol_linear < 3e-3
    else:
        assert outcome.failed_at == "lift"

    path = tmp_path / "cube.h5"
    with h5py.File(path, "w") as h5:  # mesh frame = O: the box is centred at its CoM
        h5["grasps/transforms"] = X_OA[None]
        h5["object/file"] = np.bytes_("meshes/cube.obj")
        h5["object/scale"] = 1.0
        h5["object/mass"] = MASS
        h5["object/friction"] = MU
    options = LabelOptions(protocol="lift", hand="panda", squeeze=squeeze, workers=1)
    (row,) = label_grasps(read_grasps(path), options)
    assert row["status"] == "ok" and row["held_lift"] is held


def test_cohens_kappa_by_hand():
    """kappa([1, 1, 0, 0], [1, 0, 0, 0]): observed agreement 3/4, chance 1/2 x 1/4 + 1/2 x 3/4
    = 1/2, kappa = (3/4 - 1/2) / (1 - 1/2) = 1/2; identical labels give 1."""
    spec = importlib.util.spec_from_file_location(
        "second_opinion", _BENCHMARKS / "studies" / "second_opinion.py"
    )
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    assert study.kappa([1, 1, 0, 0], [1, 0, 0, 0]) == pytest.approx(0.5)
    assert study.kappa([1, 0, 1], [1, 0, 1]) == pytest.approx(1.0)
    assert study.verdict(None, "deep penetration at the start: 7 mm") == "refused"
    assert study.verdict(None, "worker error: GraspInputError: x") == "error"
    assert study.verdict(True, "ok") == "held" and study.verdict(False, "ok") == "dropped"


@pytest.mark.slow
@needs_franka
def test_the_finger_frame_drop_rule_drops_a_rigid_grasp_in_a_rotation_leg(tmp_path):
    """drake_grasp's drop rule (the object sank 2 cm along W_z relative to the finger frames)
    on a force-closure grasp (the 4 cm cube, 40 g, mu = 1, 50 m g, Franka's coupled fingers)
    with a horizontal approach: the finger frames sit at the joints, 0.1034 - 0.0584 = 0.045 m
    behind the pads, so the 0.5 rad turn about the closing axis lowers the object relative to
    them by up to 0.045 sin 0.5 = 0.022 m > 0.02 m: "dropped" while the object moved a few mm
    in the hand. Judged in the hand frame (moved 2 cm, or the harness's default: Drake's
    ``sink_in_hand``, sunk 2 cm along the hand-frame direction up at the lift) it is held."""
    import trimesh
    from pydrake.math import RollPitchYaw

    from drake_grasp.sim.trial_types import GraspTrial
    from drake_grasp.trials import grasp_object as object_of

    mesh = tmp_path / "cube.obj"
    trimesh.creation.box([0.04, 0.04, 0.04]).export(str(mesh))
    cube = object_of(GraspTrial(object=str(mesh), mass=0.04, friction=1.0))
    R_WO = RollPitchYaw(cube.rest_pose[3:]).ToRotationMatrix().matrix()
    down = R_WO.T @ np.array([0.0, 0.0, -1.0])
    closing = np.cross(down, [0.0, 0.0, 1.0]) if abs(down[2]) < 0.9 else np.array([1.0, 0, 0])
    closing /= np.linalg.norm(closing)
    approach = np.cross(down, closing)  # horizontal
    X = np.eye(4)
    X[:3, 0], X[:3, 2], X[:3, 1] = closing, approach, np.cross(approach, closing)
    X[:3, 3] = -mjp.TCP_Z * approach
    settings = mjp.MujocoSettings(coupled_fingers=True)
    scene = mjp.PandaScene(mjp.MujocoObject.from_grasp_object(cube), settings)
    squeeze = 50 * 0.04 * 9.81
    by_fingers = mjp.run_trial(scene, X, squeeze, "shake", drop_rule="fingers_wz")
    in_hand = mjp.run_trial(scene, X, squeeze, "shake", drop_rule="in_hand")
    drakes = mjp.run_trial(scene, X, squeeze, "shake")  # sink_in_hand, Drake's own function
    assert by_fingers.held is False and by_fingers.failed_at.startswith("shake_rotate")
    assert by_fingers.motion_protocol_linear < 0.01 and by_fingers.motion_protocol_angular < 0.01
    assert in_hand.held is True and in_hand.motion_protocol_angular < 0.01
    assert drakes.held is True and drakes.motion_protocol_linear < 0.01


def test_the_shake_turns_the_hand_about_its_own_axis_exactly():
    # The rotation legs' pivot turn (MujocoSettings.shake_pivot = "object"): Rodrigues against
    # Drake's AngleAxis, and a point on the axis stays put.
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    axis = np.array([0.3, -0.5, 0.8])
    R = mjp._turn(axis, 0.41)
    expected = RotationMatrix(AngleAxis(0.41, axis / np.linalg.norm(axis))).matrix()
    np.testing.assert_allclose(R, expected, atol=1e-12)
    np.testing.assert_allclose(R @ axis, axis, atol=1e-12)
    with pytest.raises(ValueError, match="shake_pivot"):
        scene = type("S", (), {"settings": mjp.MujocoSettings(shake_pivot="elbow")})()
        mjp.run_trial(scene, np.eye(4), 1.0)
