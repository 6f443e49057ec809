"""ACRONYM grasp files (.h5): read the grasps, write a copy with our labels added.

Source: NVlabs/acronym (Eppner, Mousavian, Fox, ICRA 2021), ``acronym_tools/acronym.py``
(``load_grasps``, ``load_mesh``). Layout read (h5py)::

    grasps/transforms                            (N, 4, 4)  X_MH: the Panda gripper frame
                                                            in the frame M of the SCALED mesh
    grasps/qualities/flex/object_in_gripper      (N,)       FleX label, 0 or 1 (optional)
    object/file                                  string     the mesh path, relative to the
                                                            dataset's root (--mesh-root)
    object/scale                                 float      mesh units -> metres
    object/mass                                  float      kg (optional)
    object/friction                              float      mu (optional)

The gripper frame is the one of :mod:`drake_grasp.field.grasp_set` (ACRONYM's own), so the
transforms are taken as they are. ``load_mesh`` resolves ``os.path.join(mesh_root_dir,
object/file)`` and applies ``object/scale``; we do the same (``mesh_root``; without it the
file's folder), and a mesh that is not there is an error naming both paths. h5py returns
``object/file`` as bytes for fixed-length strings: decoded as UTF-8.

:func:`write_labelled_copy` copies the input file byte for byte and adds our labels at
``grasps/qualities/drake/<protocol>`` (N,) int8, 1 = held, 0 = not held, -1 = not labelled
(a grasp outside a ``--grasps N`` sample or whose row failed). The input file is never opened
for writing.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.field.grasp_set import GraspSet, ObjectReference, check_transforms, check_vector

TRANSFORMS = "grasps/transforms"
FLEX_LABEL = "grasps/qualities/flex/object_in_gripper"
OBJECT_FILE = "object/file"
OBJECT_SCALE = "object/scale"
OBJECT_MASS = "object/mass"
OBJECT_FRICTION = "object/friction"
#: Where our labels go in the labelled copy: ``grasps/qualities/drake/<protocol>``.
DRAKE_LABELS = "grasps/qualities/drake"
#: The value of a grasp without a label of ours in the labelled copy.
UNLABELLED = -1


def _open(path: Path):
    import h5py

    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise GraspInputError(f"{str(path)!r}: not a readable HDF5 file ({exc})") from exc


def _dataset(h5, path: Path, key: str, required: bool = True):
    import h5py

    if key not in h5:
        if required:
            raise GraspInputError(f"{str(path)!r}: missing key {key!r} (an ACRONYM grasp file)")
        return None
    item = h5[key]
    if not isinstance(item, h5py.Dataset):
        raise GraspInputError(f"{str(path)!r}: {key!r} is a group, expected a dataset")
    return item[()]


def _scalar(value, path: Path, key: str, positive: bool = True) -> float:
    array = np.asarray(value)
    try:
        number = float(array.reshape(-1)[0]) if array.size == 1 else float("nan")
    except (TypeError, ValueError):
        number = float("nan")
    if not np.isfinite(number) or (positive and number <= 0.0):
        raise GraspInputError(f"{str(path)!r}: {key} must be a number > 0, got {value!r}")
    return number


def _text(value, path: Path, key: str) -> str:
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(-1)[0]
    if isinstance(value, bytes | np.bytes_):
        try:
            return bytes(value).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise GraspInputError(f"{str(path)!r}: {key} is not UTF-8 text") from exc
    if isinstance(value, str):
        return value
    raise GraspInputError(f"{str(path)!r}: {key} must be a string, got {value!r}")


def resolve_mesh(path: Path, name: str, mesh_root=None) -> Path:
    """``object/file`` under ``mesh_root`` (default: the h5 file's folder), as ACRONYM's
    ``load_mesh`` joins them; GraspInputError when there is no such file."""
    root = Path(mesh_root) if mesh_root is not None else path.parent
    candidate = Path(name) if Path(name).is_absolute() else root / name
    if not candidate.is_file():
        raise GraspInputError(
            f"{str(path)!r}: {OBJECT_FILE} {name!r} not found under --mesh-root "
            f"{str(root)!r} (looked for {str(candidate)!r})"
        )
    return candidate


def read_acronym(path, mesh_root=None, require_mesh: bool = True) -> GraspSet:
    """The grasps of an ACRONYM .h5 file (module docstring). ``require_mesh=False`` reads
    the grasps when ``object/file`` cannot be resolved (``object.mesh_path`` is then None),
    for a caller that brings its own ``--object``."""
    path = Path(path)
    if not path.is_file():
        raise GraspInputError(f"no such file: {str(path)!r}")
    with _open(path) as h5:
        poses, fixed = check_transforms(_dataset(h5, path, TRANSFORMS), path, TRANSFORMS)
        n = len(poses)
        raw_labels = _dataset(h5, path, FLEX_LABEL, required=False)
        labels = (
            None
            if raw_labels is None
            else check_vector(raw_labels, path, FLEX_LABEL, n, labels=True)
        )
        name = _text(_dataset(h5, path, OBJECT_FILE), path, OBJECT_FILE)
        scale = _scalar(_dataset(h5, path, OBJECT_SCALE), path, OBJECT_SCALE)
        mass = _dataset(h5, path, OBJECT_MASS, required=False)
        friction = _dataset(h5, path, OBJECT_FRICTION, required=False)
        mass = None if mass is None else _scalar(mass, path, OBJECT_MASS)
        friction = None if friction is None else _scalar(friction, path, OBJECT_FRICTION)
    try:
        mesh = resolve_mesh(path, name, mesh_root)
    except GraspInputError:
        if require_mesh:
            raise
        mesh = None
    return GraspSet(
        poses=poses,
        source_path=path,
        source_format="acronym",
        grasp_ids=np.arange(n),
        source_labels=labels,
        object=ObjectReference(mesh, scale, mass, friction, name),
        reorthonormalised=fixed,
    )


def labels_column(num_grasps: int, grasp_indices, held) -> np.ndarray:
    """(num_grasps,) int8: ``held`` (bool or NaN per row) at ``grasp_indices``, 1 / 0, and
    :data:`UNLABELLED` elsewhere and where ``held`` is not a bool (a failed row)."""
    out = np.full(int(num_grasps), UNLABELLED, dtype=np.int8)
    for index, value in zip(grasp_indices, held):
        if isinstance(value, bool | np.bool_):
            out[int(index)] = 1 if value else 0
    return out


def write_labelled_copy(source, target, protocol: str, labels) -> Path:
    """Copy ``source`` (an ACRONYM h5) to ``target`` and add ``labels`` ((N,) int8, see
    :func:`labels_column`) as ``grasps/qualities/drake/<protocol>``; the source is only read.
    An existing label of that protocol in the copy is replaced."""
    import h5py

    source, target = Path(source), Path(target)
    if source.resolve() == target.resolve():
        raise GraspInputError(f"the labelled copy must not be the input file {str(source)!r}")
    labels = np.asarray(labels, dtype=np.int8)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp")
    shutil.copyfile(source, tmp)
    with h5py.File(tmp, "r+") as h5:
        n = h5[TRANSFORMS].shape[0]
        if labels.shape != (n,):
            raise GraspInputError(f"labels have shape {labels.shape}, the file has {n} grasps")
        key = f"{DRAKE_LABELS}/{protocol}"
        if key in h5:
            del h5[key]
        h5.create_dataset(key, data=labels)
    tmp.replace(target)
    return target


__all__ = [
    "DRAKE_LABELS",
    "FLEX_LABEL",
    "TRANSFORMS",
    "UNLABELLED",
    "labels_column",
    "read_acronym",
    "resolve_mesh",
    "write_labelled_copy",
]
