"""The field's labels against FleX's on ACRONYM's calibration table (issues 24 and 25).

``drake-grasp label`` on a seeded sample of the table's 2,000 Panda grasps
(../shared/acronym_calibration: read, never copied; skipped when absent), then per sample:
the verdicts against FleX's ``object_in_gripper`` (accuracy, Cohen's kappa, the confusion),
the rows without a verdict, and the graded motions against FleX's own. FleX's
``object_motion_during_*_linear`` are metres moved by the origin of the file's object frame
(the scaled mesh's frame, about 3 m from this table: ``flex_motion_frame.py``), and the label
measures its linear motions at the same point (``LabelTask.motion_point``), so the two are
compared as they stand (docs/labelling.md, "Against FleX: the ACRONYM table"). Issue 24's
acceptance: our held grasps' median protocol motion within 3x of FleX's successes' median
shaking motion.

Usage: ``python benchmarks/studies/acronym_table.py --grasps 30 --seed 0 --protocol shake
--hand panda [--workers 2] [--out DIR] [--no-write]``; the label's output folder is kept
(``--out``, default ``/tmp/acronym_table/<protocol>_<hand>_s<seed>_n<grasps>``) and a rerun
resumes it (only missing rows are simulated).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## acronym_table: the field's labels against FleX's on ACRONYM's table"
ACRONYM = Path("/work/shared/acronym_calibration")
H5 = ACRONYM / "Table_99cf659ae2fe4b87b72437fd995483b_0.009700376721042367.h5"
FLEX = "grasps/qualities/flex"


def flex_reference(indices) -> pd.DataFrame:
    """FleX's label and motions (metres of the file frame's origin, radians) for ``indices``
    of the table's grasps."""
    import h5py

    with h5py.File(H5, "r") as h5:
        q = h5[FLEX]
        idx = np.asarray(indices, dtype=int)
        out = {"flex": q["object_in_gripper"][()][idx].astype(int)}
        for phase in ("closing", "shaking"):
            out[f"flex_{phase}_linear"] = q[f"object_motion_during_{phase}_linear"][()][idx]
            out[f"flex_{phase}_angular"] = q[f"object_motion_during_{phase}_angular"][()][idx]
    return pd.DataFrame(out, index=idx)


def run_label(args, out: Path) -> float:
    """Run (or resume) the label into ``out``; the wall time [s]."""
    command = [
        sys.executable, "-m", "drake_grasp.cli", "label", str(H5),
        "--mesh-root", str(ACRONYM), "--hand", args.hand, "--protocol", args.protocol,
        "--grasps", str(args.grasps), "--seed", str(args.seed), "--workers", str(args.workers),
        "--out", str(out),
    ]  # fmt: skip
    if (out / "results.csv").exists():
        command.append("--resume")
    start = time.perf_counter()
    subprocess.run(command, check=True, env=dict(os.environ))
    return time.perf_counter() - start


def measure(rows: pd.DataFrame, protocol: str) -> dict:
    """The agreement and the motions of one label run's rows."""
    from drake_grasp.field.outputs import agreement

    column = f"held_{protocol}"
    ref = flex_reference(rows["grasp_index"].to_numpy())
    frame = rows.set_index("grasp_index").join(ref)
    verdict = frame[frame[column].notna()]
    ours = verdict[column].astype(str).str.lower().isin(("true", "1", "1.0")).astype(int)
    result = agreement(verdict["flex"].to_numpy(), ours.to_numpy())
    held, flex_ok = verdict[ours == 1], frame[frame["flex"] == 1]
    out = {
        "n": len(frame),
        "no_verdict": int(len(frame) - len(verdict)),
        "flex_rate": float(frame["flex"].mean()),
        "ours_rate": float(ours.mean()) if len(ours) else float("nan"),
        "accuracy": result.accuracy,
        "kappa": result.kappa,
        "confusion": tuple(int(v) for v in result.matrix[[1, 1, 0, 0], [1, 0, 1, 0]]),
        "held": len(held),
        "ours_protocol_linear": float(np.median(held["motion_protocol_linear"])),
        "ours_protocol_angular": float(np.median(held["motion_protocol_angular"])),
        "ours_closing_linear": float(np.median(held["motion_closing_linear"])),
        "ours_closing_angular": float(np.median(held["motion_closing_angular"])),
        "flex_shaking_linear": float(np.median(flex_ok["flex_shaking_linear"])),
        "flex_shaking_angular": float(np.median(flex_ok["flex_shaking_angular"])),
        "flex_closing_linear": float(np.median(flex_ok["flex_closing_linear"])),
        "flex_closing_angular": float(np.median(flex_ok["flex_closing_angular"])),
        "failure_phases": verdict.loc[ours == 0, "failure_time"].round(2).tolist(),
        # the distance from the rotation axis of the point the linear motions follow
        "ours_lever": _median_lever(
            held["motion_protocol_linear"], held["motion_protocol_angular"]
        ),
        "flex_lever": _median_lever(
            flex_ok["flex_shaking_linear"], flex_ok["flex_shaking_angular"]
        ),
    }
    out["linear_ratio"] = out["ours_protocol_linear"] / out["flex_shaking_linear"]
    out["angular_ratio"] = out["ours_protocol_angular"] / out["flex_shaking_angular"]
    return out


def _median_lever(linear, angular) -> float:
    from flex_motion_frame import levers

    lever = levers(linear, angular)
    return float(np.median(lever)) if lever.size else float("nan")


def section_lines(args, m: dict, wall: float) -> list[str]:
    tp, fn, fp, tn = m["confusion"]
    return [
        f"`--protocol {args.protocol} --hand {args.hand}`: {m['n']} of a seeded sample of "
        f"{args.grasps} grasps (seed {args.seed}) labelled, {m['no_verdict']} without a "
        f"verdict; label wall time {wall:.0f} s ({args.workers} workers; nan: measured "
        "from an earlier run's rows).",
        "",
        "| measure | ours | FleX |",
        "|---|---|---|",
        f"| held rate | {m['ours_rate']:.2f} | {m['flex_rate']:.2f} |",
        f"| accuracy / Cohen's kappa vs FleX | {m['accuracy']:.2f} / {m['kappa']:.2f} | |",
        f"| confusion (FleX held: we held / dropped; FleX dropped: held / dropped) | "
        f"{tp} / {fn}; {fp} / {tn} | |",
        f"| median protocol (shaking) motion of held grasps [mm of the file frame's origin, rad] | "
        f"{m['ours_protocol_linear'] * 1e3:.2f}, {m['ours_protocol_angular']:.3f} | "
        f"{m['flex_shaking_linear'] * 1e3:.2f}, {m['flex_shaking_angular']:.3f} |",
        f"| ratio ours / FleX (issue 24: within 3x) | {m['linear_ratio']:.1f}x, "
        f"{m['angular_ratio']:.1f}x | |",
        f"| median closing motion of held grasps [mm, rad] | "
        f"{m['ours_closing_linear'] * 1e3:.2f}, {m['ours_closing_angular']:.3f} | "
        f"{m['flex_closing_linear'] * 1e3:.2f}, {m['flex_closing_angular']:.3f} |",
        f"| median lever of the protocol motion, linear / (2 sin(angular / 2)) [m] "
        f"(flex_motion_frame.py) | {m['ours_lever']:.2f} | {m['flex_lever']:.2f} |",
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--grasps", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--protocol", default="shake")
    parser.add_argument("--hand", default="panda")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None)
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--tag", default="", help="appended to the section's name")
    parser.add_argument(
        "--measure-only",
        action="store_true",
        help="measure the rows already in --out (an interrupted label keeps its rows)",
    )
    args = parser.parse_args(argv)
    if not H5.exists():
        print(f"skipped: {H5} is absent")
        return 0
    name = f"{args.protocol}_{args.hand}_s{args.seed}_n{args.grasps}"
    out = Path(args.out or f"/tmp/acronym_table/{name}")
    name += f"_{args.tag}" if args.tag else ""
    wall = float("nan") if args.measure_only else run_label(args, out)
    rows = pd.read_csv(out / "results.csv")
    m = measure(rows, args.protocol)
    lines = section_lines(args, m, wall)
    print("\n".join(lines))
    if not args.no_write:
        from results_md import RESULTS

        heading = f"{SECTION} ({name})"
        write_section(heading, "\n".join([heading, "", *lines]) + "\n", RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
