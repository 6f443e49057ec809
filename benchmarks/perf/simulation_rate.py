"""Real-time rate and wall time per grasp trial (issue 4, section 5), against a baseline run in
the same process: the bare plant (same models, SAP at 1 ms, fixed inputs, no Python systems)
squeezing the cube. Replaces the ``## simulation`` section of RESULTS.md.

Real-time rate = simulated seconds / seconds of the simulation loop. "cpu" rates divide by this
process's CPU time instead of the wall clock, which is less sensitive to other processes on a
shared machine. Drake's simulation is single-threaded, so this runs on one core.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

from drake_grasp import GraspTrial, run_grasp_trial
from drake_grasp.hands import load_hand
from drake_grasp.model_io.packages import configure_parser
from drake_grasp.objects.load import load_object
from drake_grasp.sim.scene import TABLE_URL, object_pose_transform

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
SECTION = "## simulation"


def bare_plant_rate(duration: float) -> tuple[float, float]:
    """(wall RTR, cpu RTR) of the bare plant holding the cube with a constant 32 N squeeze."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"), builder
    )
    parser = configure_parser(Parser(plant))
    cube = load_object("cube")
    (gripper,) = parser.AddModels(url=load_hand().model_url)
    parser.AddModels(url=TABLE_URL)
    parser.AddModels(url=cube.model_url)
    plant.mutable_gravity_field().set_enabled(gripper, False)
    plant.Finalize()
    plant.SetDefaultFloatingBaseBodyPose(
        plant.GetBodyByName("cube"), object_pose_transform(cube.rest_pose)
    )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    q = np.array([0.0, 0.0, 0.1255, 0.0, 0.03, 0.03])
    plant.SetPositions(context, gripper, q)
    desired = np.zeros(12)
    desired[:4] = q[:4]
    plant.get_desired_state_input_port(gripper).FixValue(context, desired)
    plant.get_actuation_input_port(gripper).FixValue(context, [0, 0, 0, 0, -32.0, -32.0])
    simulator.AdvanceTo(0.3)  # close and settle
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(0.3 + duration)
    return duration / (time.perf_counter() - wall), duration / (time.process_time() - cpu)


def trial_rate(trial: GraspTrial) -> tuple[float, float, float, float, str]:
    """(wall RTR, cpu RTR, wall time per trial incl. build, simulated time, status)."""
    result = run_grasp_trial(trial)
    return (
        result.real_time_rate,
        result.cpu_real_time_rate,
        result.wall_time_s,
        result.simulated_time_s,
        f"{result.status}, held={result.held}",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-write", action="store_true", help="do not write RESULTS.md")
    args = parser.parse_args()
    trials = {
        "centred cube trial (close, lift 10 cm in 2 s, hold 2 s), 32.1 N": GraspTrial(
            squeeze_force=32.1
        ),
        "closed loop: regrasp (ResidualGraspController) + GraspForceController": GraspTrial(
            initial_gripper_pose=[0.0, 0.0, 0.0, 0.6],
            squeeze_force=40.0,
            use_residual_controller=True,
            use_force_controller=True,
        ),
    }
    rows = []
    best_bare = max(bare_plant_rate(2.0) for _ in range(args.rounds))
    for name, trial in trials.items():
        runs = [trial_rate(trial) for _ in range(args.rounds)]
        best = max(runs, key=lambda r: r[0])
        rows.append((name, best))
        print(name, best, flush=True)
    print("bare plant", best_bare)
    lines = [
        SECTION,
        "",
        f"Best of {args.rounds} rounds, SAP, time step 1 ms, one core. Baseline: the bare plant "
        "(same models, fixed inputs, no Python systems) holding the cube, in the same process: "
        f"real-time rate {best_bare[0]:.2f}x wall, {best_bare[1]:.2f}x cpu.",
        "",
        "| trial | real-time rate (wall) | (cpu) | ratio to bare plant (cpu) | wall time per "
        "trial | simulated | outcome |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (rtr, cpu_rtr, wall, sim, outcome) in rows:
        lines.append(
            f"| {name} | {rtr:.2f}x | {cpu_rtr:.2f}x | {cpu_rtr / best_bare[1]:.2f} | "
            f"{wall:.2f} s | {sim:.2f} s | {outcome} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
