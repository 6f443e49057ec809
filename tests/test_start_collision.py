"""A grasp whose open hand starts inside the object (GraspTrial.start_collision): the label
gives it a verdict (not held, ``failure`` "collision at start", its depth in
``penetration_start``); ``run_grasp_trial`` refuses it by default, as it always did.

The grasp: a 4 cm cube (its mesh frame is O: centred at its centre of mass), the Panda
approaching from above along -O_z, fingers along O_x, opened to 0.04 m (clear of the cube's
0.02 m half-width); the hand frame is put so that the palm's top, the ridge of ``hand.obj`` at
z_H = p (its largest z, read from the model), lies D = 10 mm below the cube's top face:
origin z_O = 0.02 - D + p. Nothing else of the hand reaches the cube, and pushing the palm
out sideways would take more than 2 cm, so Drake's deepest penetration is D.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

HALF, DEPTH = 0.02, 0.010
MODELS = Path(__file__).resolve().parents[1] / "models" / "franka_panda_hand"


def _palm_top() -> float:
    import trimesh

    return float(trimesh.load(MODELS / "hand.obj", force="mesh").vertices[:, 2].max())


def _cube_grasp(folder: Path) -> tuple[Path, np.ndarray]:
    """The cube's OBJ and the ACRONYM pose X_OA of the module docstring."""
    import trimesh

    mesh = folder / "meshes" / "cube.obj"
    mesh.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box([2 * HALF] * 3).export(str(mesh))
    X = np.eye(4)
    X[:3, 0], X[:3, 2] = [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]  # closing O_x, approach -O_z
    X[:3, 1] = np.cross(X[:3, 2], X[:3, 0])
    X[:3, 3] = [0.0, 0.0, HALF - DEPTH + _palm_top()]
    return mesh, X


@pytest.mark.slow
@pytest.mark.usefixtures("drake_models_path")
def test_a_grasp_starting_in_collision_fails_with_its_depth(tmp_path):
    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, label_grasps
    from drake_grasp.field.outputs import frame_agreement, results_frame, summary_markdown
    from drake_grasp.sim.trial_types import COLLISION_AT_START, GraspTrial
    from drake_grasp.trials import run_grasp_trial

    mesh, X_OA = _cube_grasp(tmp_path)
    trial = GraspTrial(
        object=str(mesh),
        mass=0.1,
        hand="panda",
        scene="free",
        hand_pose=X_OA.tolist(),
        pose_convention="acronym",
        squeeze_force=20.0,
        reuse_scene=True,
    )
    refused = run_grasp_trial(trial)  # the default: no verdict, as before
    assert refused.status.startswith("deep penetration at the start")
    assert refused.penetration_initial == pytest.approx(DEPTH, abs=2e-4)

    trial.start_collision = "fail"
    failed = run_grasp_trial(trial)
    assert failed.status == "ok" and failed.held is False
    assert failed.outcome.failed_at == COLLISION_AT_START
    assert failed.penetration_initial == pytest.approx(DEPTH, abs=2e-4)
    assert failed.failure_time == 0.0 and failed.load_survived == 0.0
    assert np.isnan(failed.motion_protocol_linear)  # nothing was simulated
    assert failed.logs.empty

    path = tmp_path / "cube.h5"
    with h5py.File(path, "w") as h5:
        h5["grasps/transforms"] = X_OA[None]
        h5["grasps/qualities/flex/object_in_gripper"] = np.array([1])
        h5["object/file"] = np.bytes_("meshes/cube.obj")
        h5["object/scale"] = 1.0
        h5["object/mass"] = 0.1
        h5["object/friction"] = 0.5
    options = LabelOptions(protocol="lift", hand="panda", squeeze=20.0, workers=1)
    (row,) = label_grasps(read_grasps(path), options)
    assert row["status"] == "ok" and row["held_lift"] is False
    assert row["failure"] == COLLISION_AT_START
    assert row["penetration_start"] == pytest.approx(DEPTH, abs=2e-4)
    assert row["grasp_index"] == 0 and row["source_label"] == 1

    frame = results_frame([row], "lift")
    agreement = frame_agreement(frame, "lift")  # counted: the source held it, we did not
    assert agreement.matrix.tolist() == [[0, 0], [1, 0]]
    summary = summary_markdown(frame, "lift", "t", None)
    assert "1 with a verdict, 0 held" in summary and f"| {COLLISION_AT_START} | 1 |" in summary
    assert "no verdict" not in summary


def test_start_collision_is_checked():
    from drake_grasp.errors import GraspInputError
    from drake_grasp.sim.trial_types import GraspTrial
    from drake_grasp.trials import validated

    with pytest.raises(GraspInputError, match="start_collision"):
        validated(GraspTrial(start_collision="ignore"))


def test_the_report_lists_a_collision_first_among_our_drops():
    """summary.md's "dropped by us, held by the source" table ranks by the earliest failure:
    a collision at the start (failure_time 0) comes before a drop 0.4 s into the protocol,
    with its ``failure`` and ``penetration_start``; the agreement counts both."""
    import pandas as pd

    from drake_grasp.field.outputs import frame_agreement
    from drake_grasp.field.report import disagreements
    from drake_grasp.sim.trial_types import COLLISION_AT_START

    nan = float("nan")
    frame = pd.DataFrame(
        [
            {"grasp_index": 0, "source_label": 1, "held_shake": False, "status": "ok",
             "failure": "dropped in lift", "penetration_start": 0.0, "failure_time": 0.4,
             "motion_protocol_linear": 0.03},
            {"grasp_index": 1, "source_label": 1, "held_shake": False, "status": "ok",
             "failure": COLLISION_AT_START, "penetration_start": 0.0071, "failure_time": 0.0,
             "motion_protocol_linear": nan},
            {"grasp_index": 2, "source_label": 0, "held_shake": True, "status": "ok",
             "failure": None, "penetration_start": 0.0, "failure_time": nan,
             "motion_protocol_linear": 0.001},
        ]
    )  # fmt: skip
    _, dropped_by_us = disagreements(frame, "held_shake")
    assert dropped_by_us["grasp_index"].tolist() == [1, 0]
    assert dropped_by_us.iloc[0]["failure"] == COLLISION_AT_START
    assert dropped_by_us.iloc[0]["penetration_start"] == pytest.approx(0.0071)
    assert frame_agreement(frame, "shake").matrix.tolist() == [[0, 1], [2, 0]]
