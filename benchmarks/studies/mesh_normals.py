"""Position optimisation on meshes never seen (issue 19): strict UFE per family, today's method
side by side.

Families from ``benchmarks/mesh_families.py`` (seeded; tuned on seed 0, reported on another
``--seed``) and Drake's six YCB scans (``$DRAKE_MODELS_PATH/ycb/meshes``). For each mesh,
``--starts`` random two-contact starts (uniform by area, seeded) through
``optimize_contact_positions`` three times, interleaved start by start in the same process:

* **faces** (the default): the controllers step on the mesh's own normals (the face normal
  inside a face, a generator of the normal cone on an edge or at a vertex), then the
  equilibrium test with the cone choice (:mod:`drake_grasp.position.faceted`);
* **faces, smoothing** (``smoothing=True``): the same, with the controllers' stage on the
  interpolated kernel field;
* **smooth** (today's method, ``normals="smooth"``): the controllers on the interpolated
  kernel normal field only.

Both results are judged by the strict check
(:func:`drake_grasp.geometry.normal_cones.strict_equilibrium_check`): contacts within 1e-9 L of
a triangle, normals within 0.5 degree of a face normal or inside the edge's or vertex's cone,
eps_f <= 1e-12 and eps_tau / L^2 <= 1e-12. "smooth, residuals only" is today's own test (the
residuals of its interpolated normals). The faces run's stage that found the equilibrium gives
the remedy ablation: the share reached by polish alone, then with pinch, start and restarts
(each stage runs only when the earlier ones found nothing, so the cumulative shares are exactly
what the shorter remedy lists give).

Usage: ``python benchmarks/studies/mesh_normals.py [--seed 1] [--starts 5] [--ycb 40] [--write]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from mesh_families import FAMILIES, family_meshes
from results_md import write_section

from drake_grasp.geometry.mesh import MeshShape
from drake_grasp.geometry.normal_cones import strict_equilibrium_check
from drake_grasp.position.faceted import faceted_view
from drake_grasp.position.optimize import optimize_contact_positions

ROOT = Path(__file__).resolve().parents[2]
SECTION = "## meshes never seen"
YCB = (
    "003_cracker_box",
    "004_sugar_box",
    "005_tomato_soup_can",
    "006_mustard_bottle",
    "009_gelatin_box",
    "010_potted_meat_can",
)
STAGES = ("at_start", "polish", "pinch", "start", "restart")


def run_mesh(mesh: MeshShape, starts: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    out = {
        "new": [],
        "old": [],
        "old_loose": [],
        "smoothed": [],
        "t_new": [],
        "t_old": [],
        "t_smoothed": [],
        "remedy": [],
        "t_view": [],
    }
    t0 = time.process_time()
    faceted_view(mesh)  # the faces' view of the mesh, built once per mesh
    out["t_view"].append(time.process_time() - t0)
    out["angles"] = []
    for _ in range(starts):
        start = mesh.sample_surface(2, rng)
        t0 = time.process_time()
        new = optimize_contact_positions(mesh, start)
        t1 = time.process_time()
        old = optimize_contact_positions(mesh, start, normals="smooth")
        t2 = time.process_time()
        smoothed = optimize_contact_positions(mesh, start, smoothing=True)
        t3 = time.process_time()
        out["t_new"].append(t1 - t0)
        out["t_old"].append(t2 - t1)
        out["t_smoothed"].append(t3 - t2)
        check = strict_equilibrium_check(mesh, smoothed.positions, smoothed.normals)
        out["smoothed"].append(check.ufe)
        out["new"].append(strict_equilibrium_check(mesh, new.positions, new.normals).ufe)
        out["old"].append(strict_equilibrium_check(mesh, old.positions, old.normals).ufe)
        out["old_loose"].append(old.converged)
        out["remedy"].append(new.remedy)
        out["angles"].extend(new.face_angles_deg)
    return out


def merge(results: list[dict]) -> dict:
    return {key: [x for r in results for x in r[key]] for key in results[0]}


def row(name: str, count: int, r: dict) -> str:
    n = len(r["new"])
    cumulative = []
    reached = 0
    for stage in STAGES:
        reached += sum(x == stage for x in r["remedy"])
        cumulative.append(f"{100 * reached / n:.0f}")
    angles = np.asarray(r["angles"])
    return (
        f"| {name} | {count} | {n} | **{100 * np.mean(r['new']):.1f} %** | "
        f"{100 * np.mean(r['old']):.1f} % | {100 * np.mean(r['old_loose']):.1f} % | "
        f"{1000 * np.median(r['t_new']):.0f} / {1000 * np.percentile(r['t_new'], 99):.0f} | "
        f"{1000 * np.median(r['t_old']):.0f} / {1000 * np.percentile(r['t_old'], 99):.0f} | "
        f"{100 * np.mean(r['smoothed']):.1f} % | "
        f"{1000 * np.median(r['t_smoothed']):.0f} | {1000 * np.median(r['t_view']):.0f} | "
        f"{' / '.join(cumulative)} | {np.mean(angles == 0.0) * 100:.0f} % / "
        f"{angles.max():.2f} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1, help="family seed (0 is the tuning seed)")
    parser.add_argument("--objects", type=int, default=20, help="meshes per family")
    parser.add_argument("--starts", type=int, default=5, help="starts per generated mesh")
    parser.add_argument("--ycb", type=int, default=40, help="starts per YCB scan (0: none)")
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args, _ = parser.parse_known_args()
    rows = []
    for family in args.families.split(","):
        results = []
        for k, (name, v, f) in enumerate(family_meshes(family, args.objects, args.seed)):
            mesh = MeshShape(v, f, name=name)
            results.append(run_mesh(mesh, args.starts, seed=1000 * args.seed + k))
        rows.append(row(family, args.objects, merge(results)))
        print(rows[-1], flush=True)
    if args.ycb:
        models = Path(os.environ.get("DRAKE_MODELS_PATH", ROOT.parent / "shared" / "drake_models"))
        for k, name in enumerate(YCB):
            mesh = MeshShape.from_file(models / "ycb" / "meshes" / f"{name}_textured.gltf")
            rows.append(row(name, 1, run_mesh(mesh, args.ycb, seed=k)))
            print(rows[-1], flush=True)
    text = "\n".join(
        [
            SECTION,
            "",
            f"CPython {platform.python_version()}, CPU time of this process. "
            f"Generated families of `benchmarks/mesh_families.py` with seed {args.seed} "
            "(the code was tuned on seed 0); YCB scans with the start seeds of section "
            "mesh_position_optimization. Per start, the default (`faces`: the controllers step "
            "on the mesh's own face normals, then the equilibrium test with the edge and "
            "vertex cones), the same with `smoothing=True` (the controllers' stage on the "
            "interpolated field) and today's method (`smooth`: `normals='smooth'`, the "
            "interpolated field only) run on the same start in the same process; the faces "
            "view (every edge a crease) is built once per mesh, its time in its own column. "
            "**Strict UFE**: contacts within 1e-9 L of a triangle, normals within "
            "0.5 deg of a face normal or inside the edge/vertex cone, eps_f <= 1e-12 and "
            "eps_tau / L^2 <= 1e-12. `smooth, residuals` is today's own test (its "
            "interpolated normals' residuals). Remedies: cumulative strict UFE of the faces "
            "run at the start / + polish / + pinch / + start / + restarts. Face angle: share of "
            "contacts at 0 (on the face normal or inside the cone) / largest angle [deg].",
            "",
            "| family | meshes | starts | faces: strict UFE | smooth: strict UFE | smooth, "
            "residuals | faces ms median / p99 | smooth ms median / p99 | faces, smoothing: "
            "strict UFE | faces, smoothing ms median | faces view ms per mesh | remedies "
            "at start / +polish / +pinch / +start / +restart [%] | face angle 0 / max |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|",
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
