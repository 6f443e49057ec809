"""Read the members of a .npz without executing code, pickled object arrays included.

``np.savez`` stores a dict as a 0-d object array, i.e. a pickle. ``np.load(...,
allow_pickle=True)`` on a user's file runs whatever that pickle names; we never do it.
:func:`read_npz` reads each member's .npy header itself (:mod:`numpy.lib.format`); a plain
array is read with ``allow_pickle=False``, an object array with :class:`RestrictedUnpickler`,
whose ``find_class`` admits only the names numpy's own array and scalar pickles use
(:data:`ALLOWED`) plus ``builtins.dict`` / ``builtins.list``, mapped to the objects here
(nothing is imported by name from the file). Anything else is refused with
:class:`~drake_grasp.errors.GraspInputError` naming the file, the member and the global, and
saying how to convert the file into plain arrays.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import numpy as np
from numpy._core import multiarray

from drake_grasp.errors import GraspInputError

#: (module, name) -> object: what a numpy array / scalar pickle (numpy 1 and 2 module names)
#: needs, and the two containers.
ALLOWED = {
    ("numpy._core.multiarray", "_reconstruct"): multiarray._reconstruct,
    ("numpy.core.multiarray", "_reconstruct"): multiarray._reconstruct,
    ("numpy._core.multiarray", "scalar"): multiarray.scalar,
    ("numpy.core.multiarray", "scalar"): multiarray.scalar,
    ("numpy", "ndarray"): np.ndarray,
    ("numpy", "dtype"): np.dtype,
    ("builtins", "dict"): dict,
    ("builtins", "list"): list,
}

#: The conversion a refused file needs (run where the file came from, by its owner).
CONVERSION_HINT = (
    "convert it to plain arrays where it came from (on a file you trust): "
    "d = np.load('IN.npz', allow_pickle=True); np.savez('OUT.npz', **{f'{k}_{s}': "
    "d[k].item()[s] for k in ('pred_grasps_cam', 'scores', 'contact_pts') for s in d[k].item()})"
)


class RefusedPickle(Exception):
    """The pickle names a global outside :data:`ALLOWED`."""


class RestrictedUnpickler(pickle.Unpickler):
    """An Unpickler that resolves only :data:`ALLOWED` globals."""

    def find_class(self, module, name):
        try:
            return ALLOWED[(module, name)]
        except KeyError:
            raise RefusedPickle(f"{module}.{name}") from None


def _read_member(handle, path: Path, member: str):
    version = np.lib.format.read_magic(handle)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(handle)
    elif version in ((2, 0), (3, 0)):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(handle)
    else:  # pragma: no cover - numpy writes only these versions
        raise GraspInputError(f"{str(path)!r}: {member}: unknown .npy version {version}")
    if not dtype.hasobject:
        count = int(np.prod(shape)) if shape else 1
        data = handle.read(count * dtype.itemsize)
        if len(data) != count * dtype.itemsize:
            raise GraspInputError(f"{str(path)!r}: {member}: truncated array data")
        array = np.frombuffer(data, dtype=dtype).copy()
        return array.reshape(shape, order="F" if fortran else "C")
    try:
        return RestrictedUnpickler(handle, encoding="latin1").load()
    except RefusedPickle as exc:
        raise GraspInputError(
            f"{str(path)!r}: {member}: refusing to unpickle {exc} (only numpy arrays and "
            f"dicts/lists of them are read); {CONVERSION_HINT}"
        ) from None
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError) as exc:
        raise GraspInputError(
            f"{str(path)!r}: {member}: unreadable pickled entry ({type(exc).__name__}: {exc}); "
            f"{CONVERSION_HINT}"
        ) from None


def read_npz(path) -> dict:
    """Every member of the .npz at ``path`` (name without ``.npy`` -> value), object members
    through :class:`RestrictedUnpickler` (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise GraspInputError(f"no such file: {str(path)!r}")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise GraspInputError(f"{str(path)!r}: not a .npz archive ({exc})") from exc
    out = {}
    with archive:
        for info in archive.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            with archive.open(info) as handle:
                try:
                    out[name] = _read_member(handle, path, name)
                except GraspInputError:
                    raise
                except (ValueError, OSError, EOFError) as exc:
                    raise GraspInputError(f"{str(path)!r}: {name}: unreadable ({exc})") from exc
    return out


__all__ = ["ALLOWED", "CONVERSION_HINT", "RestrictedUnpickler", "read_npz"]
