"""Tests for the drake-grasp command line (drake_grasp.cli)."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from drake_grasp.cli import build_parser, main


@pytest.mark.slow
def test_help_is_instant_and_lists_the_subcommands():
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "drake_grasp.cli", "--help"], capture_output=True, text=True
    )
    elapsed = time.perf_counter() - start
    assert out.returncode == 0
    assert "{demo,run,trial,train,label}" in out.stdout
    # No numpy/pandas/pydrake at import: well under the ~1 s pydrake import alone.
    code = (
        "import sys, drake_grasp.cli; "
        "print(sorted(m for m in ('numpy', 'pandas', 'pydrake') if m in sys.modules))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert loaded.stdout.strip() == "[]"
    assert elapsed < 5.0


def test_run_flags_and_defaults():
    args = build_parser().parse_args(["run"])
    assert (args.grasps, args.seed, args.object, args.resume, args.meshcat) == (
        20,
        0,
        "cube",
        False,
        False,
    )
    args = build_parser().parse_args(
        "run --grasps 7 --seed 3 --object hexagonal_prism --out x --workers 2 --resume "
        "--meshcat".split()
    )
    assert (args.grasps, args.seed, args.object, args.out, args.workers) == (
        7,
        3,
        "hexagonal_prism",
        "x",
        2,
    )
    assert args.resume and args.meshcat
    for bad in (["run", "--grasps", "0"], ["run", "--friction", "-1"], ["run", "--seed", "-1"]):
        with pytest.raises(SystemExit):
            build_parser().parse_args(bad)


def test_run_unknown_object_or_hand_exits_2_naming_it(tmp_path, capsys):
    for flag, name in (("--object", "sphere"), ("--hand", "claw")):
        code = main(["run", flag, name, "--out", str(tmp_path / name), "--no-simulation"])
        assert code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and name in err[0]


def test_no_command_prints_help(capsys):
    assert main([]) == 1
    assert "demo" in capsys.readouterr().out


def test_demo_prints_the_bound_and_table_41(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "closed form m g / (2 mu) = 29.727 N per finger" in out
    assert out.count("| exact |") == 2


@pytest.mark.slow
def test_run_without_simulation_writes_the_outputs(tmp_path, capsys):
    code = main(
        ["run", "--grasps", "2", "--workers", "1", "--out", str(tmp_path), "--no-simulation"]
    )
    assert code == 0
    assert "2/2 grasps ok" in capsys.readouterr().out
    table = pd.read_csv(tmp_path / "results.csv")
    assert list(table["grasp_id"]) == [0, 1]
    assert (tmp_path / "summary.md").is_file() and (tmp_path / "figures").is_dir()


@pytest.mark.slow
def test_run_with_a_contacts_file(tmp_path, capsys):
    rows = [
        ("g", 0, [0.003, 0.025, 0.0], [0, 1, 0], 70.0),
        ("g", 1, [-0.003, -0.025, 0.002], [0, -1, 0], 71.0),
    ]
    frame = pd.DataFrame(
        [
            {
                "grasp_id": g,
                "finger": f,
                **dict(zip(("px", "py", "pz"), p)),
                **dict(zip(("nx", "ny", "nz"), n)),
                "normal_force": force,
            }
            for g, f, p, n, force in rows
        ]
    )
    path = tmp_path / "contacts.csv"
    frame.to_csv(path, index=False)
    out_dir = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "--contacts",
                str(path),
                "--workers",
                "1",
                "--out",
                str(out_dir),
                "--no-simulation",
            ]
        )
        == 0
    )
    table = pd.read_parquet(out_dir / "results.parquet")
    assert table["status"].iloc[0] == "ok"
    assert table["normal_force_initial"].iloc[0] == pytest.approx(70.5)
    assert table["moment_residual_optimized"].iloc[0] <= 1e-10
    assert np.isfinite(table["normal_force_combined"].iloc[0])


def test_run_with_a_malformed_file_exits_2_naming_the_row(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text(
        "grasp_id,finger,px,py,pz,nx,ny,nz\n0,0,0,0.025,0,0,1,0\n0,1,0,-0.025,0,0,0,0\n"
    )
    assert (
        main(["run", "--contacts", str(path), "--out", str(tmp_path / "o"), "--no-simulation"]) == 2
    )
    assert "row 2: the normal (nx, ny, nz) has zero length" in capsys.readouterr().err


@pytest.mark.slow
def test_trial_from_yaml_writes_the_report(tmp_path, capsys):
    pytest.importorskip("pydrake.systems.analysis")
    config = tmp_path / "trial.yaml"
    config.write_text(
        "squeeze_force: 45.0\nlift_height: 0.02\nlift_duration: 0.3\nhold_duration: 0.3\n"
    )
    out = tmp_path / "trial"
    code = main(
        ["trial", "--config", str(config), "--pose", "0", "0", "0.002", "0", "--out", str(out)]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "status: ok" in text and "held: True" in text
    for name in ("replay.html", "summary.json", "summary.txt", "logs.csv"):
        assert (out / name).is_file()
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["trial"]["squeeze_force"] == 45.0
    assert summary["trial"]["initial_gripper_pose"] == [0.0, 0.0, 0.002, 0.0]
    # Measured normal force at the hold is the commanded squeeze (both fingers).
    assert summary["normal_forces_N"] == pytest.approx([45.0, 45.0], rel=0.02)


def test_trial_with_a_bad_yaml_exits_2(tmp_path, capsys):
    pytest.importorskip("pydrake")
    config = tmp_path / "bad.yaml"
    config.write_text("squeeze_force: [1, 2]\n")
    assert main(["trial", "--config", str(config), "--out", str(tmp_path / "t")]) == 2
    assert "cannot read" in capsys.readouterr().err
