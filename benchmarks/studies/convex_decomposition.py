"""Collision geometry of non-convex bare meshes: convex hull against CoACD's decomposition.

For a generated L-shaped block (0.06 m square with a 0.03 m notch, 0.04 m tall) and a torus
(R 0.05 m, r 0.02 m, 2,048 triangles), both 0.3 kg: the pieces, the collision volume against
the mesh's (the hull's excess is the volume a finger cannot enter), the time to build the
object's model (uncached), and one default trial of the L (1.5 x m g / (2 mu)) with each
collision: held and real-time rate, the hull's in the same run as the baseline.

Usage: ``python benchmarks/studies/convex_decomposition.py``; writes ``## convex decomposition`` of
benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE))
from results_md import write_section  # noqa: E402

SECTION = "## convex decomposition"


def _meshes(folder: Path) -> dict[str, str]:
    import trimesh

    a, b, h = 0.06, 0.03, 0.04
    outline = np.array([[0, 0], [a, 0], [a, b], [b, b], [b, a], [0, a]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]])
    paths = {
        "L-shape": trimesh.creation.extrude_triangulation(outline, triangles, h),
        "torus": trimesh.creation.torus(0.05, 0.02, major_sections=64, minor_sections=16),
    }
    out = {}
    for name, mesh in paths.items():
        out[name] = str(folder / f"{name.replace('-', '_')}.stl")
        mesh.export(out[name])
    return out


def _collision_volume(model_url: str) -> tuple[int, float]:
    import trimesh

    from drake_grasp.model_io.packages import resolve_url
    from drake_grasp.model_io.sdf import read_sdf

    path = resolve_url(model_url)
    pieces = read_sdf(model_url).links[next(iter(read_sdf(model_url).links))].collisions
    volume = sum(trimesh.load(path.parent / g.uri, force="mesh").volume for g in pieces)
    return len(pieces), float(volume)


def main() -> None:
    argparse.ArgumentParser(description=__doc__).parse_args()
    sys.path.insert(0, str(HERE.parent))
    os.environ["DRAKE_GRASP_CACHE"] = tempfile.mkdtemp(prefix="bench_decomposition_")
    from drake_grasp import GraspTrial, load_object, run_grasp_trial
    from drake_grasp.geometry.mesh import MeshShape

    folder = Path(tempfile.mkdtemp())
    rows, trials = [], {}
    for name, path in _meshes(folder).items():
        volume = MeshShape.from_file(path).volume
        for mode in ("hull", "decomposition"):
            start = time.perf_counter()
            obj = load_object(path, mass=0.3, collision=mode)
            seconds = time.perf_counter() - start
            pieces, collision_volume = _collision_volume(obj.model_url)
            rows.append((name, mode, pieces, collision_volume / volume, seconds))
            if name == "L-shape":
                squeeze = 1.5 * obj.two_finger_bound()
                # The generated model is itself an object source: the trial loads it as given.
                result = run_grasp_trial(GraspTrial(object=obj.model_url, squeeze_force=squeeze))
                trials[mode] = (bool(result.held), float(result.real_time_rate), squeeze)
    lines = [
        SECTION,
        "",
        "Collision volume / mesh volume: 1 is exact; the hull's excess is space a finger "
        "cannot enter.",
        "",
        "| mesh | collision | pieces | collision volume / mesh volume | model build [s] |",
        "|---|---|---:|---:|---:|",
    ]
    lines += [f"| {n} | {m} | {p} | {r:.3f} | {s:.2f} |" for n, m, p, r, s in rows]
    hull, decomposition = trials["hull"], trials["decomposition"]
    lines += [
        "",
        f"L-shape trial at {hull[2]:.2f} N per finger (1.5 x m g / (2 mu)): held with the hull "
        f"{hull[0]}, with the decomposition {decomposition[0]}; real-time rate "
        f"{decomposition[1]:.2f}x against the hull's {hull[1]:.2f}x "
        f"(ratio {decomposition[1] / hull[1]:.2f}).",
    ]

    write_section(SECTION, "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
