"""Drake's YCB objects end to end: the pipeline on each, a few stand-in grasps per object.

For every SDF in ``$DRAKE_MODELS_PATH/ycb`` (default ``../shared/drake_models``): load it with
``load_object("package://drake_models/ycb/<name>.sdf")`` (mass from the SDF, default mu 0.5,
shape = the visual mesh, simulation = the SDF's own collision geometry), run the pipeline on
``--grasps`` stand-in grasps (simulated) and report per object: grasps ok, held initially and
after optimisation (combined), combined optimum against m g / (2 mu), the combined squeeze
against the initial one, where the regrasp targets came from, and CPU per grasp; and the
position controllers on the object's shape (the visual mesh) from ``--starts`` random
two-contact starts (uniform by area, seeded): the share reaching UFE (eps_f <= 1e-12 and
eps_tau / L^2 <= 1e-12) and the median CPU time per start.

Usage: ``python benchmarks/end_to_end/ycb_objects.py [--grasps 3] [--workers 2] [--starts 40]``;
writes the section ``## objects`` of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE))
from results_md import write_section  # noqa: E402

SECTION = "## objects"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grasps", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--starts", type=int, default=40, help="random starts for UFE")
    args = parser.parse_args()
    models = Path(
        os.environ.setdefault("DRAKE_MODELS_PATH", str(HERE.parents[1] / "shared" / "drake_models"))
    )
    import numpy as np

    from drake_grasp import load_object
    from drake_grasp.pipeline import PipelineConfig, run_pipeline
    from drake_grasp.position.optimize import optimize_contact_positions

    rows = []
    for sdf in sorted((models / "ycb").glob("*.sdf")):
        url = f"package://drake_models/ycb/{sdf.name}"
        obj = load_object(url)
        with tempfile.TemporaryDirectory() as out:
            run = {"grasps": args.grasps, "object": url, "out": out, "workers": args.workers}
            config = PipelineConfig.from_mapping(
                {"run": {**run, "seed": 0}, "source": {"policy": "standin"}}
            )
            frame = run_pipeline(config)
        ok = frame[frame["status"] == "ok"]
        rng = np.random.default_rng(0)
        ufe, times = [], []
        for _ in range(args.starts):
            start = obj.shape.sample_surface(2, rng)
            t0 = time.process_time()
            sol = optimize_contact_positions(obj.shape, start)
            times.append(time.process_time() - t0)
            ufe.append(sol.force_residual <= 1e-12 and sol.scaled_moment_residual <= 1e-12)
        sources = ok["targets_source"].value_counts() if "targets_source" in ok else {}
        bound = obj.two_finger_bound()
        rows.append(
            {
                "object": sdf.stem,
                "mass": obj.mass,
                "ok": f"{len(ok)}/{len(frame)}",
                "held_initial": int(ok["held_initial"].fillna(False).astype(bool).sum()),
                "held_combined": int(ok["held_combined"].fillna(False).astype(bool).sum()),
                "combined_over_bound": float((ok["normal_force_combined"] / bound).mean())
                if len(ok)
                else float("nan"),
                "squeeze_ratio": float((ok["squeeze_combined"] / ok["squeeze_initial"]).max())
                if len(ok)
                else float("nan"),
                "cpu_s": float(frame["cpu_time_s"].mean()),
                "ufe": f"{sum(ufe)}/{len(ufe)}",
                "ufe_ms": 1000 * float(np.median(times)),
                "targets": ", ".join(f"{k} {v}" for k, v in dict(sources).items()),
                "failures": "; ".join(sorted(set(frame.loc[frame["status"] != "ok", "status"]))),
            }
        )
        print(rows[-1], flush=True)
    lines = [
        SECTION,
        "",
        "Drake's YCB objects (`package://drake_models/ycb/*.sdf`, the offline copy), "
        "stand-in grasps (seed 0), parallel jaw, mu = 0.5 (the YCB SDFs declare none), the "
        "SDF's own collision geometry in the simulation, position control on the visual mesh. "
        "`f*/bound`: the combined optimum over m g / (2 mu); `squeeze after/before`: the "
        "largest combined squeeze over the initial one (the combined squeeze is the larger of the "
        "soft-finger and the per-pad optimum on the regrasp's pad points, x 1.08); `targets`: "
        "where the regrasp targets came from (docs/pipeline.md). `UFE`: random two-contact "
        f"starts on the visual mesh ({args.starts}, seed 0) reaching eps_f <= 1e-12 and "
        "eps_tau / L^2 <= 1e-12 with `optimize_contact_positions`' defaults, and their median "
        "CPU time.",
        "",
        "| object | mass [kg] | ok | held initial | held combined | f*/bound "
        "| squeeze after/before (max) | targets | UFE | median ms/start | CPU s/grasp | failures |",
        "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['object']} | {r['mass']:.3f} | {r['ok']} | {r['held_initial']} | "
            f"{r['held_combined']} | {r['combined_over_bound']:.3f} | {r['squeeze_ratio']:.3f} | "
            f"{r['targets']} | {r['ufe']} | {r['ufe_ms']:.0f} | "
            f"{r['cpu_s']:.1f} | {r['failures'] or '-'} |"
        )
    write_section(SECTION, "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
