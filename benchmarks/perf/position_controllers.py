"""Benchmark of the contact-position controllers (issue 3 section 5).

Grasp sets (seeded):

* cube (0.05 m): ``--n`` two-contact grasps (default 10,000), 70 % on opposite faces with
  random offsets, 30 % on adjacent faces;
* hexagonal prism (thesis Fig. 6.1): two contacts on two different random faces;
* sphere (r = 0.04 m): three random contacts;
* ellipsoid (0.03, 0.05, 0.08) m: two, and three, random contacts;
* same-face starts (issue 12 item 4): the cube with both contacts on one random face, and the
  prism with two random contacts on its six side faces (same-face starts included, about one
  in six).

For each set and method: the share reaching eps_f <= 1e-12 and eps_tau / L^2 <= 1e-12,
iterations (median, p99) and time per grasp. Methods: the pole-free switching and null-space
controllers (vectorised over the batch, ``optimize_contact_positions_batch``; and the
one-grasp API ``optimize_contact_positions`` on a subset, per-grasp median), the thesis'
spherical version (same batch driver), and a baseline in the same process: a plain
``scipy.optimize.minimize`` (Powell, derivative-free since eps_f is piecewise constant on
polyhedra) of eps_f + eps_tau / L^2 over each contact's tangent-plane coordinates, positions
retracted by projection, on a subset.

With ``--old-ref REF`` (e.g. ``main`` before the escape was merged) the one-grasp API of the
controllers module at git revision REF (``git show REF:drake_grasp/position/controllers.py``,
loaded under another module name against the current shapes) is timed in the same process on
the same grasps, interleaved grasp by grasp with the current one: success, iterations and
the median time of both, and their ratio.

Usage: ``python benchmarks/perf/position_controllers.py [--n 10000] [--old-ref main]
[--write]``; ``--write`` replaces the ``## position_optimization`` section of
benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section
from scipy.optimize import minimize

from drake_grasp.geometry.box import Box
from drake_grasp.geometry.ellipsoid import Ellipsoid, Sphere
from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.position.batch import optimize_contact_positions_batch
from drake_grasp.position.optimize import optimize_contact_positions

TOL = 1e-12
MAX_ITERATIONS = 300
SECTION = "## position_optimization"


def cube_grasps(n: int, rng: np.random.Generator, size: float = 0.05) -> np.ndarray:
    h = size / 2
    grasps = rng.uniform(-h, h, size=(n, 2, 3))
    axis = rng.integers(0, 3, n)
    sign = rng.choice([-1.0, 1.0], n)
    opposite = rng.random(n) < 0.7
    axis2 = np.where(opposite, axis, (axis + rng.integers(1, 3, n)) % 3)
    sign2 = np.where(opposite, -sign, rng.choice([-1.0, 1.0], n))
    rows = np.arange(n)
    grasps[rows, 0, axis] = sign * h
    grasps[rows, 1, axis2] = sign2 * h
    return grasps


def distinct_face_grasps(shape, n: int, rng: np.random.Generator) -> np.ndarray:
    grasps = np.empty((n, 2, 3))
    filled = 0
    while filled < n:
        points = shape.sample_surface(2 * n, rng).reshape(n, 2, 3)
        faces = shape.face_index(points.reshape(-1, 3)).reshape(n, 2)
        keep = points[faces[:, 0] != faces[:, 1]][: n - filled]
        grasps[filled : filled + len(keep)] = keep
        filled += len(keep)
    return grasps


def cube_one_face_grasps(n: int, rng: np.random.Generator, size: float = 0.05) -> np.ndarray:
    """Both contacts uniform on the same random face of the cube."""
    h = size / 2
    grasps = rng.uniform(-h, h, size=(n, 2, 3))
    axis = rng.integers(0, 3, n)
    sign = rng.choice([-1.0, 1.0], n)
    rows = np.arange(n)
    grasps[rows, 0, axis] = sign * h
    grasps[rows, 1, axis] = sign * h
    return grasps


def side_face_grasps(prism, n: int, rng: np.random.Generator) -> np.ndarray:
    """Two contacts uniform on the prism's six side faces (normals in the x-z plane), each
    face independently: same-face starts included."""
    sides = np.flatnonzero(np.abs(prism.face_normals[:, 1]) < 0.5)
    grasps = np.empty((0, 2, 3))
    while len(grasps) < n:
        points = prism.sample_surface(4 * n, rng)
        points = points[np.isin(prism.face_index(points), sides)]
        keep = points[: 2 * (len(points) // 2)].reshape(-1, 2, 3)
        grasps = np.concatenate([grasps, keep])
    return grasps[:n]


def random_grasps(shape, n: int, contacts: int, rng: np.random.Generator) -> np.ndarray:
    return shape.sample_surface(n * contacts, rng).reshape(n, contacts, 3)


def scipy_baseline(shape, start: np.ndarray) -> tuple[bool, int]:
    """Powell on eps_f + eps_tau / L^2 over tangent coordinates; (converged, evaluations)."""
    length = shape.characteristic_length
    p0 = shape.project(start)
    t1, t2 = shape.tangent_frame(p0)

    def positions(x):
        uv = x.reshape(-1, 2) * length
        return shape.project(p0 + uv[:, :1] * t1 + uv[:, 1:] * t2)

    def objective(x):
        if not np.all(np.abs(x) < 1e6):  # Powell's bracketing can try absurd steps
            return np.inf
        p = positions(x)
        n = shape.normal(p)
        f = n.sum(axis=0)
        tau = np.cross(p - p.mean(axis=0), n).sum(axis=0) / length
        return 0.5 * (f @ f) + 0.5 * (tau @ tau)

    result = minimize(
        objective,
        np.zeros(2 * len(start)),
        method="Powell",
        options={"xtol": 1e-12, "ftol": 1e-30, "maxfev": 20000},
    )
    p = positions(result.x)
    n = shape.normal(p)
    f = n.sum(axis=0)
    tau = np.cross(p - p.mean(axis=0), n).sum(axis=0) / length
    ok = 0.5 * (f @ f) <= TOL and 0.5 * (tau @ tau) <= TOL
    return bool(ok), int(result.nfev)


def run_batch(shape, grasps, controller, parametrization):
    start = time.process_time()
    sol = optimize_contact_positions_batch(
        shape,
        grasps,
        controller=controller,
        parametrization=parametrization,
        max_iterations=MAX_ITERATIONS,
    )
    elapsed = time.process_time() - start
    ok = (sol.force_residual <= TOL) & (sol.scaled_moment_residual <= TOL)
    return {
        "share": ok.mean(),
        "median_it": float(np.median(sol.iterations)),
        "p99_it": float(np.percentile(sol.iterations, 99)),
        "us_per_grasp": 1e6 * elapsed / len(grasps),
        "per_grasp_median_us": None,
    }


def run_single(shape, grasps, controller, parametrization):
    times, its, oks = [], [], []
    for start_positions in grasps:
        start = time.process_time()
        sol = optimize_contact_positions(
            shape,
            start_positions,
            controller=controller,
            parametrization=parametrization,
            max_iterations=MAX_ITERATIONS,
        )
        times.append(time.process_time() - start)
        its.append(sol.iterations)
        oks.append(sol.force_residual <= TOL and sol.scaled_moment_residual <= TOL)
    return _summary(oks, its, times)


def _summary(oks, iterations, times) -> dict:
    """Success share, iteration median / p99 and CPU time per grasp of one method on one set."""
    times = np.array(times)
    return {
        "share": float(np.mean(oks)),
        "median_it": float(np.median(iterations)),
        "p99_it": float(np.percentile(iterations, 99)),
        "us_per_grasp": 1e6 * times.mean(),
        "per_grasp_median_us": 1e6 * float(np.median(times)),
    }


def load_old_controllers(ref: str):
    """The controllers module at git revision ``ref``, imported as ``old_controllers``."""
    root = Path(__file__).resolve().parents[2]
    source = subprocess.run(
        ["git", "show", f"{ref}:drake_grasp/position/controllers.py"],
        cwd=root,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    path = Path(tempfile.mkdtemp()) / "old_controllers.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("old_controllers", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["old_controllers"] = module
    spec.loader.exec_module(module)
    return module


def run_against_old(shape, grasps, old_module) -> tuple[dict, dict]:
    """One-grasp API, pole-free switching: the current and the old module on the same grasps,
    interleaved (order alternating per grasp), so both see the same machine load."""
    results = {"new": ([], [], []), "old": ([], [], [])}
    functions = {"new": optimize_contact_positions, "old": old_module.optimize_contact_positions}
    for k, start_positions in enumerate(grasps):
        order = ("new", "old") if k % 2 == 0 else ("old", "new")
        for which in order:
            start = time.process_time()
            sol = functions[which](shape, start_positions, max_iterations=MAX_ITERATIONS)
            elapsed = time.process_time() - start
            oks, its, times = results[which]
            oks.append(sol.force_residual <= TOL and sol.scaled_moment_residual <= TOL)
            its.append(sol.iterations)
            times.append(elapsed)
    return _summary(*results["new"]), _summary(*results["old"])


def run_scipy(shape, grasps):
    times, oks, evals = [], [], []
    for start_positions in grasps:
        start = time.process_time()
        ok, nfev = scipy_baseline(shape, start_positions)
        times.append(time.process_time() - start)
        oks.append(ok)
        evals.append(nfev)
    return _summary(oks, evals, times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10000, help="cube grasps (others: n / 10)")
    parser.add_argument("--single", type=int, default=200, help="grasps for one-grasp API")
    parser.add_argument("--baseline", type=int, default=100, help="grasps for scipy")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    parser.add_argument("--old-ref", default=None, help="git revision to time against")
    args, _ = parser.parse_known_args()
    rng = np.random.default_rng(20261213)
    n_other = max(args.n // 10, 10)
    cube = Box(0.05)
    prism = ConvexPolyhedron.hexagonal_prism()
    sphere = Sphere(0.04)
    ellipsoid = Ellipsoid([0.03, 0.05, 0.08])
    sets = [
        (f"cube, 2 contacts (n = {args.n})", cube, cube_grasps(args.n, rng)),
        (f"hexagonal prism, 2 (n = {n_other})", prism, distinct_face_grasps(prism, n_other, rng)),
        (f"sphere, 3 (n = {n_other})", sphere, random_grasps(sphere, n_other, 3, rng)),
        (f"ellipsoid, 2 (n = {n_other})", ellipsoid, random_grasps(ellipsoid, n_other, 2, rng)),
        (
            f"ellipsoid, 3 (n = {n_other // 4})",
            ellipsoid,
            random_grasps(ellipsoid, n_other // 4, 3, rng),
        ),
        (
            f"cube, 2 on one face (n = {n_other})",
            cube,
            cube_one_face_grasps(n_other, rng),
        ),
        (
            f"hexagonal prism, 2 on side faces (n = {n_other})",
            prism,
            side_face_grasps(prism, n_other, rng),
        ),
    ]
    old_module = None if args.old_ref is None else load_old_controllers(args.old_ref)
    old_rows = []
    rows = []
    summary = {}
    for name, shape, grasps in sets:
        k_single = min(args.single, len(grasps), 50 if shape is ellipsoid else len(grasps))
        k_base = min(args.baseline, len(grasps), 20 if grasps.shape[1] > 2 else len(grasps))
        results = {
            "pole-free switching (batch)": run_batch(shape, grasps, "switching", "pole_free"),
            "pole-free null-space (batch)": run_batch(shape, grasps, "null_space", "pole_free"),
            "thesis spherical switching (batch)": run_batch(
                shape, grasps, "switching", "spherical"
            ),
            f"pole-free switching, one-grasp API (first {k_single})": run_single(
                shape, grasps[:k_single], "switching", "pole_free"
            ),
            f"pole-free null-space, one-grasp API (first {k_single})": run_single(
                shape, grasps[:k_single], "null_space", "pole_free"
            ),
            f"thesis spherical, one-grasp API (first {k_single})": run_single(
                shape, grasps[:k_single], "switching", "spherical"
            ),
            f"scipy Powell baseline (first {k_base}; iterations = evaluations)": run_scipy(
                shape, grasps[:k_base]
            ),
        }
        summary[name] = results
        if old_module is not None:
            new, old = run_against_old(shape, grasps[:k_single], old_module)
            old_rows.append(
                f"| {name} (first {k_single}) | {100 * new['share']:.2f} % | "
                f"{new['median_it']:.0f} / {new['p99_it']:.0f} | "
                f"{new['per_grasp_median_us'] / 1000:.3f} | {100 * old['share']:.2f} % | "
                f"{old['median_it']:.0f} / {old['p99_it']:.0f} | "
                f"{old['per_grasp_median_us'] / 1000:.3f} | "
                f"{new['per_grasp_median_us'] / old['per_grasp_median_us']:.2f} |"
            )
            print(old_rows[-1], flush=True)
        base = results["pole-free switching (batch)"]["us_per_grasp"]
        for method, r in results.items():
            median = r["per_grasp_median_us"]
            rows.append(
                f"| {name} | {method} | {100 * r['share']:.2f} % | {r['median_it']:.0f} | "
                f"{r['p99_it']:.0f} | {r['us_per_grasp']:.0f} | "
                f"{'' if median is None else f'{median:.0f}'} | "
                f"{r['us_per_grasp'] / base:.2f} |"
            )
            print(rows[-1], flush=True)
    lines = [
        SECTION,
        "",
        f"CPython {platform.python_version()}, CPU time of this process. "
        "Success = eps_f <= 1e-12 and eps_tau / L^2 <= 1e-12 (L = bounding-sphere radius) "
        f"within {MAX_ITERATIONS} steps. "
        "'ratio' = mean time per grasp / that of the pole-free switching batch run on the same "
        "set in the same process. Batch rows: all grasps stepped together (numpy over grasps); "
        "one-grasp rows: `optimize_contact_positions` per grasp (median = per-grasp median).",
        "",
        "| set | method | success | median it. | p99 it. | mean us/grasp | median us/grasp "
        "| ratio |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        *_targets(summary, sets[0][0]),
        "",
    ]
    if old_rows:
        lines += [
            f"Escapes (issue 12 item 4) against the controllers of `{args.old_ref}` (one-grasp "
            "API, pole-free switching, the same grasps interleaved in this process; median = "
            "per-grasp median CPU time; ratio = new median / old median):",
            "",
            "| set | success | median / p99 it. | median ms | old: success | old: median / "
            "p99 it. | old: median ms | ratio |",
            "|---|---:|---:|---:|---:|---:|---:|---:|",
            *old_rows,
            "",
        ]
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section(SECTION, text)
    return 0


def _targets(summary: dict, cube_name: str) -> list[str]:
    """Lines comparing the cube results with the issue's targets (ratios in this run)."""
    cube = summary[cube_name]
    batch = cube["pole-free switching (batch)"]
    single = next(v for k, v in cube.items() if k.startswith("pole-free switching, one-grasp"))
    thesis = cube["thesis spherical switching (batch)"]
    scipy_row = next(v for k, v in cube.items() if k.startswith("scipy"))
    return [
        "Against the targets (pole-free switching on the cube):",
        "",
        f"* success {100 * batch['share']:.2f} % (target >= 99.9 %); the thesis' spherical "
        f"version reaches {100 * thesis['share']:.2f} % with {thesis['median_it']:.0f} median "
        f"iterations against {batch['median_it']:.0f};",
        f"* time per grasp {batch['us_per_grasp'] / 1000:.3f} ms vectorised over the batch, "
        f"{single['per_grasp_median_us'] / 1000:.2f} ms median with the one-grasp API "
        "(target <= 1 ms median); the one-grasp API is per-step Python/numpy overhead "
        "(about 0.3-0.6 ms per step on this loaded machine), the batch driver amortises it;",
        f"* baseline ratios in this run: thesis spherical version "
        f"{thesis['us_per_grasp'] / batch['us_per_grasp']:.0f}x slower per grasp, scipy "
        f"Powell {scipy_row['us_per_grasp'] / batch['us_per_grasp']:.0f}x slower and "
        f"{100 * scipy_row['share']:.0f} % success.",
    ]


if __name__ == "__main__":
    raise SystemExit(main())
