"""The durable results store of a batch: an append-only journal plus the run's manifest.

Layout of an output folder ``DIR``::

    DIR/journal.jsonl   one JSON object per finished grasp, appended, flushed and fsync'ed as
                        soon as the row arrives (the source of truth)
    DIR/run.json        the run's manifest: the settings that decide its rows (seed, source,
                        object, hand, ...), written to a temporary file and renamed
    DIR/results.parquet, results.csv, summary.md, figures/ ...
                        rebuilt from the journal (:meth:`ResultsJournal.rows`) at the end of a
                        run, also after an interruption

A crash (SIGKILL, power loss) can only cut the line being written; :meth:`ResultsJournal.rows`
skips, and counts, a line that is not a results row (cut, not UTF-8, not JSON, not an object
with a ``grasp_id`` and a ``status``), so what was on disk before stays readable. When a grasp
has several rows (a ``--resume`` re-ran an infrastructure failure) the last one wins.

A full disk (ENOSPC), an exhausted quota (EDQUOT) or the file-size limit (EFBIG) while the run
writes is an infrastructure failure (:class:`OutOfSpaceError`), never a grasp's result: a
grasp whose worker could not write gets ``status = "out of space writing ..."``, which
``--resume`` runs again.

Statuses: ``"ok"``, a grasp failure ``"<stage> failed: ..."`` (kept by ``--resume``), or an
infrastructure failure (:data:`INFRASTRUCTURE_STATUSES`: ``"worker died: ..."``,
``"interrupted: ..."``, ``"out of space ..."``) that ``--resume`` runs again.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import math
import os
import shutil
from dataclasses import asdict
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError

JOURNAL = "journal.jsonl"
MANIFEST = "run.json"

#: Status prefixes of rows that failed for an infrastructure reason; ``--resume`` re-runs them.
#: (``"worker failed"`` is what versions before the journal wrote for a dead worker.)
INFRASTRUCTURE_STATUSES = ("worker died", "interrupted", "worker failed", "out of space")

#: The errors of a write that ran out of room: a full disk, a full quota, the file-size limit.
OUT_OF_SPACE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)

#: The settings that decide a run's rows: a ``--resume`` must agree on all of them (or be
#: forced). The number of grasps, workers, backend and output folder may change.
IDENTITY_FIELDS = (
    "seed",
    "source",
    "object",
    "hand",
    "scale",
    "mass",
    "friction",
    "torsional_friction",
    "simulate",
    "safety_margin",
    "cone",
    "edges",
    "objective",
    "edge_sweep",
    "position_controller",
    "force_only_model",
    "combined_model",
    "centre_on_com",
    "position_options",
    "regrasp_options",
    "trial_time_step",
    "trial_lift_duration",
    "trial_hold_duration",
    "trial_log_period",
    "trial_options",
)

#: Files and folders a run writes into its folder (what ``--overwrite`` removes; nothing else
#: in the folder is touched).
RUN_OUTPUTS = (
    JOURNAL,
    MANIFEST,
    "results.parquet",
    "results.csv",
    "summary.md",
    "config.txt",
    "replay.html",
    "figures",
    "replay",
)


class ResultsExistError(GraspInputError):
    """The output folder already holds results and neither resume nor overwrite was asked."""


class ResumeMismatchError(GraspInputError):
    """``--resume`` with settings that differ from those the stored results were made with."""


class FolderBusyError(GraspInputError):
    """Another run is writing into the same output folder."""


class OutOfSpaceError(RuntimeError):
    """A run could not write its results: the disk or quota is full, or a file reached the
    size limit (``ulimit -f``). An infrastructure failure: the rows written so far stay in
    the journal, and ``--resume`` runs the other grasps once there is room.

    Attributes:
        path: the file being written, when known.
    """

    def __init__(self, message: str, path=None):
        super().__init__(message)
        self.path = path


def is_out_of_space(exc: BaseException | None) -> bool:
    """True for an OSError with errno ENOSPC, EDQUOT or EFBIG, also as the cause or context
    of another exception (a library that wraps the OSError it met)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, OutOfSpaceError):
            return True
        if isinstance(exc, OSError) and exc.errno in OUT_OF_SPACE_ERRNOS:
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def out_of_space_message(exc: BaseException, path=None) -> str:
    """``"out of space writing PATH ([Errno 28] No space left on device)"``."""
    while not isinstance(exc, OSError) and (exc.__cause__ or exc.__context__) is not None:
        exc = exc.__cause__ or exc.__context__
    where = path if path is not None else getattr(exc, "filename", None)
    reason = (
        f"[Errno {exc.errno}] {exc.strerror}" if isinstance(exc, OSError) and exc.strerror else exc
    )
    return f"out of space writing {where} ({reason})" if where else f"out of space ({reason})"


def is_infrastructure_failure(status) -> bool:
    """True for a row that failed for a reason outside the grasp (its worker died, the run was
    interrupted): ``--resume`` runs such grasps again."""
    return isinstance(status, str) and status.startswith(INFRASTRUCTURE_STATUSES)


def _plain(value):
    """JSON for numpy scalars and arrays (rows are meant to hold plain numbers already)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"a results row holds a {type(value).__name__}, which is not a plain value")


def _file_digest(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def run_identity(config) -> dict:
    """The manifest entries of ``config`` (a :class:`PipelineConfig`) that a resume must match.

    ``source`` names where the grasps come from: the stand-in sampler, a contacts / poses
    file or a policy's ONNX file (``"learned"``: the shipped one) by its resolved path and the
    SHA-256 of its content."""
    settings = config.flat_settings()
    files = config.source
    if files.contacts_file:
        source = {
            "kind": "contacts",
            "path": str(Path(files.contacts_file).resolve()),
            "sha256": _file_digest(files.contacts_file),
        }
    elif files.poses_file:
        source = {
            "kind": "poses",
            "path": str(Path(files.poses_file).resolve()),
            "sha256": _file_digest(files.poses_file),
        }
    elif config.initial_policy:
        from drake_grasp.learning.policy import shipped_policy_path

        policy = config.initial_policy
        path = shipped_policy_path() if policy == "learned" else Path(policy)
        source = {
            "kind": "policy",
            "name": str(policy),
            "path": str(Path(path).resolve()),
            "sha256": _file_digest(path),
        }
    else:
        source = {"kind": "standin"}
    settings["source"] = source
    settings["trial_options"] = {
        k: v for k, v in settings.get("trial_options", {}).items() if k != "meshcat"
    }
    identity = {name: settings.get(name) for name in IDENTITY_FIELDS}
    # JSON round trip so that tuples compare equal to the lists read back from run.json.
    return json.loads(json.dumps(identity, default=_plain))


def _describe(value) -> str:
    if isinstance(value, dict) and value.get("kind") in ("contacts", "poses"):
        return f"{value['kind']} file {value['path']}"
    if isinstance(value, dict) and value.get("kind") == "standin":
        return "the stand-in sampler"
    if isinstance(value, dict) and value.get("kind") == "policy":
        return f"policy {value.get('path', value.get('name'))}"
    return repr(value)


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
    except BaseException:
        tmp.unlink(missing_ok=True)  # no half-written file left behind (a full disk)
        raise
    os.replace(tmp, path)


class ResultsJournal:
    """The results of one output folder: append rows as they finish, read them back.

    Opening takes an exclusive lock on ``DIR/.lock`` (another run into the same folder is
    refused with :class:`FolderBusyError`); :meth:`close` releases it.
    """

    def __init__(self, out):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.path = self.out / JOURNAL
        self._lock = open(self.out / ".lock", "a")
        try:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise FolderBusyError(f"another drake-grasp run is writing into {self.out}") from None
        self._handle = None
        #: Lines of the journal that :meth:`rows` skipped on its last read (not rows).
        self.skipped_lines = 0

    # -- state of the folder

    def holds_results(self) -> bool:
        """True when the folder has results of an earlier run (journal or results table)."""
        return self.path.exists() or (self.out / "results.parquet").exists()

    def manifest(self) -> dict | None:
        """The stored ``run.json``, None when there is none; GraspInputError when it is not a
        manifest (not UTF-8, not JSON, not an object)."""
        path = self.out / MANIFEST
        if not path.exists():
            return None
        try:
            manifest = json.loads(path.read_bytes().decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise GraspInputError(f"{path} is not a drake-grasp manifest: {exc}") from exc
        if not isinstance(manifest, dict):
            raise GraspInputError(f"{path} is not a drake-grasp manifest: not a JSON object")
        return manifest

    def write_manifest(self, config, backend: str, history: list | None = None) -> None:
        """Store the run's settings beside its results (``run.json``, written then renamed)."""
        manifest = {
            "identity": run_identity(config),
            "settings": json.loads(json.dumps(asdict(config), default=_plain)),
            "backend": backend,
            "history": history or [],
        }
        _write_atomically(self.out / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True))

    def write_manifest_data(self, manifest: dict) -> None:
        """Store a manifest built elsewhere (``drake-grasp label``'s), written then renamed."""
        text = json.dumps(manifest, indent=1, sort_keys=True, default=_plain)
        _write_atomically(self.out / MANIFEST, text)

    def check_resume(self, config) -> list[str]:
        """The differences between ``config`` and the stored manifest, one line each ("seed:
        stored 0, now 1"); empty when they agree or when there is no manifest."""
        manifest = self.manifest()
        if manifest is None:
            return []
        stored, now = manifest.get("identity", {}), run_identity(config)
        return [
            f"{name}: stored {_describe(stored.get(name))}, now {_describe(now.get(name))}"
            for name in IDENTITY_FIELDS
            if stored.get(name) != now.get(name)
        ]

    def clear(self) -> None:
        """Remove what earlier runs wrote here (:data:`RUN_OUTPUTS`); other files stay."""
        self._close_handle()
        for name in RUN_OUTPUTS:
            path = self.out / name
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()

    # -- rows

    def append(self, row: dict) -> None:
        """Write one finished row: one line, flushed and fsync'ed before returning."""
        if self._handle is None:
            cut = _ends_without_newline(self.path)
            self._handle = open(self.path, "a")
            if cut:  # a line cut by a crash: end it, so that it stays one unreadable line
                self._handle.write("\n")
        line = json.dumps(row, default=_plain, allow_nan=True)
        try:
            self._handle.write(line + "\n")
            self._handle.flush()
            os.fsync(self._handle.fileno())
        except OSError as exc:
            if not is_out_of_space(exc):
                raise
            # Drop the handle (and the unwritten rest of its buffer): a line cut here is
            # ended by the next append's newline, and skipped by rows().
            handle, self._handle = self._handle, None
            with contextlib.suppress(OSError):
                handle.close()
            raise OutOfSpaceError(out_of_space_message(exc, self.path), self.path) from exc

    def rows(self) -> list[dict]:
        """Every grasp's last row, in the order grasps first appear in the journal.

        A line that is not a results row is skipped and counted in :attr:`skipped_lines`:
        one cut by a crash while it was written, one that is not UTF-8 or not JSON, and a
        JSON value that is not an object with a ``grasp_id`` (a string or a number) and a
        string ``status``. Blank lines are not counted."""
        latest: dict = {}
        self.skipped_lines = 0
        if self.path.exists():
            with open(self.path, "rb") as handle:
                for line in handle:
                    row = _parse_row(line)
                    if row is None:
                        self.skipped_lines += bool(line.strip())
                        continue
                    latest[grasp_key(row["grasp_id"])] = row
        return list(latest.values())

    def import_rows(self, rows: list[dict]) -> None:
        """Seed an empty journal with rows of a results table written before the journal
        existed (a ``--resume`` of such a folder)."""
        for row in rows:
            self.append(row)

    def _close_handle(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def close(self) -> None:
        self._close_handle()
        if not self._lock.closed:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_UN)
            self._lock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _parse_row(line: bytes) -> dict | None:
    """One journal line as a results row, or None when it is not one (see
    :meth:`ResultsJournal.rows`)."""
    try:
        row = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):  # JSONDecodeError is a ValueError
        return None
    if not isinstance(row, dict) or not isinstance(row.get("status"), str):
        return None
    grasp_id = row.get("grasp_id")
    if isinstance(grasp_id, bool) or not isinstance(grasp_id, str | int | float):
        return None
    return row


def _ends_without_newline(path: Path) -> bool:
    try:
        with open(path, "rb") as handle:
            handle.seek(0, os.SEEK_END)
            if handle.tell() == 0:
                return False
            handle.seek(-1, os.SEEK_END)
            return handle.read(1) != b"\n"
    except FileNotFoundError:
        return False


def grasp_key(grasp_id):
    """Grasp ids compare by value: 3, 3.0 and np.int64(3) are one grasp; strings are strings."""
    if isinstance(grasp_id, np.integer):
        return int(grasp_id)
    if isinstance(grasp_id, float | np.floating) and math.isfinite(grasp_id):
        if float(grasp_id).is_integer():
            return int(grasp_id)
    return grasp_id


def write_table(frame, out: Path) -> None:
    """``results.parquet`` and ``results.csv`` from ``frame``, each written then renamed."""
    for name, write in (
        ("results.parquet", lambda p: frame.to_parquet(p, index=False)),
        ("results.csv", lambda p: frame.to_csv(p, index=False)),
    ):
        target = out / name
        tmp = target.with_name(f".{name}.tmp-{os.getpid()}")
        try:
            write(tmp)
        except BaseException:
            tmp.unlink(missing_ok=True)  # no half-written file left behind (a full disk)
            raise
        os.replace(tmp, target)


__all__ = [
    "INFRASTRUCTURE_STATUSES",
    "OUT_OF_SPACE_ERRNOS",
    "FolderBusyError",
    "OutOfSpaceError",
    "ResultsExistError",
    "ResultsJournal",
    "ResumeMismatchError",
    "grasp_key",
    "is_infrastructure_failure",
    "is_out_of_space",
    "out_of_space_message",
    "run_identity",
    "write_table",
]
