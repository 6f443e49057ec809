"""A gripper held back from the package (tests/held_back: a URDF and its description file,
written from docs/hands.md alone), the Robotiq 2F-85 and an entry-point plug-in, each through
``run`` and ``label`` with two process workers and on Ray (issue 26 acceptance).

By hand from ``urdf_jaw.urdf``: both joints range over [0, 0.035] (travel 0.035 m, signs +1),
effort 120 N each; the joint frames are turned +90 / -90 degrees about H_z with axis 1 0 0, so
the left finger opens along +H_y and the right along -H_y; the pads' centres are at
z = (0.108 + 0.124 + 0.140) / 3 = 0.124 m, y = +-0.0015 m, so G's origin is (0, 0, 0.124),
G_x = +H_y (towards the first finger), G_z = +H_z (from H's origin to the pads), G_y = -H_x.
The bracket: the 0.5 kg cube (mu 0.33), f* = m g / (2 mu) = 7.432 N per pad.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from tests.held_back_hands import (
    HELD_BACK,
    HELD_BACK_MODEL,
    HYDROELASTIC,
    PLUGIN_NAME,
    ROOT,
    run_cli,
    write_box_graspgen,
    write_box_grasps,
    write_box_pad_jaw,
    write_plugin,
)

MASS, MU, G = 0.5, 0.33, 9.81
F_STAR = MASS * G / (2 * MU)
SHORT = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0, "log_period": 0.02}


def test_the_held_back_description_reads_its_model():
    hand = load_hand(str(HELD_BACK))
    assert hand.name == "urdf_jaw"
    assert hand.finger_travel == pytest.approx(0.035)
    assert hand.max_force == pytest.approx(120.0)
    np.testing.assert_allclose(hand.signs(), [1.0, 1.0])
    expected = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0.124], [0, 0, 0, 1]], float)
    np.testing.assert_allclose(hand.X_HG, expected, atol=1e-9)
    np.testing.assert_allclose(hand.approach_direction_H(), [0, 0, 1], atol=1e-12)


def test_a_urdf_finger_without_a_transmission_is_refused_naming_the_field(tmp_path):
    """Drake's URDF parser makes an actuator only from a <transmission>: without one the
    finger could not squeeze (the scene used to fail with "JointIndex(0) is not in list")."""
    text = HELD_BACK_MODEL.read_text()
    start, end = text.index("  <transmission"), text.index("</robot>")
    (tmp_path / "urdf_jaw.urdf").write_text(text[:start] + text[end:])
    (tmp_path / "urdf_jaw.yaml").write_text(HELD_BACK.read_text())
    with pytest.raises(GraspInputError, match=r"fingers\[0\]\.joint: .*no actuator.*transmission"):
        load_hand(str(tmp_path / "urdf_jaw.yaml"))


def test_compliant_hydroelastic_pads_are_read_from_the_model(tmp_path):
    """Pads declared drake:compliant_hydroelastic make the hand's pads hydroelastic (the scene
    then makes the object rigid hydroelastic); pads of which only some are is refused."""
    assert not load_hand(str(HELD_BACK)).hydroelastic_pads()
    (tmp_path / "soft").mkdir()
    assert load_hand(write_box_pad_jaw(tmp_path / "soft")).hydroelastic_pads()
    (tmp_path / "mixed").mkdir()
    point = '<drake:proximity_properties><drake:point_contact_stiffness value="2e5"/>'
    mixed = write_box_pad_jaw(
        tmp_path / "mixed", (HYDROELASTIC, point + "</drake:proximity_properties>")
    )
    with pytest.raises(GraspInputError, match=r"fingers\[1\]\.pads: some pads are compliant"):
        load_hand(mixed)


def _bracket(direction: str, approach, closing, factor: float, hand: str = str(HELD_BACK)):
    from drake_grasp import GraspTrial, run_grasp_trial

    z, x = np.asarray(approach, float), np.asarray(closing, float)
    X_OG = np.eye(4)
    X_OG[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return run_grasp_trial(
        GraspTrial(
            hand=hand,
            scene="free",
            mass=MASS,
            friction=MU,
            hand_pose=X_OG.tolist(),
            pose_convention="grasp_centre",
            squeeze_force=factor * F_STAR,
            **SHORT,
        )
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "direction, approach, closing",
    [("+x", (1, 0, 0), (0, 1, 0)), ("-z", (0, 0, -1), (1, 0, 0))],
)
def test_the_held_back_gripper_brackets_the_bound(direction, approach, closing):
    """Held at 1.08 f*, the pads pressing with the squeeze; dropped at 0.90 f* (all six
    directions: benchmarks/RESULTS.md "description_bracket")."""
    held = _bracket(direction, approach, closing, 1.08)
    assert held.status == "ok" and held.held, held.failure_reason
    assert np.mean(held.normal_forces) == pytest.approx(1.08 * F_STAR, rel=0.03)
    assert held.slip < 1e-3
    dropped = _bracket(direction, approach, closing, 0.90)
    assert dropped.status == "ok" and not dropped.held


@pytest.mark.slow
def test_one_box_pad_per_finger_holds_when_hydroelastic(tmp_path):
    """One box pad per finger: under point contact the pair touches at one point and the cube
    pivots out (docs/hands.md, measured: 22 mm of slip at 1.08 f*); declared compliant
    hydroelastic it is a pressure patch, and the bound is bracketed again (from +x)."""
    hand = write_box_pad_jaw(tmp_path)
    held = _bracket("+x", (1, 0, 0), (0, 1, 0), 1.08, hand)
    assert held.status == "ok" and held.held, held.failure_reason
    assert held.slip < 1e-3
    dropped = _bracket("+x", (1, 0, 0), (0, 1, 0), 0.90, hand)
    assert dropped.status == "ok" and not dropped.held


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def _commands(hand: str, box: Path, tag: str, extra: list, run: bool = True) -> list[list[str]]:
    """``run`` on the built-in cube (2 grasps; unless ``run`` is False) and ``label`` of the
    box file (relabelled from the Panda's frame through the grasp frame), with two workers."""
    common = ["--hand", hand, "--workers", "2", "--overwrite", *extra]
    label = ["label", str(box), "--source-hand", "panda", "--out", f"label_{tag}", *common]
    return [["run", "--grasps", "2", "--out", f"run_{tag}", *common], label] if run else [label]


def _check(work: Path, tag: str) -> None:
    if (work / f"run_{tag}").exists():
        run = _rows(work / f"run_{tag}")
        assert [r["status"] for r in run] == ["ok", "ok"], run
        assert [r["held_combined"] for r in run] == ["True", "True"], run
    label = _rows(work / f"label_{tag}")
    assert [(r["status"], r["held_lift"]) for r in label] == [("ok", "True")] * 2, label


RAY = ["--backend", "ray"]
HANDS = {"description": str(HELD_BACK), "robotiq": "robotiq_2f_85", "plugin": PLUGIN_NAME}


@pytest.mark.slow
@pytest.mark.parametrize("tag", ["description"])
def test_run_and_label_in_two_process_workers(tmp_path, tag):
    """(The plug-in in process workers: tests/test_hand_plugins.py, and on Ray below; the
    Robotiq's run and label in two workers: on Ray below, which runs the same commands with
    ``--backend ray --workers 2``, and its process-worker run in benchmarks/end_to_end/
    every_hand.py: one simulating CI test per path keeps the suite's time.)"""
    plugin = write_plugin(tmp_path)
    box = write_box_grasps(tmp_path)
    for args in _commands(HANDS[tag], box, tag, []):
        done = run_cli(args, cwd=tmp_path, pythonpath=plugin)
        assert done.returncode == 0, done.stderr[-2000:]
    _check(tmp_path, tag)
    if tag == "description":
        # GraspGen's JSON: labelled, and its labelled copy written (it used to end in a
        # traceback: "'box.drake.json' is not a name a run writes").
        json_file = write_box_graspgen(tmp_path)
        args = ["label", str(json_file), "--mass", "0.2", "--out", "label_json"]
        args += ["--hand", HANDS[tag], "--source-hand", "panda", "--workers", "2"]
        done = run_cli(args, cwd=tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
        rows = _rows(tmp_path / "label_json")
        assert [(r["status"], r["held_lift"]) for r in rows] == [("ok", "True")] * 2, rows
        copy = json.loads((tmp_path / "label_json" / "box.drake.json").read_text())
        assert (
            copy["grasps"]["transforms"]
            == json.loads(json_file.read_text())["grasps"]["transforms"]
        )


_RAY_DRIVER = """
import json, logging, sys
import ray
from drake_grasp.cli import main
from drake_grasp.pipeline.ray_local import start_local_ray

# One local Ray instance (loopback only) for every command: each --backend ray command joins
# the running instance instead of starting its own.
local = start_local_ray(ray, 2, include_dashboard=False, logging_level=logging.ERROR)
try:
    codes = [main(args) for args in json.loads(sys.argv[1])]
finally:
    local.close()
print(json.dumps(codes))
"""


@pytest.mark.slow
def test_run_and_label_on_ray(tmp_path):
    pytest.importorskip("ray")
    plugin = write_plugin(tmp_path)
    box = write_box_grasps(tmp_path)
    # The plug-in builds the held-back gripper: its label run shows that Ray actors resolve
    # it (its run would simulate the description's physics again).
    commands = [
        c for tag, hand in HANDS.items() for c in _commands(hand, box, tag, RAY, tag != "plugin")
    ]
    env_path = os.pathsep.join((plugin, str(ROOT)))
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(_RAY_DRIVER), json.dumps(commands)],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": env_path},
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [0] * len(commands)
    for tag in HANDS:
        _check(tmp_path, tag)


@pytest.mark.slow
def test_label_without_the_files_convention_exits_1_with_one_line(tmp_path, capsys):
    """The held-back gripper declares no ``acronym`` frame: every grasp of an ACRONYM file is
    refused, and the command says so (it used to exit 0 having labelled nothing)."""
    from drake_grasp.cli import main

    box = write_box_grasps(tmp_path)
    out = tmp_path / "out"
    args = ["label", str(box), "--hand", str(HELD_BACK), "--workers", "1", "--out", str(out)]
    assert main(args) == 1
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(lines) == 1, lines
    assert "every grasp (2/2) refused: the urdf_jaw hand has no pose convention" in lines[0]
    assert "--source-hand" in lines[0]
