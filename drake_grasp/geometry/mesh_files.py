"""Reading triangle mesh files (trimesh), with a size limit checked before a binary STL is read."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError

__all__ = ["MAX_TRIANGLES", "MESH_SUFFIXES", "read_mesh_file"]

#: The mesh file formats :meth:`~drake_grasp.geometry.mesh.MeshShape.from_file` reads.
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".gltf", ".glb", ".off")
#: Most triangles of a mesh file read: 12x the YCB scans' 16,384. Above it the file is
#: refused, not simplified (decimate it first); the cost of a larger one is in
#: docs/objects_and_hands.md, "Limits: what a model or an input must be".
MAX_TRIANGLES = 200_000


def _binary_stl_triangles(file: Path) -> int | None:
    """The triangle count a binary STL's header declares (None for an ASCII STL): known
    before reading the file."""
    with file.open("rb") as stream:
        head = stream.read(84)
    if len(head) < 84 or head[:5].lower() == b"solid":
        return None
    count = int.from_bytes(head[80:84], "little")
    size = file.stat().st_size
    return count if size == 84 + 50 * count else None


def read_mesh_file(file: Path, max_triangles: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of a mesh file read with trimesh (every mesh of a scene
    concatenated), with at most ``max_triangles`` (:data:`MAX_TRIANGLES`) triangles: above
    it GraspInputError, before the file is read for a binary STL, after for other formats."""
    import trimesh

    limit = MAX_TRIANGLES if max_triangles is None else int(max_triangles)

    def refuse(count: int):
        return GraspInputError(
            f"mesh file {str(file)[:80]!r} has {count:,} triangles, more than {limit:,}: "
            "decimate it first (drake_grasp does not simplify meshes)"
        )

    try:
        declared = _binary_stl_triangles(file) if file.suffix.lower() == ".stl" else None
        if declared is not None and declared > limit:
            raise refuse(declared)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(file), force="mesh", process=False)
    except GraspInputError:
        raise
    except Exception as exc:  # trimesh raises many types for malformed files
        raise GraspInputError(f"cannot read mesh file {str(file)[:80]!r}: {exc}") from exc
    vertices = np.asarray(getattr(loaded, "vertices", np.empty((0, 3))), dtype=float)
    faces = np.asarray(getattr(loaded, "faces", np.empty((0, 3))), dtype=np.int64)
    if len(faces) > limit:
        raise refuse(len(faces))
    return vertices, faces
