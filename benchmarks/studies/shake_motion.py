"""Shake motion: where it comes from (issue 24's last criterion: held grasps' median `shake`
motion within 3x of FleX's on ACRONYM's table).

Runs the label's own trials (``field.label.build_tasks`` / ``label_task.trial_for`` /
``sim.trial.run_grasp_trial``, nothing copied) on a few of ACRONYM's calibration-table grasps
that FleX holds, records X_HO (the object in the hand frame,
:func:`~drake_grasp.sim.protocols.object_in_hand`) at every log row, and attributes the
protocol motion (graded.py: X_HO from the end of the closing to the end of the protocol) to
its phases: the release of the weight, the lift, the hold and each shake leg. Each phase's
row gives the net |dp| [mm] and angle [mrad] of X_HO across the phase, and the components of
dp in H (H_y is the closing line). Variants change one factor at a time (``--variants``):

* ``base``: as shipped; ``pads3``: the first point pads (3 x 3 spheres of 2e5 N/m);
  ``pivot_hand``: the rotation legs' pivot at the hand origin (the drift r (w h)^2 / 2 per
  step); ``hydro``: the contact-patch pads (``panda_hydroelastic``); :data:`VARIANTS` has the
  rest (steps, pad grids and stiffnesses, reflected inertia probes), ``a+b`` combines two.

Usage: ``python benchmarks/studies/shake_motion.py [--seed 0] [--indices 80,552,786]
[--variants base,pads3,pivot_hand,hydro] [--no-write]``. ACRONYM's file is read in place and
skipped when absent. Sized for < 10 min on a loaded 2-core machine at the defaults
(docs/simulation.md, "Shake motion: where it comes from").
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## shake motion: where it comes from"
ACRONYM = Path("/work/shared/acronym_calibration")
H5 = ACRONYM / "Table_99cf659ae2fe4b87b72437fd995483b_0.009700376721042367.h5"

VARIANTS = {
    "base": {},  # as shipped: point pads (5 x 5), 1.5 ms, the legs about the object's centre
    "pivot_hand": {"pivot": "hand"},
    "pivot_G": {"pivot": "grasp_centre"},
    "h0.5ms": {"time_step": 0.0005},
    "h0.75ms": {"time_step": 0.00075},
    "hydro": {"hand": "panda_hydroelastic"},
    # the first point pads: 3 x 3 spheres of 2e5 N/m each
    "pads3": {"pad_grid": 3, "pad": {"point_contact_stiffness": 2e5}},
    "pads3_2e6": {"pad_grid": 3, "pad": {"point_contact_stiffness": 2e6}},
    "pads3_2e4": {"pad_grid": 3, "pad": {"point_contact_stiffness": 2e4}},
    "pads5_2e5": {"pad_grid": 5, "pad": {"point_contact_stiffness": 2e5}},
    "pads7": {"pad_grid": 7},
    # probes of the hand's share of SAP's Delassus estimate (the carriage then lags the shake)
    "finger1kg": {"finger_reflected_mass": 1.0},
    "heavyhand": {"finger_reflected_mass": 1.0, "palm_reflected": 100.0},
}
MAKE_SDF = Path(__file__).resolve().parents[2] / "models" / "franka_panda_hand" / "make_sdf.py"


def pad_grid_hand(grid: int, pad: dict | None = None) -> str:
    """Register ``panda_grid<N>``: the point-pad Panda of make_sdf.py with an N x N pad grid
    (written to a temporary folder, the hand mesh linked)."""
    import importlib.util
    import tempfile

    from drake_grasp.hands import register_hand
    from drake_grasp.hands.panda import PandaHand

    spec = importlib.util.spec_from_file_location("panda_make_sdf", MAKE_SDF)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.PAD_GRID = grid
    module.POINT_PAD["point_contact_stiffness"] = module.PAD_FACE_STIFFNESS / grid**2
    module.POINT_PAD.update(pad or {})
    folder = Path(tempfile.mkdtemp(prefix="shake_motion_"))
    path = folder / f"panda_grid{grid}.sdf"
    path.write_text(module.sdf("points"))
    (folder / "hand.obj").symlink_to(MAKE_SDF.parent / "hand.obj")
    name = f"panda_grid{grid}" + "".join(f"_{k}{v:g}" for k, v in (pad or {}).items())
    register_hand(name, lambda: PandaHand.from_model(model_url=path.as_uri(), pad_model="points"))
    return name


def tasks_for(seed: int, sample: int):
    """The label's tasks for a seeded ``sample`` of the table (as ``acronym_table.py``)."""
    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import LabelOptions, build_tasks

    grasps = read_grasps(str(H5), mesh_root=str(ACRONYM)).sample(sample, seed)
    return build_tasks(grasps, LabelOptions(protocol="shake", hand="panda"))


def trial_of(task, variant: dict):
    from drake_grasp.field.label_task import task_preset, trial_for

    trial = trial_for(task, task_preset(task), task.squeeze)
    changes = dict(variant)
    changes.pop("finger_reflected_mass", None)
    changes.pop("palm_reflected", None)
    if "pad_grid" in changes:
        changes["hand"] = pad_grid_hand(changes.pop("pad_grid"), changes.pop("pad", None))
    if "pivot" in changes:
        trial.shake = dataclasses.replace(trial.shake, pivot=changes.pop("pivot"))
    return dataclasses.replace(trial, **changes)


def run_recorded(trial, finger_reflected_mass=None, palm_reflected=None):
    """(result, [(time, phase, X_HO)]) of one trial, X_HO at every log row; with
    ``finger_reflected_mass`` [kg] the finger actuators get that reflected inertia (rotor
    inertia x gear ratio^2, context parameters: the probe of the finger's share of SAP's
    friction regularisation)."""
    from drake_grasp.sim import protocols, scene, trial_runner
    from drake_grasp.sim.trial import run_grasp_trial

    trace, contacts = [], []
    record = trial_runner.TrialRunner.record
    apply = scene.Scene.apply_parameters

    def recording(runner):
        record(runner)
        trace.append((runner.root.get_time(), runner.phase, protocols.object_in_hand(runner)))
        if runner.phase == "hold" and not contacts:
            plant = runner.scene.plant
            results = plant.get_contact_results_output_port().Eval(runner.plant_context)
            contacts.append(results.num_point_pair_contacts())

    def applying(self, root):
        apply(self, root)
        ctx = self.plant.GetMyMutableContextFromRoot(root)
        for index in self.plant.GetJointActuatorIndices(self.gripper):
            actuator = self.plant.get_joint_actuator(index)
            palm = actuator.name().startswith("palm_")
            if not palm or palm_reflected is not None:
                actuator.SetGearRatio(ctx, 1.0)
                value = palm_reflected if palm else finger_reflected_mass
                actuator.SetRotorInertia(ctx, float(value))

    trial_runner.TrialRunner.record = recording
    if finger_reflected_mass is not None:
        scene.Scene.apply_parameters = applying
    try:
        result = run_grasp_trial(trial)
    finally:
        trial_runner.TrialRunner.record = record
        scene.Scene.apply_parameters = apply
    result.hold_point_contacts = contacts[0] if contacts else 0
    return result, trace


def attribute(trace) -> list[tuple[str, float, float, np.ndarray]]:
    """(phase, |dp| [m], angle [rad], dp in H [m], rotation axis in H) for every phase after
    the closing, X_HO compared at the phases' ends; the first entry's start is the closing's
    end (the last row before ``release``)."""
    phases = [p for _, p, _ in trace]
    if "release" not in phases:
        return []
    first = phases.index("release")
    ends = {}
    for i in range(first, len(trace)):
        ends[trace[i][1]] = i
    out, start = [], trace[first - 1][2]
    for phase, i in sorted(ends.items(), key=lambda kv: kv[1]):
        end = trace[i][2]
        out.append((phase, *change(start, end)))
        start = end
    out.append(("total", *change(trace[first - 1][2], trace[-1][2])))
    return out


def change(start, end):
    """(|dp|, angle, dp in H, rotation axis in H) from X_HO ``start`` to ``end``."""
    from drake_grasp.sim.protocols import relative_motion

    dp, angle = relative_motion(start, end)
    axis_O = (start.rotation().inverse() @ end.rotation()).ToAngleAxis().axis()
    axis_H = start.rotation().matrix() @ np.asarray(axis_O)
    return dp, angle, end.translation() - start.translation(), axis_H


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sample", type=int, default=30, help="the seeded sample drawn from")
    parser.add_argument("--grasps", type=int, default=4, help="without --indices: FleX-held")
    parser.add_argument("--indices", default="80,552,786", help="grasp indices ('': FleX-held)")
    parser.add_argument(
        "--variants", default="base,pads3,pivot_hand,hydro", help="VARIANTS names, a+b combines"
    )
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    if not H5.exists():
        print(f"skipped: {H5} is absent")
        return 0
    variants = args.variants.split(",")
    tasks = tasks_for(args.seed, args.sample)
    if args.indices:
        wanted = {int(i) for i in args.indices.split(",")}
        tasks = [t for t in tasks if t.grasp_index in wanted]
    else:
        tasks = [t for t in tasks if t.source_label == 1][: args.grasps]
    phases = ["release", "lift", "hold"] + [
        f"shake_{kind}_{axis}" for kind in ("translate", "rotate") for axis in "xyz"
    ]
    lines = [
        f"ACRONYM's table, seed {args.seed}'s sample of {args.sample}, grasps "
        f"{[t.grasp_index for t in tasks]} (FleX holds them). Each cell: the net motion of X_HO "
        "across the phase, |dp| [mm] / angle [mrad] (the total: graded.py's protocol motion); "
        "`contacts`: point contacts as the hold starts; the variants are `VARIANTS` of the "
        'script (docs/simulation.md, "Shake motion: where it comes from").',
        "",
        "| grasp | variant | verdict | CPU s | contacts | "
        + " | ".join(
            p.replace("shake_", "").replace("translate", "tr").replace("rotate", "rot")
            for p in phases
        )
        + " | total |",
        "|" + "---|" * (len(phases) + 6),
    ]
    totals: dict[str, list] = {v: [] for v in variants}
    for task in tasks:
        for name in variants:
            start = time.process_time()
            variant = {k: v for part in name.split("+") for k, v in VARIANTS[part].items()}
            reflected = variant.get("finger_reflected_mass")
            result, trace = run_recorded(
                trial_of(task, variant), reflected, variant.get("palm_reflected")
            )
            cpu = time.process_time() - start
            parts = {phase: (dp, angle) for phase, dp, angle, _, _ in attribute(trace)}
            verdict = "held" if result.held else "dropped"
            cells = [
                f"{parts[p][0] * 1e3:.2f} / {parts[p][1] * 1e3:.1f}" if p in parts else "-"
                for p in [*phases, "total"]
            ]
            row = f"| {task.grasp_index} | {name} | {verdict} | {cpu:.0f} | "
            row += f"{result.hold_point_contacts} | " + " | ".join(cells) + " |"
            lines.append(row)
            print(row, flush=True)
            if result.held:
                totals[name].append((result.motion_protocol_linear, result.motion_protocol_angular))
    lines.append("")
    lines.append("| variant | held | median protocol motion of held [mm, rad] |")
    lines.append("|---|---|---|")
    for name in variants:
        m = np.array(totals[name]) if totals[name] else np.full((1, 2), np.nan)
        lines.append(
            f"| {name} | {len(totals[name])}/{len(tasks)} | {np.median(m[:, 0]) * 1e3:.2f}, "
            f"{np.median(m[:, 1]):.3f} |"
        )
    print("\n".join(lines[-len(variants) - 2 :]))
    if not args.no_write:
        from results_md import RESULTS

        write_section(SECTION, "\n".join([SECTION, "", *lines]) + "\n", RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
