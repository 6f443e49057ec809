"""Two meshes a new user might bring, made here and in no model folder (issue 24 item 6):
a non-convex L-bracket and a tall bottle, each about the size the parallel jaw holds (its
fingers open 0-4 cm each, an 8 cm opening: models/README_parallel_jaw_gripper.md).

* ``bracket()``: an L-shaped prism, a 7 cm foot and a 7 cm upright, both 2 cm thick, 4 cm
  deep (96 cm^3; its centre of mass lies in the air of the inner corner);
* ``bottle()``: a surface of revolution 16 cm tall, a 3.2 cm body radius, a shoulder and a
  1.3 cm neck, 48 sections (on the table it lies on its side).

``write(folder)`` saves both as OBJ files and returns their paths by name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh


def _prism(profile_xz, depth: float) -> trimesh.Trimesh:
    """A prism of the polygon ``profile_xz`` (star-shaped about its first vertex, so a fan
    from it triangulates the caps) extruded along y by ``depth`` about y = 0."""
    p = np.asarray(profile_xz, dtype=float)
    n = len(p)
    half = 0.5 * depth
    vertices = [[x, -half, z] for x, z in p] + [[x, half, z] for x, z in p]
    faces = []
    for i in range(1, n - 1):
        faces += [[0, i, i + 1], [n, n + i + 1, n + i]]
    for i in range(n):
        j = (i + 1) % n
        faces += [[i, n + i, n + j], [i, n + j, j]]
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    if mesh.volume < 0.0:
        mesh.invert()
    return mesh


def bracket() -> trimesh.Trimesh:
    """The L-bracket (module docstring); the fan starts at the inner (reflex) corner."""
    profile = [
        [-0.015, 0.02],
        [-0.015, 0.07],
        [-0.035, 0.07],
        [-0.035, 0.0],
        [0.035, 0.0],
        [0.035, 0.02],
    ]
    return _prism(profile, 0.04)


#: The bottle's wall profile (r, z) [m], revolved about z (module docstring).
BOTTLE_PROFILE = np.array(
    [
        [0.0, 0.0],
        [0.03, 0.0],
        [0.032, 0.01],
        [0.032, 0.09],
        [0.022, 0.12],
        [0.013, 0.13],
        [0.013, 0.16],
        [0.0, 0.16],
    ]
)


def bottle() -> trimesh.Trimesh:
    """The bottle (module docstring): :data:`BOTTLE_PROFILE` revolved about z."""
    return trimesh.creation.revolve(BOTTLE_PROFILE, sections=48)


MESHES = {"bracket": bracket, "bottle": bottle}


def write(folder) -> dict[str, Path]:
    """Both meshes as ``<folder>/<name>.obj``; returns ``{name: path}``."""
    paths = {}
    for name, build in MESHES.items():
        path = Path(folder) / f"{name}.obj"
        build().export(path)
        paths[name] = path
    return paths
