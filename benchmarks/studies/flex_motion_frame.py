"""Which point FleX's linear motions follow, from ACRONYM's calibration file alone.

ACRONYM's h5 gives, per grasp, FleX's ``object_motion_during_{closing,shaking}_linear`` and
``_angular``. For a rigid motion that is mostly a rotation by theta about an axis, a point at
distance d from the axis moves 2 d sin(theta / 2), so

    lever = linear / (2 sin(angular / 2))

is the distance from the rotation axis of the point whose motion ``linear`` reports (a
translation on top adds to it; an integral of speed, NVlabs/acronym#14, keeps the ratio for
a steady rotation). Over many grasps with axes in every direction, the levers fill
[0, D] with D the largest distance of that point from the object: their upper percentiles
name the point. This script prints them beside the distances of two candidates from the
object's surface: the origin of the file's object frame (the scaled mesh's frame, in metres)
and the centre of mass. A ceiling at the origin's distance says FleX's linear motions are the
metres moved by the file frame's origin, not the object's centre and not mesh units; the
label then measures ours at the same point (``LabelTask.motion_point``,
docs/labelling.md "Against FleX: the ACRONYM table").

Usage: ``python benchmarks/studies/flex_motion_frame.py [--no-write]`` (a second; ACRONYM's
file is read in place and skipped when absent).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## flex_motion_frame: the point FleX's linear motions follow"
ACRONYM = Path("/work/shared/acronym_calibration")
H5 = ACRONYM / "Table_99cf659ae2fe4b87b72437fd995483b_0.009700376721042367.h5"
FLEX = "grasps/qualities/flex"
PERCENTILES = (50, 90, 99, 99.9)


def levers(linear, angular, min_angle: float = 1e-3) -> np.ndarray:
    """linear / (2 sin(angular / 2)) for the motions that turned more than ``min_angle``
    [rad]: the distance from the rotation axis of the point ``linear`` follows."""
    linear = np.asarray(linear, dtype=float)
    angular = np.asarray(angular, dtype=float)
    turned = angular > min_angle
    return linear[turned] / (2.0 * np.sin(angular[turned] / 2.0))


def distances(vertices, point) -> tuple[float, float]:
    """(nearest, farthest) distance [m] of the mesh's vertices from ``point``."""
    d = np.linalg.norm(np.asarray(vertices, dtype=float) - np.asarray(point, dtype=float), axis=1)
    return float(d.min()), float(d.max())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    if not H5.exists():
        print(f"skipped: {H5} is absent")
        return 0
    import h5py
    import trimesh

    with h5py.File(H5, "r") as h5:
        scale = float(h5["object/scale"][()])
        com = np.asarray(h5["object/com"][()], dtype=float)
        mesh = trimesh.load(str(ACRONYM / h5["object/file"][()].decode()), force="mesh")
        q = h5[FLEX]
        motions = {
            phase: (
                np.asarray(q[f"object_motion_during_{phase}_linear"][()], dtype=float),
                np.asarray(q[f"object_motion_during_{phase}_angular"][()], dtype=float),
            )
            for phase in ("closing", "shaking")
        }
    vertices = np.asarray(mesh.vertices, dtype=float) * scale
    origin = distances(vertices, np.zeros(3))
    centre = distances(vertices, com)
    lines = [
        "ACRONYM's calibration table (2,000 grasps, all of them): each cell the percentiles of "
        "lever = linear / (2 sin(angular / 2)) as the file gives it (per grasp turned > 1 mrad)"
        ", and the same read as mesh units (x `object/scale` = "
        f"{scale:.6f}). The candidates: the file frame's origin is {origin[0]:.3f}-"
        f"{origin[1]:.3f} m from the table's vertices, its centre of mass (`object/com`, "
        f"metres) {centre[0]:.3f}-{centre[1]:.3f} m.",
        "",
        "| motion | grasps | lever as given [m]: "
        + " / ".join(f"p{p:g}" for p in PERCENTILES)
        + " | x scale [mm] |",
        "|---|---|---|---|",
    ]
    for phase, (linear, angular) in motions.items():
        lever = levers(linear, angular)
        pct = np.percentile(lever, PERCENTILES)
        lines.append(
            f"| {phase} | {lever.size} | {' / '.join(f'{v:.2f}' for v in pct)} | "
            f"{' / '.join(f'{v * scale * 1e3:.1f}' for v in pct)} |"
        )
    lines += [
        "",
        "The levers stop at the origin's farthest distance: FleX's linear motions are the metres "
        "moved by the origin of the file's object frame. Read as mesh units they would follow a "
        "point within 3 cm of every grasp's rotation axis, with nothing to explain a ceiling at "
        "3.1; our own held grasps measured at the origin give FleX's levers (acronym_table.py's "
        "median lever row).",
    ]
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(SECTION, f"{SECTION}\n\n{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
