"""Benchmark of the position controllers on triangle meshes (issue 11 item 2).

Meshes: the six YCB visual meshes of Drake's model package (glTF, about 16,000 triangles each;
read from ``$DRAKE_MODELS_PATH/ycb/meshes``, default ``../shared/drake_models`` next to the
repository), and two generated non-convex meshes: a torus (R = 0.05 m, r = 0.02 m, 4,096
triangles; also with ``normals="phong"`` and with ``kernel_radius=0.006``) and an L-shaped
prism (0.06 x 0.06 x 0.04 m, arms 0.03 m wide).

For each mesh, ``--n`` random two-contact starts (uniform by area, seeded) through
``optimize_contact_positions`` with ``normals="smooth"`` (the controllers on the interpolated
field; the faces' own normals, the default, are measured by ``studies/mesh_normals.py``) and
its other defaults (pole-free switching, at most 500 steps, 5 escapes). Reported:
the share reaching UFE (eps_f <= 1e-12 and eps_tau / L^2 <= 1e-12), iterations (median, p99),
CPU time per grasp (median), escapes per grasp, how far the final contacts are from the
surface and how far their normals are from their triangles' normals; and, for information, the
share within a looser tolerance 1e-8.

Usage: ``python benchmarks/studies/mesh_controllers.py [--n 100] [--write]``;
``--write`` replaces the ``## mesh_position_optimization`` section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

from drake_grasp.geometry.mesh import MeshShape
from drake_grasp.position.optimize import optimize_contact_positions

ROOT = Path(__file__).resolve().parents[2]
SECTION = "## mesh_position_optimization"
TOL = 1e-12
LOOSE = 1e-8
MAX_ITERATIONS = 500  # the library default
YCB = (
    "003_cracker_box",
    "004_sugar_box",
    "005_tomato_soup_can",
    "006_mustard_bottle",
    "009_gelatin_box",
    "010_potted_meat_can",
)


def generated_meshes() -> dict[str, MeshShape]:
    torus = trimesh.creation.torus(0.05, 0.02, major_sections=64, minor_sections=32)
    a, b, h = 0.06, 0.03, 0.04
    outline = np.array([[0, 0], [a, 0], [a, b], [b, b], [b, a], [0, a]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]])
    prism = trimesh.creation.extrude_triangulation(outline, triangles, h)
    return {
        "torus (generated)": MeshShape(torus.vertices, torus.faces, name="torus"),
        "torus (generated), normals='phong'": MeshShape(
            torus.vertices, torus.faces, normals="phong", name="torus"
        ),
        "torus (generated), kernel_radius=0.006": MeshShape(
            torus.vertices, torus.faces, kernel_radius=0.006, name="torus"
        ),
        "L-shape (generated)": MeshShape(prism.vertices, prism.faces, name="L-shape"),
    }


def run(mesh: MeshShape, n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    ok, loose, iterations, times, escapes, gaps, angles = [], [], [], [], [], [], []
    for _ in range(n):
        start = mesh.sample_surface(2, rng)
        t0 = time.process_time()
        sol = optimize_contact_positions(
            mesh, start, max_iterations=MAX_ITERATIONS, normals="smooth"
        )
        times.append(time.process_time() - t0)
        ok.append(sol.force_residual <= TOL and sol.scaled_moment_residual <= TOL)
        loose.append(sol.force_residual <= LOOSE and sol.scaled_moment_residual <= LOOSE)
        iterations.append(sol.iterations)
        escapes.append(len(sol.escapes))
        gaps.append(float(np.abs(mesh.signed_distance(sol.positions)).max()))
        triangle = mesh.face_normals[mesh.triangle_index(sol.positions)]
        cos = np.clip(np.einsum("ij,ij->i", sol.normals, triangle), -1.0, 1.0)
        angles.extend(np.degrees(np.arccos(cos)).tolist())
    return {
        "share": float(np.mean(ok)),
        "loose": float(np.mean(loose)),
        "median_it": float(np.median(iterations)),
        "p99_it": float(np.percentile(iterations, 99)),
        "median_ms": 1000 * float(np.median(times)),
        "escapes": float(np.mean(escapes)),
        "gap": max(gaps),
        "angle_median": float(np.median(angles)),
        "angle_p95": float(np.percentile(angles, 95)),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="starts per mesh")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args, _ = parser.parse_known_args()
    models = Path(os.environ.get("DRAKE_MODELS_PATH", ROOT.parent / "shared" / "drake_models"))
    meshes: dict[str, MeshShape] = {}
    load_ms = {}
    for name in YCB:
        t0 = time.process_time()
        meshes[name] = MeshShape.from_file(models / "ycb" / "meshes" / f"{name}_textured.gltf")
        load_ms[name] = 1000 * (time.process_time() - t0)
    meshes.update(generated_meshes())
    rows = []
    for k, (name, mesh) in enumerate(meshes.items()):
        r = run(mesh, args.n, seed=k)
        rows.append(
            f"| {name} | {len(mesh.faces)} | {'yes' if mesh.watertight else 'no'} | "
            f"{100 * r['share']:.0f} % | {100 * r['loose']:.0f} % | {r['median_it']:.0f} | "
            f"{r['p99_it']:.0f} | {r['median_ms']:.0f} | {r['escapes']:.2f} | "
            f"{r['gap']:.0e} | {r['angle_median']:.1f} / {r['angle_p95']:.1f} | "
            f"{load_ms.get(name, float('nan')):.0f} |"
        )
        print(rows[-1], flush=True)
    text = "\n".join(
        [
            SECTION,
            "",
            f"CPython {platform.python_version()}, CPU time of this process. {args.n} random "
            "two-contact starts per mesh (uniform by area, seeded), "
            "`optimize_contact_positions(..., normals='smooth')` (pole-free switching, escapes, "
            f"kernel normals) and at most {MAX_ITERATIONS} steps. UFE = eps_f <= 1e-12 and "
            "eps_tau / L^2 <= 1e-12; 'UFE 1e-8' the same at 1e-8 (information only). "
            "'gap' = largest |signed distance| of a final contact; 'normal vs triangle' = "
            "median / p95 angle between a final contact's normal and its triangle's plane "
            "normal [deg]; 'load' = MeshShape.from_file [ms].",
            "",
            "| mesh | triangles | watertight | UFE | UFE 1e-8 | median it. | p99 it. | "
            "median ms | escapes | gap [m] | normal vs triangle | load ms |",
            "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
            *rows,
            "",
        ]
    )
    print(text)
    if args.write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
