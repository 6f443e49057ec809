"""Issue 9, items 3, 4, 5 (PipelineConfig), 6 and 7: refusals before any work, one-line CLI
errors with exit 2, physically inconsistent contacts as failure rows. No simulation runs
here (a squeeze above the limit is refused before simulating)."""

from __future__ import annotations

import pandas as pd
import pytest

from drake_grasp import Box, GraspTrial, run_grasp_trial
from drake_grasp.cli import main
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.surface_check import check_contacts_on_surface
from drake_grasp.pipeline.config import MAX_GRASPS, PipelineConfig

HEADER = "grasp_id,finger,px,py,pz,nx,ny,nz,normal_force\n"
GOOD = ["g,0,0.003,0.025,0.0,0,1,0,70\n", "g,1,-0.003,-0.025,0.002,0,-1,0,71\n"]


def _run(tmp_path, *flags):
    return main(["run", *flags, "--no-simulation", "--workers", "1"])


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    return err


# ------------------------------------------------------------------ item 3: squeeze limit


def test_squeeze_above_the_hand_limit_is_refused_before_simulating():
    # The parallel jaw's finger actuators are limited to 200 N (models/parallel_jaw_gripper.sdf).
    with pytest.raises(GraspInputError, match="200 N"):
        run_grasp_trial(GraspTrial(squeeze_force=500.0))


def test_poses_file_with_a_squeeze_above_the_limit_exits_2(tmp_path, capsys):
    identity = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    columns = ["grasp_id", *[f"m{i}{j}" for i in range(4) for j in range(4)], "squeeze_force"]
    path = tmp_path / "poses.csv"
    pd.DataFrame([[0, *identity, 100.0], [1, *identity, 500.0]], columns=columns).to_csv(
        path, index=False
    )
    assert _run(tmp_path, "--poses", str(path), "--out", str(tmp_path / "o")) == 2
    err = _one_line_error(capsys)
    assert "row 2" in err and "squeeze_force 500 N" in err and "200 N" in err


# ------------------------------------------------------------------ item 4: contacts


def test_contacts_off_the_surface_or_with_inward_normals_are_named():
    cube = Box(0.05)
    check_contacts_on_surface(cube, [[0.003, 0.025, 0], [0, -0.025, 0]], [[0, 1, 0], [0, -1, 0]])
    # An edge contact may carry either face's normal.
    check_contacts_on_surface(cube, [[0.025, 0.025, 0]], [[1, 0, 0]])
    with pytest.raises(GraspInputError, match=r"contact 0 .* inward"):
        check_contacts_on_surface(cube, [[0, 0.025, 0]], [[0, -1, 0]])
    with pytest.raises(GraspInputError, match=r"contact 1 .* 15 mm outside"):
        check_contacts_on_surface(cube, [[0, 0.025, 0], [0, 0, 0.04]], [[0, 1, 0], [0, 0, 1]])
    with pytest.raises(GraspInputError, match="25 mm inside"):
        check_contacts_on_surface(cube, [[0, 0, 0]], [[0, 0, 1]])


@pytest.mark.slow
def test_inconsistent_contacts_become_failure_rows(tmp_path, capsys):
    path = tmp_path / "contacts.csv"
    inward = "h,0,0.0,0.025,0.0,0,-1,0,70\n", "h,1,0.0,-0.025,0.0,0,1,0,70\n"
    path.write_text(HEADER + "".join(GOOD) + "".join(inward))
    out = tmp_path / "o"
    assert _run(tmp_path, "--contacts", str(path), "--out", str(out)) == 0
    table = pd.read_parquet(out / "results.parquet").set_index("grasp_id")
    assert table.loc["g", "status"] == "ok"
    assert "inward" in table.loc["h", "status"]  # was "ok"


def test_nan_finger_id_is_a_file_error(tmp_path, capsys):
    path = tmp_path / "contacts.csv"
    path.write_text(HEADER + GOOD[0] + "g,,-0.003,-0.025,0.002,0,-1,0,71\n")
    assert _run(tmp_path, "--contacts", str(path), "--out", str(tmp_path / "o")) == 2
    assert "row 2: column 'finger' is missing" in _one_line_error(capsys)


def test_an_extra_field_is_named_as_such(tmp_path, capsys):
    path = tmp_path / "contacts.csv"
    path.write_text(HEADER + GOOD[0].replace(",70\n", ",70,5\n") + GOOD[1])
    assert _run(tmp_path, "--contacts", str(path), "--out", str(tmp_path / "o")) == 2
    err = _one_line_error(capsys)
    assert "row 1: 10 fields, but the header has 9" in err  # was "row 2 normal_force NaN"


# ------------------------------------------------------------------ items 5 and 7: config


@pytest.mark.parametrize(
    ("section", "field", "value", "message"),
    [
        ("run", "mass", -2.0, "mass"),
        ("force", "safety_margin", -1.0, "safety_margin"),  # passed before
        ("run", "friction", -1.0, "friction"),  # failed every row before
        ("force", "objective", "bogus", "objective"),  # failed every row before
        ("force", "edges", 2, "edges"),
        ("position", "controller", "x", "position_controller"),
        ("trial", "options", {"bogus": 1}, r"trial\.options has unknown fields \['bogus'\]"),
        ("trial", "regrasp", {"lift": 1}, r"trial\.regrasp has unknown fields \['lift'\]"),
        ("position", "options", {"gain": 1}, r"position\.options has unknown fields \['gain'\]"),
        ("run", "grasps", 10**12, "1,000,000"),  # 1.4 GB of jobs before any work
        ("run", "workers", 0, "workers"),
        ("run", "out", "", "out"),
    ],
)
def test_every_pipeline_field_is_checked_up_front(section, field, value, message):
    with pytest.raises(GraspInputError, match=message):
        PipelineConfig.from_mapping({section: {field: value}})
    assert MAX_GRASPS == 1_000_000


def test_more_workers_than_cpus_is_refused(tmp_path, capsys):
    assert main(["run", "--workers", "1000", "--no-simulation", "--out", str(tmp_path)]) == 2
    assert "1000 exceeds this machine's" in _one_line_error(capsys)


# ------------------------------------------------------------------ item 6: CLI files


def test_unwritable_or_empty_out_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert _run(tmp_path, "--grasps", "1", "--out", str(blocker / "sub")) == 2
    assert "cannot write to --out" in _one_line_error(capsys)
    assert _run(tmp_path, "--grasps", "1", "--out", "") == 2  # exit 0, nothing written before
    assert "out" in _one_line_error(capsys)


@pytest.mark.parametrize("content", ["garbage", "foreign"])
def test_resume_from_a_corrupt_or_foreign_table_exits_2(tmp_path, capsys, content):
    out = tmp_path / "o"
    out.mkdir()
    if content == "garbage":
        (out / "results.parquet").write_text("not parquet")
    else:
        pd.DataFrame({"a": [1]}).to_parquet(out / "results.parquet")
    assert _run(tmp_path, "--grasps", "1", "--out", str(out), "--resume") == 2
    assert "cannot resume from" in _one_line_error(capsys)


@pytest.mark.parametrize("text", ["squeeze_force: [1, 2\n  bad: : :\n", "not: a: valid\n"])
def test_trial_with_malformed_yaml_exits_2_in_one_line(tmp_path, capsys, text):
    config = tmp_path / "bad.yaml"
    config.write_text(text)
    assert main(["trial", "--config", str(config), "--out", str(tmp_path / "t")]) == 2
    assert "cannot read" in _one_line_error(capsys)
