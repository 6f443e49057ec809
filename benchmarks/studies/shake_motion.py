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

* ``base``: the preset as shipped; ``pivot_hand``: the rotation legs about the hand origin
  (the chord drift r (w h)^2 / 2 per step); ``h0.5ms``: a third of the step;
  ``hydro``: the contact-patch pads (``panda_hydroelastic``).

Usage: ``python benchmarks/studies/shake_motion.py [--seed 0] [--grasps 4]
[--variants base,pivot_hand] [--no-write]``. ACRONYM's file is read in place and skipped when
absent. Sized for < 10 min on a loaded 2-core machine at the defaults.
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
    "base": {},
    "pivot_hand": {"pivot": "hand"},
    "pivot_G": {"pivot": "grasp_centre"},
    "h0.5ms": {"time_step": 0.0005},
    "h5ms": {"time_step": 0.005},
    "hydro": {"hand": "panda_hydroelastic"},
    "finger1kg": {"finger_reflected_mass": 1.0},
    "heavyhand": {"finger_reflected_mass": 1.0, "palm_reflected": 100.0},
    "h0.25ms": {"time_step": 0.00025},
    "grid5": {"pad_grid": 5},
    "grid7": {"pad_grid": 7},
    "grid3": {"pad_grid": 3},
    "tau20ms": {"pad_grid": 3, "pad": {"relaxation_time": 0.02}},
    "k2e6": {"pad_grid": 3, "pad": {"point_contact_stiffness": 2e6}},
    "k2e4": {"pad_grid": 3, "pad": {"point_contact_stiffness": 2e4}},
    "grid5face": {"pad_grid": 5, "pad": {"point_contact_stiffness": 2e5 * 9 / 25}},
    "grid7face": {"pad_grid": 7, "pad": {"point_contact_stiffness": 2e5 * 9 / 49}},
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
    parser.add_argument("--grasps", type=int, default=4, help="FleX-held grasps of the sample")
    parser.add_argument("--skip", type=int, default=0, help="skip the first N FleX-held grasps")
    parser.add_argument("--indices", default="", help="grasp indices (default: FleX-held)")
    parser.add_argument("--variants", default="base,pivot_hand")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    if not H5.exists():
        print(f"skipped: {H5} is absent")
        return 0
    variants = args.variants.split(",")
    tasks = [t for t in tasks_for(args.seed, args.sample) if t.source_label == 1]
    tasks = tasks[args.skip : args.skip + args.grasps]
    if args.indices:
        wanted = [int(i) for i in args.indices.split(",")]
        tasks = [t for t in tasks_for(args.seed, args.sample) if t.grasp_index in wanted]
    lines = [
        f"ACRONYM's table, seed {args.seed} sample of {args.sample}, FleX-held grasps "
        f"{[t.grasp_index for t in tasks]}; per phase the net motion of X_HO across it, "
        "|dp| [mm] (dp in H: x, y = the closing line, z = the approach) / angle [mrad].",
        "",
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
            parts = attribute(trace)
            held = "held" if result.held else f"dropped ({result.outcome.failed_at})"
            lines.append(
                f"grasp {task.grasp_index}, {name}: {held}, {cpu:.0f} s CPU, "
                f"{result.hold_point_contacts} point contacts as the hold starts"
            )
            lines.append("")
            lines.append("| phase | dp mm | dp_H (x, y, z) mm | angle mrad | axis in H |")
            lines.append("|---|---|---|---|---|")
            for phase, dp, angle, d, axis in parts:
                lines.append(
                    f"| {phase} | {dp * 1e3:.2f} | {d[0] * 1e3:+.2f}, {d[1] * 1e3:+.2f}, "
                    f"{d[2] * 1e3:+.2f} | {angle * 1e3:.1f} | "
                    f"{axis[0]:+.2f}, {axis[1]:+.2f}, {axis[2]:+.2f} |"
                )
            lines.append("")
            if result.held:
                totals[name].append((result.motion_protocol_linear, result.motion_protocol_angular))
            print("\n".join(lines[-len(parts) - 5 :]), flush=True)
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
