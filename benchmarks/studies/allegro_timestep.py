"""The Allegro's trials at the batch's 3 ms SAP step against 1 ms (issue 17): the cube and the
soup-can brackets of tests/test_allegro.py, the same verdicts, forces and slip, at what CPU.

For each object and force command (the cube at 0.3 kg: the optimised forces with margin 0.15,
the same x 0.8, the 8 N squeeze; the standing soup can: the optimised forces, x 0.75), one
trial at each time step (``run_grasp_trial``, lift 0.1 m in 1 s, hold 1 s, the scene reused),
the 1 ms trial first. CPU per trial is this process's, the 3 ms one as a ratio to the 1 ms one
of the same row.

Usage: ``python benchmarks/studies/allegro_timestep.py``; writes the section
``## allegro: time step`` of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE))
from results_md import write_section  # noqa: E402

SECTION = "## allegro: time step"
SOUP_CAN = "package://drake_models/ycb/005_tomato_soup_can.sdf"
CUBE_PINCH = [[0.0, -0.025, 0.0], [-0.012, 0.025, 0.0], [0.012, 0.025, 0.0]]
STEPS = (1e-3, 3e-3)


def main() -> None:
    os.environ.setdefault("DRAKE_MODELS_PATH", str(HERE.parents[1] / "shared" / "drake_models"))
    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.sim.fingertip_plan import pinch_targets
    from drake_grasp.trials import grasp_object

    can = grasp_object(GraspTrial(object=SOUP_CAN, hand="allegro"))  # standing
    cube = dict(object="cube", mass=0.3, contact_targets=CUBE_PINCH, safety_margin=0.15)
    soup = dict(object=SOUP_CAN, contact_targets=pinch_targets(can).tolist(), safety_margin=0.15)
    cases = [
        ("cube 0.3 kg", "optimised", {**cube, "force_mode": "optimized"}),
        ("cube 0.3 kg", "optimised x 0.8", {**cube, "force_mode": "optimized", "force_scale": 0.8}),
        ("cube 0.3 kg", "squeeze 8 N", {**cube, "squeeze_force": 8.0}),
        ("soup can", "optimised", {**soup, "force_mode": "optimized", "replan": False}),
        ("soup can", "optimised x 0.75", {**soup, "force_mode": "optimized", "replan": False,
                                           "force_scale": 0.75}),
    ]  # fmt: skip
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    lines = [
        SECTION,
        "",
        f"Started {started}: the Allegro's trial brackets "
        "(tests/test_allegro.py) through `run_grasp_trial` at a 1 ms and at the batch's 3 ms "
        "SAP step (lift 0.1 m in 1 s, hold 1 s, the scene reused). Measured normal forces "
        "(thumb / index / middle, the mean of the last 0.2 s), slip over the hold, CPU per "
        "trial of this process, the 3 ms trial's as a ratio to the 1 ms trial's.",
        "",
        "| object | forces | held 1 ms / 3 ms | measured 1 ms [N] | measured 3 ms [N] "
        "| slip 1 ms / 3 ms [mm] | CPU 1 ms / 3 ms [s] | CPU 3 ms / 1 ms |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for obj, label, fields in cases:
        runs = []
        for step in STEPS:
            trial = GraspTrial(hand="allegro", time_step=step, lift_duration=1.0,
                               hold_duration=1.0, reuse_scene=True, **fields)  # fmt: skip
            run_grasp_trial(trial)  # the scene built and warm: the second trial is measured
            cpu = time.process_time()
            result = run_grasp_trial(trial)
            runs.append((result, time.process_time() - cpu))
        (a, ca), (b, cb) = runs
        forces = [" / ".join(f"{f:.2f}" for f in r.normal_forces) for r in (a, b)]
        slips = " / ".join("-" if not r.held else f"{r.slip * 1e3:.2f}" for r in (a, b))
        lines.append(
            f"| {obj} | {label} | {'yes' if a.held else 'no'} / {'yes' if b.held else 'no'} "
            f"| {forces[0]} | {forces[1]} | {slips} | {ca:.2f} / {cb:.2f} | {cb / ca:.2f} |"
        )
        print(lines[-1], flush=True)
    write_section(SECTION, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
