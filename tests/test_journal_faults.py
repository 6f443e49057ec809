"""The batch at the edges (issue 20, items 12 and 13): journal lines that are not rows, and a
disk that is full or a file-size limit that is reached while the run writes.

Fault injection: the journal's write is replaced by one that raises OSError(ENOSPC / EFBIG)
(monkeypatch, in-process runs with one worker), a stage of a worker raises EFBIG, and a real
``drake-grasp run`` is started with RLIMIT_FSIZE (``ulimit -f``) below the size of its first
journal row, so that the kernel itself refuses the write.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import subprocess
import sys

import pandas as pd
import pytest

from drake_grasp.cli import EXIT_OUT_OF_SPACE, main
from drake_grasp.pipeline import stages
from drake_grasp.pipeline.config import PipelineConfig
from drake_grasp.pipeline.journal import (
    OutOfSpaceError,
    ResultsJournal,
    is_infrastructure_failure,
)
from drake_grasp.pipeline.run import build_jobs, run_pipeline
from drake_grasp.pipeline.stages import process_grasp

BASE = ["run", "--no-simulation", "--workers", "1"]


def _messages(stderr: str) -> list[str]:
    """The lines of stderr without tqdm's progress bar ("grasps: ..", redrawn with \\r)."""
    lines = stderr.replace("\r", "\n").splitlines()
    return [line for line in lines if line.strip() and not line.startswith("grasps:")]


# ----------------------------------------------------------------------------- item 12


NOT_ROWS = [
    b"\xff\xfe\x00 not utf-8 at all\n",
    b'{"grasp_id": [1, 2], "status": "ok"}\n',  # a list is not an id
    b'{"grasp_id": {"a": 1}, "status": "ok"}\n',
    b'{"grasp_id": true, "status": "ok"}\n',  # a bool would collide with grasp 1
    b'[{"grasp_id": 0, "status": "ok"}]\n',  # valid JSON, not an object
    b'"just a string"\n',
    b"42\n",
    b"null\n",
    b'{"status": "ok"}\n',  # no grasp_id
    b'{"grasp_id": 5}\n',  # no status
    b'{"grasp_id": 6, "status": 3}\n',  # status not a string
    b"[" * 100_000 + b"\n",  # deep enough to exhaust the parser's recursion
    b'{"grasp_id": 7, "sta',  # cut by a crash (the last line, no newline)
]


def test_rows_skip_and_count_every_line_that_is_not_a_row(tmp_path):
    with ResultsJournal(tmp_path) as journal:
        journal.append({"grasp_id": 0, "status": "ok", "x": 1.0})
        journal.append({"grasp_id": "b", "status": "ok", "x": 2.0})
    with open(tmp_path / "journal.jsonl", "ab") as handle:
        handle.write(b"\n   \n")  # blank lines: not counted
        for line in NOT_ROWS:
            handle.write(line)
    with ResultsJournal(tmp_path) as journal:
        rows = journal.rows()
        assert [r["grasp_id"] for r in rows] == [0, "b"]
        assert journal.skipped_lines == len(NOT_ROWS)
        journal.append({"grasp_id": 1, "status": "ok"})  # after the cut line: its own line
        assert [r["grasp_id"] for r in journal.rows()] == [0, "b", 1]
        assert journal.skipped_lines == len(NOT_ROWS)


@pytest.mark.slow
def test_resume_over_a_journal_with_bad_lines_runs_on_and_reports_them(tmp_path, capsys):
    out = tmp_path / "out"
    args = [*BASE, "--out", str(out)]
    assert main([*args, "--grasps", "1"]) == 0
    with open(out / "journal.jsonl", "ab") as handle:
        for line in NOT_ROWS[:5]:
            handle.write(line)
    capsys.readouterr()
    assert main([*args, "--grasps", "2", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "skipped 5 unreadable line(s)" in err
    assert "Traceback" not in err
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["grasp_id"]) == [0, 1]


@pytest.mark.parametrize("content", [b"\xff\xfe", b"{not json", b"[1, 2]"])
def test_a_manifest_that_is_not_one_is_one_line_exit_2(tmp_path, capsys, content):
    out = tmp_path / "out"
    out.mkdir()
    (out / "journal.jsonl").write_text('{"grasp_id": 0, "status": "ok"}\n')
    (out / "run.json").write_bytes(content)
    capsys.readouterr()
    assert main([*BASE, "--out", str(out), "--grasps", "1", "--resume"]) == 2
    err = _messages(capsys.readouterr().err)
    assert len(err) == 1 and "run.json is not a drake-grasp manifest" in err[0], err


# ----------------------------------------------------------------------------- item 13


class _FullDiskHandle:
    """A journal file handle whose every write fails with ``code``."""

    def __init__(self, path, code):
        self._file = open(path, "a")
        self.code = code

    def write(self, text):
        raise OSError(self.code, os.strerror(self.code))

    def flush(self):
        self._file.flush()

    def fileno(self):
        return self._file.fileno()

    def close(self):
        self._file.close()


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EFBIG])
def test_append_on_a_full_disk_raises_out_of_space_and_keeps_the_journal_readable(tmp_path, code):
    with ResultsJournal(tmp_path) as journal:
        journal.append({"grasp_id": 0, "status": "ok"})
        journal._handle = _FullDiskHandle(journal.path, code)
        with pytest.raises(OutOfSpaceError, match=r"out of space writing .*journal\.jsonl"):
            journal.append({"grasp_id": 1, "status": "ok"})
        assert journal._handle is None  # dropped: the next append reopens and checks the end
        journal.append({"grasp_id": 2, "status": "ok"})
        assert [r["grasp_id"] for r in journal.rows()] == [0, 2]


@pytest.mark.slow
def test_cli_out_of_space_is_one_line_with_the_resume_command(tmp_path, capsys, monkeypatch):
    code = errno.ENOSPC
    out = tmp_path / "out"
    args = [*BASE, "--out", str(out), "--grasps", "3"]
    real_append = ResultsJournal.append
    written = []

    def append(self, row):
        if len(written) == 1:  # the second row finds the disk full
            self._handle = _FullDiskHandle(self.path, code)
        real_append(self, row)
        written.append(row["grasp_id"])

    monkeypatch.setattr(ResultsJournal, "append", append)
    capsys.readouterr()
    assert main(args) == EXIT_OUT_OF_SPACE
    err = _messages(capsys.readouterr().err)
    assert len(err) == 1, err
    (line,) = err
    assert "out of space writing" in line and "infrastructure failure" in line
    assert f"[Errno {code}]" in line
    assert line.endswith(
        f"drake-grasp run --no-simulation --workers 1 --out {out} --grasps 3 --resume"
    )
    monkeypatch.undo()
    # The resume command finishes the run: grasp 0 kept, 1 and 2 run.
    assert main([*args, "--resume"]) == 0
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["grasp_id"]) == [0, 1, 2]
    assert (table["status"] == "ok").all()


def _efbig_stage(state):
    raise OSError(errno.EFBIG, os.strerror(errno.EFBIG), "replay/initial.html")


def test_efbig_in_a_stage_is_out_of_space_not_a_grasp_failure(monkeypatch):
    first = stages.STAGES[0]
    monkeypatch.setattr(stages, "STAGES", (first, ("replay", _efbig_stage)))
    config = PipelineConfig.from_mapping(
        {"run": {"grasps": 1, "simulate": False}, "source": {"policy": "standin"}}
    )
    row = process_grasp(build_jobs(config)[0], config)
    assert row["status"].startswith("out of space writing "), row["status"]
    assert "[Errno 27]" in row["status"] and "replay/initial.html" in row["status"]
    assert is_infrastructure_failure(row["status"])


def efbig_on_grasp_1(job, config, replay_dir):
    """A worker's work function: grasp 1's write hits the file-size limit (module level, so a
    spawned worker imports it)."""
    if job.grasp_id == 1 and not os.environ.get("DRAKE_GRASP_TEST_ROOM"):
        raise OSError(errno.EFBIG, os.strerror(errno.EFBIG), "big.bin")
    return process_grasp(job, config, replay_dir)


@pytest.mark.slow
def test_efbig_in_a_worker_stops_the_run_and_resume_reruns_that_grasp(tmp_path):
    config = PipelineConfig.from_mapping(
        {
            "run": {"grasps": 3, "simulate": False, "out": str(tmp_path), "workers": 2},
            "source": {"policy": "standin"},
        }
    )
    with pytest.raises(OutOfSpaceError, match=r"grasp 1: out of space writing big.bin"):
        run_pipeline(config, work=efbig_on_grasp_1)
    lines = [json.loads(x) for x in (tmp_path / "journal.jsonl").read_text().splitlines()]
    failed = [r for r in lines if r["grasp_id"] == 1]
    assert failed and failed[-1]["status"].startswith("out of space")
    assert is_infrastructure_failure(failed[-1]["status"])
    os.environ["DRAKE_GRASP_TEST_ROOM"] = "1"  # room again (inherited by spawned workers)
    try:
        config.run.resume = True
        table = run_pipeline(config, work=efbig_on_grasp_1)
    finally:
        del os.environ["DRAKE_GRASP_TEST_ROOM"]
    assert sorted(table["grasp_id"]) == [0, 1, 2]
    assert (table["status"] == "ok").all()


@pytest.mark.slow
def test_a_real_file_size_limit_ends_the_cli_with_one_line(tmp_path):
    """``ulimit -f``: the kernel refuses the first journal row (EFBIG; Python ignores
    SIGXFSZ), in a real ``drake-grasp run``."""
    out = tmp_path / "out"
    limit = 2048  # bytes: the manifest fits, a results row (about 6 kB) does not

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    command = [sys.executable, "-m", "drake_grasp.cli", *BASE, "--out", str(out), "--grasps", "1"]
    done = subprocess.run(
        command, preexec_fn=small_files, capture_output=True, text=True, timeout=300
    )
    err = _messages(done.stderr)
    assert done.returncode == EXIT_OUT_OF_SPACE, done.stderr
    assert "Traceback" not in done.stderr
    assert len(err) == 1 and "[Errno 27] File too large" in err[0], err
    assert err[0].endswith("--resume")
    journal = out / "journal.jsonl"
    assert not journal.exists() or journal.stat().st_size <= limit
    done = subprocess.run([*command, "--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    table = pd.read_parquet(out / "results.parquet")
    assert sorted(table["grasp_id"]) == [0]
