"""The durable results store of a batch: an append-only journal plus the run's manifest.

Layout of an output folder ``DIR``::

    DIR/journal.jsonl   one JSON object per finished grasp, appended, flushed and fsync'ed as
                        soon as the row arrives (the source of truth)
    DIR/run.json        the run's manifest: the settings that decide its rows (seed, source,
                        object, hand, ...), written to a temporary file and renamed
    DIR/files.json      the files the runs in this folder wrote (``--overwrite`` removes these
                        and nothing else)
    DIR/.lock           held (flock) while a run writes here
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

Every file here is written through :mod:`drake_grasp.safe_io` (never through a link planted
in the folder; docs/labelling.md, "Threat model"). ``results.csv`` neutralises cells that a
spreadsheet would run as a formula (:func:`drake_grasp.safe_io.csv_safe`); ``results.parquet``
keeps the values.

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
from collections.abc import Callable, Iterable
from dataclasses import asdict
from pathlib import Path, PurePosixPath

import numpy as np

from drake_grasp import safe_io
from drake_grasp.errors import GraspInputError

JOURNAL = "journal.jsonl"
MANIFEST = "run.json"
FILES = "files.json"
LOCK = ".lock"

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

#: Top-level files a run may write into its folder (besides ``<stem>.drake.h5``, the labelled
#: copy, and the figures under ``figures/`` and recordings under ``replay/``): the only names
#: ``files.json`` may list, and what ``--overwrite`` removes from a folder written before
#: ``files.json`` existed.
RUN_OUTPUTS = (
    JOURNAL,
    MANIFEST,
    "results.parquet",
    "results.csv",
    "summary.md",
    "config.txt",
    "replay.html",
)

#: The entries of a folder every run writes (refused when they are links).
JOURNAL_ENTRIES = (LOCK, FILES, *RUN_OUTPUTS)


def is_output_name(name: str) -> bool:
    """True for a name a run may write (:data:`RUN_OUTPUTS`, the labelled copies
    ``<stem>.drake.h5`` (ACRONYM) and ``<stem>.drake.json`` (GraspGen),
    ``figures/<name>.png``, ``replay/<name>.html``): relative, no ``..``, no hidden file."""
    if not isinstance(name, str) or "\\" in name:
        return False
    path = PurePosixPath(name)
    parts = path.parts
    if path.is_absolute() or str(path) != name or any(p in ("", ".", "..") for p in parts):
        return False
    if any(p.startswith(".") for p in parts):
        return False
    if len(parts) == 1:
        return name in RUN_OUTPUTS or name.endswith((".drake.h5", ".drake.json"))
    if len(parts) == 2:
        folder, leaf = parts
        return (folder, PurePosixPath(leaf).suffix) in (("figures", ".png"), ("replay", ".html"))
    return False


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


class ResultsJournal:
    """The results of one output folder: append rows as they finish, read them back.

    Opening refuses a folder that is a link or holds a link at :data:`JOURNAL_ENTRIES` or
    at ``writes`` (the other entries the run will write, ``"figures/confusion.png"``;
    :class:`~drake_grasp.safe_io.UnsafeOutputError`), creates the folder and takes an
    exclusive lock on ``DIR/.lock`` (another run into the same folder is refused with
    :class:`FolderBusyError`); :meth:`close` releases it. Every file written is first
    :meth:`record` ed in ``files.json``.
    """

    def __init__(self, out, writes: Iterable[str] = ()):
        self.out = Path(out)
        safe_io.check_output_folder(self.out, (*JOURNAL_ENTRIES, *writes))
        safe_io.make_folder(self.out, parents=True)
        self.path = self.out / JOURNAL
        self._lock = safe_io.open_lock(self.out / LOCK)
        try:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise FolderBusyError(f"another drake-grasp run is writing into {self.out}") from None
        self._handle = None
        try:
            self._files = self._read_files()
        except BaseException:
            self.close()
            raise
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
            with safe_io.open_read(path) as handle:
                manifest = json.loads(handle.read().decode("utf-8"))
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
        self.record(self.out / MANIFEST)
        safe_io.write_text(self.out / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True))

    def write_manifest_data(self, manifest: dict) -> None:
        """Store a manifest built elsewhere (``drake-grasp label``'s), written then renamed."""
        text = json.dumps(manifest, indent=1, sort_keys=True, default=_plain)
        self.record(self.out / MANIFEST)
        safe_io.write_text(self.out / MANIFEST, text)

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

    # -- the files written here

    def _read_files(self) -> set[str] | None:
        """The names ``files.json`` lists (only :func:`is_output_name` s), None without one."""
        path = self.out / FILES
        if not path.exists():
            return None
        try:
            with safe_io.open_read(path) as handle:
                names = json.loads(handle.read().decode("utf-8")).get("files")
            if not isinstance(names, list):
                raise ValueError("no list of files")
        except (UnicodeDecodeError, ValueError, AttributeError, RecursionError) as exc:
            raise GraspInputError(f"{path} is not a drake-grasp file list: {exc}") from exc
        return {name for name in names if is_output_name(name)}

    def record(self, *paths) -> None:
        """Add ``paths`` (files in this folder, about to be written) to ``files.json``."""
        names = set(self.written())  # a folder from before files.json: its outputs are ours
        for path in paths:
            name = Path(path).relative_to(self.out).as_posix()
            if not is_output_name(name):
                raise ValueError(f"{name!r} is not a name a run writes (journal.is_output_name)")
            names.add(name)
        if self._files is not None and names == self._files:
            return
        self._files = names
        text = json.dumps({"files": sorted(names)}, indent=1)
        safe_io.write_text(self.out / FILES, text + "\n")

    def written(self) -> list[str]:
        """The names ``files.json`` lists (sorted); for a folder with results but without a
        ``files.json`` (written before it existed) the top-level :data:`RUN_OUTPUTS` and
        ``*.drake.h5`` present."""
        if self._files is not None:
            return sorted(self._files)
        if not self.holds_results():
            return []
        legacy = [n for n in RUN_OUTPUTS if (self.out / n).exists()]
        legacy += [p.name for p in self.out.glob("*.drake.h5") if is_output_name(p.name)]
        return sorted(legacy)

    def clear(self) -> None:
        """Remove the files earlier runs wrote here (:meth:`written`: regular files only, never
        through a link), then ``figures/`` and ``replay/`` if that left them empty; every other
        file stays."""
        self._close_handle()
        for name in self.written():
            safe_io.remove_file(self.out / name)
        for folder in ("figures", "replay"):
            with contextlib.suppress(OSError):  # not empty, absent, or not a folder: kept
                if not (self.out / folder).is_symlink():
                    os.rmdir(self.out / folder)
        safe_io.remove_file(self.out / FILES)
        self._files = None

    # -- rows

    def append(self, row: dict) -> None:
        """Write one finished row: one line, flushed and fsync'ed before returning."""
        if self._handle is None:
            self.record(self.path)
            cut = _ends_without_newline(self.path)
            self._handle = safe_io.open_append(self.path)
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
            with safe_io.open_read(self.path) as handle:
                for line in handle:
                    row = _parse_row(line)
                    if row is None:
                        self.skipped_lines += bool(line.strip())
                        continue
                    latest[grasp_key(row["grasp_id"])] = row
        return list(latest.values())

    def replace_rows(self, rows: list[dict]) -> None:
        """Rewrite the journal with ``rows`` only (written then renamed): a forced
        ``--resume`` drops the rows its new settings invalidate."""
        self._close_handle()
        self.record(self.path)
        text = "".join(json.dumps(r, default=_plain, allow_nan=True) + "\n" for r in rows)
        safe_io.write_text(self.path, text)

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
        with safe_io.open_read(path) as handle:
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


def write_table(frame, out: Path, record: Callable | None = None) -> list[Path]:
    """``results.parquet`` and ``results.csv`` (:func:`drake_grasp.safe_io.write_csv`) from
    ``frame``, each written then renamed (:func:`drake_grasp.safe_io.write_file`);
    ``record(path)`` is called before each write (:meth:`ResultsJournal.record`). Returns
    their paths."""
    out = Path(out)
    paths = []
    for name, write in (
        ("results.parquet", lambda p: frame.to_parquet(p, index=False)),
        ("results.csv", lambda p: safe_io.write_csv(frame, p)),
    ):
        if record is not None:
            record(out / name)
        paths.append(safe_io.write_file(out / name, write))
    return paths


__all__ = [
    "FILES",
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
    "is_output_name",
    "out_of_space_message",
    "run_identity",
    "write_table",
]
