"""Batches under faults: a killed worker, Ctrl-C, a SIGKILLed main process, an existing
results folder, a resume with other settings, and Ray against worker processes.

Each test that starts processes bounds its own time and ends what it started by pid (the
command's pid and every descendant it had). Runs that do not need physics use
``--no-simulation``; the Ctrl-C tests simulate, because only a grasp that takes seconds shows
whether a stop waits for it.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drake_grasp.cli import main
from drake_grasp.pipeline.config import PipelineConfig
from drake_grasp.pipeline.journal import ResultsJournal
from drake_grasp.pipeline.run import run_pipeline
from drake_grasp.pipeline.stages import process_grasp

CLI = [sys.executable, "-m", "drake_grasp.cli"]
H = 0.025


# ----------------------------------------------------------------------------- helpers


def _children() -> dict[int, list[int]]:
    """pid -> child pids, from /proc."""
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        tree.setdefault(ppid, []).append(int(entry))
    return tree


def _descendants(pid: int) -> list[int]:
    tree, found, todo = _children(), [], [pid]
    while todo:
        for child in tree.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _wait_for(condition, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(step)
    return condition()


def _journal_lines(out: Path) -> int:
    path = out / "journal.jsonl"
    return path.read_text().count("\n") if path.exists() else 0


@contextlib.contextmanager
def _command(args: list[str], log: Path):
    """Start ``drake-grasp ARGS`` in its own session (as a terminal's foreground job is its
    own process group); on exit end it and every descendant seen, by pid."""
    with open(log, "w") as err:
        process = subprocess.Popen(
            CLI + args, stdout=err, stderr=subprocess.STDOUT, start_new_session=True
        )
    seen: set[int] = set()

    def track() -> list[int]:
        now = _descendants(process.pid) if process.poll() is None else []
        seen.update(now)
        return now

    process.track = track
    process.seen = seen
    try:
        yield process
    finally:
        for pid in [process.pid, *sorted(seen)]:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        process.wait(10)


def _contacts_file(path: Path, grasps: dict) -> Path:
    rows = []
    for grasp_id, (positions, normals, force) in grasps.items():
        for finger, (p, n) in enumerate(zip(positions, normals)):
            rows.append(
                {
                    "grasp_id": grasp_id,
                    "finger": finger,
                    **dict(zip(("px", "py", "pz"), p)),
                    **dict(zip(("nx", "ny", "nz"), n)),
                    "normal_force": force,
                }
            )
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


# Work functions for the worker processes (module level, so a spawned worker imports them).
# They kill their own worker with SIGKILL, as the OOM killer or a segfault in Drake would.


def dies_for_a(job, config, replay_dir):
    """Grasp "a" kills its worker every time; grasp "b" the first time only."""
    if job.grasp_id == "a":
        os.kill(os.getpid(), signal.SIGKILL)
    if job.grasp_id == "b":
        marker = Path(os.environ["DRAKE_GRASP_TEST_MARKERS"]) / "b"
        with open(marker, "a") as handle:
            handle.write("attempt\n")
        if marker.read_text().count("attempt") == 1:
            os.kill(os.getpid(), signal.SIGKILL)
    return process_grasp(job, config, replay_dir)


# ----------------------------------------------------------------------------- journal


def test_journal_survives_a_cut_line_and_the_last_row_wins(tmp_path):
    with ResultsJournal(tmp_path) as journal:
        journal.append({"grasp_id": 0, "status": "ok", "x": np.float64(1.5)})
        journal.append({"grasp_id": 1, "status": "interrupted: Ctrl-C", "held": np.bool_(True)})
    with open(tmp_path / "journal.jsonl", "a") as handle:  # a crash in the middle of a write
        handle.write('{"grasp_id": 2, "status": "o')
    with ResultsJournal(tmp_path) as journal:
        journal.append({"grasp_id": 1, "status": "ok", "x": float("nan")})
        rows = journal.rows()
    assert [(r["grasp_id"], r["status"]) for r in rows] == [(0, "ok"), (1, "ok")]
    assert rows[0]["x"] == 1.5 and np.isnan(rows[1]["x"])
    # Another run cannot write into the folder at the same time.
    from drake_grasp.pipeline.journal import FolderBusyError

    with ResultsJournal(tmp_path), pytest.raises(FolderBusyError):
        ResultsJournal(tmp_path)


# ----------------------------------------------------------------------------- faults


@pytest.mark.slow
def test_killed_worker_is_retried_then_recorded_and_resume_reruns_only_it(tmp_path, monkeypatch):
    markers = tmp_path / "markers"
    markers.mkdir()
    monkeypatch.setenv("DRAKE_GRASP_TEST_MARKERS", str(markers))
    good = ([[0.0, H, 0.0], [0.0, -H, 0.0]], [[0, 1, 0], [0, -1, 0]], 80.0)
    # One finger: the residuals need two contacts, a grasp failure (kept by --resume). (Two
    # contacts on one face are no longer one: the position controllers' escape moves one.)
    bad = ([[0.0, H, 0.0]], [[0, 1, 0]], 80.0)
    source = _contacts_file(tmp_path / "contacts.csv", {"a": good, "bad": bad, "b": good})
    out = tmp_path / "out"
    config = PipelineConfig.from_mapping(
        {
            "run": {"out": str(out), "simulate": False, "workers": 2},
            "source": {"contacts_file": str(source)},
        }
    )
    start = time.monotonic()
    first = run_pipeline(config, work=dies_for_a, max_retries=1).set_index("grasp_id")
    assert time.monotonic() - start < 60
    # "a" killed its worker on both attempts; "b" once, then it ran on a fresh worker.
    assert first.loc["a", "status"] == "worker died: killed by SIGKILL (2 attempts)"
    assert (markers / "b").read_text().count("attempt") == 2
    assert first.loc["b", "status"] == "ok"
    assert " failed: GraspInputError: " in first.loc["bad", "status"]
    on_disk = pd.read_parquet(out / "results.parquet").set_index("grasp_id")
    assert on_disk.loc["a", "status"] == first.loc["a", "status"]

    config.run.resume, config.run.workers = True, 1
    second = run_pipeline(config).set_index("grasp_id")
    assert second.loc["a", "status"] == "ok"  # the infrastructure failure ran again
    for kept in ("bad", "b"):  # the grasp failure and the finished grasp did not
        assert second.loc[kept, "status"] == first.loc[kept, "status"]
        assert second.loc[kept, "time_total_s"] == first.loc[kept, "time_total_s"]
    assert sorted(second.index) == ["a", "b", "bad"]


def _stop_test_args(out: Path, grasps: int) -> list[str]:
    return ["run", "--grasps", str(grasps), "--workers", "2", "--out", str(out)]


@pytest.mark.slow
def test_ctrl_c_stops_within_10_s_keeps_rows_and_says_how_to_resume(tmp_path):
    out, log = tmp_path / "out", tmp_path / "log.txt"
    with _command(_stop_test_args(out, 6), log) as run:
        # Wait for the first finished (simulated) grasp; its row must be on disk at once.
        assert _wait_for(lambda: (run.track(), _journal_lines(out))[1] >= 1, 90)
        workers = run.track()
        assert len(workers) >= 2
        start = time.monotonic()
        os.killpg(run.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        run.wait(15)
        elapsed = time.monotonic() - start
        assert elapsed < 10, elapsed
        assert run.returncode == 130
        assert _wait_for(lambda: not any(_alive(p) for p in workers), 3)
    text = log.read_text()
    assert f"resume with: drake-grasp run --grasps 6 --workers 2 --out {out} --resume" in text
    table = pd.read_parquet(out / "results.parquet")
    assert sorted(table["grasp_id"]) == list(range(6))
    finished = table[~table["status"].str.startswith("interrupted")]
    assert len(finished) >= 1 and (finished["status"] == "ok").all()
    assert (table["status"].str.startswith("interrupted") | (table["status"] == "ok")).all()
    assert (table["status"] == "interrupted: Ctrl-C").sum() >= 1  # queued grasps cancelled


@pytest.mark.slow
def test_second_ctrl_c_stops_at_once(tmp_path):
    out, log = tmp_path / "out", tmp_path / "log.txt"
    with _command(_stop_test_args(out, 12), log) as run:
        # Both workers up and inside their simulated grasps (about a second of CPU each).
        assert _wait_for(lambda: len(run.track()) >= 2, 60)
        time.sleep(2.0)
        workers = run.track()
        os.killpg(run.pid, signal.SIGINT)
        time.sleep(0.2)
        start = time.monotonic()
        os.killpg(run.pid, signal.SIGINT)
        run.wait(15)
        elapsed = time.monotonic() - start
        # The first Ctrl-C alone lets the running grasps finish (up to 3 s); the second ends
        # them (their rows say so, below) and the driver exits once the table is written
        # (about 1 s idle; 2.8 s was seen on a loaded machine).
        assert elapsed < 5.0, elapsed
        assert run.returncode == 130
        assert _wait_for(lambda: not any(_alive(p) for p in workers), 3)
    table = pd.read_parquet(out / "results.parquet")
    assert set(table["status"]) <= {"interrupted: Ctrl-C twice", "ok"}
    assert (table["status"] == "interrupted: Ctrl-C twice").sum() >= 2


@pytest.mark.slow
def test_sigkilled_main_process_takes_its_workers_and_keeps_its_rows(tmp_path):
    out, log = tmp_path / "out", tmp_path / "log.txt"
    args = ["run", "--grasps", "60", "--no-simulation", "--out", str(out)]
    with _command([*args, "--workers", "2"], log) as run:
        assert _wait_for(lambda: (run.track(), _journal_lines(out))[1] >= 5, 60)
        workers = run.track()
        os.kill(run.pid, signal.SIGKILL)
        run.wait(5)
        assert len(workers) >= 2
        start = time.monotonic()
        gone = _wait_for(lambda: not any(_alive(p) for p in workers), 5)
        assert gone, [p for p in workers if _alive(p)]
        assert time.monotonic() - start < 3.0
    lines = (out / "journal.jsonl").read_text().splitlines()
    kept = [json.loads(line) for line in lines]  # every line written is whole
    assert 5 <= len(kept) < 60 and all(r["status"] == "ok" for r in kept)
    # --resume (one worker, in this process) runs the rest; nothing runs twice.
    assert main([*args, "--workers", "1", "--resume"]) == 0
    table = pd.read_parquet(out / "results.parquet")
    assert sorted(table["grasp_id"]) == list(range(60)) and (table["status"] == "ok").all()
    rows = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    assert len(rows) == 60
    by_id = {r["grasp_id"]: r for r in kept}
    again = table.set_index("grasp_id")
    assert all(again.loc[i, "time_total_s"] == r["time_total_s"] for i, r in by_id.items())


@pytest.mark.slow
def test_existing_results_need_resume_or_overwrite(tmp_path, capsys):
    out = str(tmp_path / "out")
    base = ["run", "--no-simulation", "--workers", "1", "--out", out]
    assert main([*base, "--grasps", "3"]) == 0
    capsys.readouterr()
    assert main([*base, "--grasps", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "already holds results" in err[0] and "--overwrite" in err[0]
    assert len(pd.read_parquet(tmp_path / "out" / "results.parquet")) == 3  # untouched
    assert main([*base, "--grasps", "1", "--overwrite"]) == 0
    assert len(pd.read_parquet(tmp_path / "out" / "results.parquet")) == 1
    assert len((tmp_path / "out" / "journal.jsonl").read_text().splitlines()) == 1
    # A folder without results (other files only) is fine, and they are left alone.
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert (
        main(["run", "--no-simulation", "--workers", "1", "--grasps", "1", "--out", str(other)])
        == 0
    )
    assert (other / "notes.txt").read_text() == "mine"
    with pytest.raises(SystemExit):
        main([*base, "--resume", "--overwrite"])
    capsys.readouterr()
    assert main([*base, "--address", "auto", "--overwrite"]) == 2
    assert "backend='ray'" in capsys.readouterr().err


@pytest.mark.slow
def test_resume_with_other_settings_exits_2_unless_forced(tmp_path, capsys):
    out = tmp_path / "out"
    base = ["run", "--no-simulation", "--workers", "1", "--out", str(out)]
    assert main([*base, "--grasps", "2", "--seed", "0"]) == 0
    capsys.readouterr()
    for change, named in (
        (["--seed", "1"], "seed: stored 0, now 1"),
        (["--object", "hexagonal_prism"], "object: stored 'cube', now 'hexagonal_prism'"),
        (["--friction", "0.5"], "friction: stored None, now 0.5"),
    ):
        assert main([*base, "--grasps", "3", "--resume", *change]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and named in err[0] and "--force" in err[0], err
    assert len(pd.read_parquet(out / "results.parquet")) == 2
    # Another source: a poses file instead of the default, the shipped learned policy.
    poses = tmp_path / "poses.csv"
    pose = {f"m{i}{j}": float(i == j) for i in range(4) for j in range(4)}
    pd.DataFrame([{"grasp_id": 7, **pose}]).to_csv(poses, index=False)
    assert main([*base, "--poses", str(poses), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "source: stored policy " in err and "policy.onnx, now poses file" in err, err
    # More grasps, same settings: resumes; --force mixes on purpose and says so in run.json.
    assert main([*base, "--grasps", "3", "--resume"]) == 0
    assert main([*base, "--grasps", "4", "--seed", "1", "--resume", "--force"]) == 0
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["grasp_id"]) == [0, 1, 2, 3]
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["identity"]["seed"] == 1
    assert manifest["history"] == [{"forced_resume": ["seed: stored 0, now 1"]}]


# ----------------------------------------------------------------------------- Ray


@pytest.mark.slow
def test_ray_rows_equal_process_rows(tmp_path):
    pytest.importorskip("ray")
    frames = {}
    for backend, workers in (("process", 1), ("ray", 2)):
        run = {"grasps": 4, "seed": 3, "out": str(tmp_path / backend), "simulate": False}
        config = PipelineConfig.from_mapping({"run": {**run, "workers": workers}})
        start = time.monotonic()
        frames[backend] = run_pipeline(config, backend=backend)
        assert time.monotonic() - start < 90
    timing = [
        c
        for c in frames["process"].columns
        if c.startswith(("time_", "real_time_rate")) or c == "cpu_time_s"
    ]
    process, ray_ = (f.drop(columns=timing) for f in (frames["process"], frames["ray"]))
    assert (process["status"] == "ok").all() and len(process) == 4
    pd.testing.assert_frame_equal(process, ray_)
    manifest = json.loads((tmp_path / "ray" / "run.json").read_text())
    assert manifest["backend"] == "ray"


# ----------------------------------------------------------------------------- speed


@pytest.mark.slow
def test_a_reused_scene_gives_the_trial_a_fresh_build_gives():
    from drake_grasp.sim import trial as simulation
    from drake_grasp.trials import run_grasp_trial

    short = {"lift_duration": 0.3, "hold_duration": 0.2, "squeeze_force": 35.0, "reuse_scene": True}
    simulation.clear_scene_cache()
    fresh = run_grasp_trial(simulation.GraspTrial(**short))
    assert len(simulation._SCENES) == 1
    scene = next(iter(simulation._SCENES.values()))
    # Another trial in between leaves its commands and state in the cached scene's systems.
    other = simulation.GraspTrial(
        **{**short, "squeeze_force": 60.0}, initial_gripper_pose=[0.004, 0, 0.003, 0.2]
    )
    run_grasp_trial(other)
    reused = run_grasp_trial(simulation.GraspTrial(**short))
    assert next(iter(simulation._SCENES.values())) is scene  # not rebuilt
    # Without reuse_scene a trial builds its own scene (and leaves the kept one alone).
    run_grasp_trial(simulation.GraspTrial(**{**short, "reuse_scene": False}))
    assert len(simulation._SCENES) == 1
    assert reused.status == fresh.status == "ok" and reused.held == fresh.held
    assert reused.slip == fresh.slip
    np.testing.assert_array_equal(reused.normal_forces, fresh.normal_forces)
    pd.testing.assert_frame_equal(reused.logs, fresh.logs)


@pytest.mark.slow
def test_resume_of_a_folder_written_before_the_journal_imports_its_table(tmp_path, capsys):
    out = tmp_path / "out"
    base = ["run", "--no-simulation", "--workers", "1", "--out", str(out)]
    assert main([*base, "--grasps", "2"]) == 0
    first = pd.read_parquet(out / "results.parquet")
    (out / "journal.jsonl").unlink()  # what an older drake-grasp left: the table only
    (out / "run.json").unlink()
    assert main([*base, "--grasps", "2"]) == 2  # still results: not overwritten
    assert main([*base, "--grasps", "3", "--resume"]) == 0
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["grasp_id"]) == [0, 1, 2]
    assert list(table["time_total_s"].iloc[:2]) == list(first["time_total_s"])  # kept as they were
    assert len((out / "journal.jsonl").read_text().splitlines()) == 3
