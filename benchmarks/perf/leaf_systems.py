"""Cost of the LeafSystems in drake_grasp.sim, each as a ratio to a baseline run in the
same process (appends a ``## systems`` section to RESULTS.md).

1. GraspForceController: one periodic update (ports + Grasp from the readings + solve)
   against the bare ``GraspForceOptimizer.solve`` of the same grasp, and against building a
   new optimiser per update (what building once avoids).
2. ResidualGraspController: one periodic update against the bare
   ``ContactPositionController.step``.
3. In the loop: the closed-loop pinch of tests/test_systems.py (2 kg cube, sensor -> force
   controller -> fingers, SAP, 1 ms) against the same plant driven by a constant force
   (no sensor, no controller): the sensor's and controller's share of the simulation.

Usage: python benchmarks/perf/leaf_systems.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: results_md
from results_md import write_section

SECTION = "## systems"
HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent / "tests"))


# CPU time of this (single-threaded) process: on the shared 2-core machine wall time also
# counts the other engineers' processes.
clock = time.process_time


def _best_per_call(function, repeats: int, rounds: int = 5) -> float:
    best = float("inf")
    for _ in range(rounds):
        start = clock()
        for _ in range(repeats):
            function()
        best = min(best, (clock() - start) / repeats)
    return best


def bench_force_controller(repeats: int) -> dict:
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform
    from test_systems import MASS, MU, _antipodal, _force_controller

    from drake_grasp.force.optimizer import GraspForceOptimizer
    from drake_grasp.mechanics.contact import ContactModel
    from drake_grasp.mechanics.grasp import Grasp

    controller = _force_controller(initial_force=1.0)
    context = controller.CreateDefaultContext()
    readings = _antipodal()
    controller.get_finger_contacts_input_port().FixValue(context, AbstractValue.Make(readings))
    controller.get_object_pose_input_port().FixValue(context, AbstractValue.Make(RigidTransform()))
    state = context.get_mutable_discrete_state()

    def update():
        controller.UpdateForceCommand(context, state)

    grasp = Grasp(
        [r.to_contact(ContactModel.SOFT_FINGER) for r in readings], MU, 0.2, (0.0, 0.0, 0.0)
    )
    wrench = np.array([0.0, 0.0, -MASS * 9.81, 0.0, 0.0, 0.0])
    optimizer = GraspForceOptimizer(2, ContactModel.SOFT_FINGER, objective="l2")

    def bare():
        optimizer.solve(grasp, wrench)

    def rebuild():
        GraspForceOptimizer(2, ContactModel.SOFT_FINGER, objective="l2").solve(grasp, wrench)

    update()
    assert controller.get_solve_ok_output_port().Eval(context)[0] == 1.0
    t_update = _best_per_call(update, repeats)
    t_bare = _best_per_call(bare, repeats)
    t_rebuild = _best_per_call(rebuild, max(1, repeats // 4))
    return {"update": t_update, "bare": t_bare, "rebuild": t_rebuild}


def bench_residual_controller(repeats: int) -> dict:
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform
    from test_systems import ADJACENT, _residual_controller

    controller = _residual_controller(ADJACENT)
    context = controller.CreateDefaultContext()
    controller.get_object_pose_input_port().FixValue(context, AbstractValue.Make(RigidTransform()))
    reference = controller.controller
    lam = reference.initial_step_size(ADJACENT)
    values = context.get_mutable_discrete_state()

    start = context.get_discrete_state().Clone()

    def update():  # always from the same (unconverged) start: one force-phase step
        context.SetDiscreteState(start)
        controller.UpdateTargets(context, values)

    def bare():
        reference.step(ADJACENT, lam)

    t_update = _best_per_call(update, repeats)
    t_bare = _best_per_call(bare, repeats)
    return {"update": t_update, "bare": t_bare}


def bench_closed_loop(duration: float) -> dict:
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    from test_systems import F_STAR, _pinch, _pinch_sdf

    def baseline():
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")
        plant, _ = AddMultibodyPlant(config, builder)
        Parser(plant).AddModelsFromString(_pinch_sdf(), "sdf")
        plant.Finalize()
        force = 1.08 * F_STAR
        source = builder.AddSystem(ConstantVectorSource(np.array([-force, force])))
        builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
        return Simulator(builder.Build())

    def wall(simulator):
        simulator.Initialize()
        start = clock()
        simulator.AdvanceTo(duration)
        return clock() - start

    t_base = min(wall(baseline()) for _ in range(3))
    t_loop = min(wall(_pinch(0.33)[0]) for _ in range(3))
    return {"baseline": t_base, "loop": t_loop, "duration": duration}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--no-write", action="store_true", help="do not append to RESULTS.md")
    args = parser.parse_args()
    repeats = 50 if args.quick else 400
    force = bench_force_controller(repeats)
    residual = bench_residual_controller(repeats)
    loop = bench_closed_loop(0.5 if args.quick else 2.0)
    rtr_base = loop["duration"] / loop["baseline"]
    rtr_loop = loop["duration"] / loop["loop"]
    lines = [
        "## systems",
        "",
        "CPU time of this process, best of 5 rounds (closed loop: best of 3); ratios against a"
        " baseline in the same process: absolute times vary with the load, the ratios much"
        " less. RTR = simulated time / CPU time.",
        "",
        "| measurement | time | baseline | ratio |",
        "|---|---|---|---|",
        f"| GraspForceController update vs bare GraspForceOptimizer.solve "
        f"| {force['update'] * 1e3:.3f} ms | {force['bare'] * 1e3:.3f} ms "
        f"| {force['update'] / force['bare']:.2f}x |",
        f"| new optimiser per update (avoided) vs controller update "
        f"| {force['rebuild'] * 1e3:.3f} ms | {force['update'] * 1e3:.3f} ms "
        f"| {force['rebuild'] / force['update']:.2f}x |",
        f"| ResidualGraspController update vs bare ContactPositionController.step "
        f"| {residual['update'] * 1e3:.3f} ms | {residual['bare'] * 1e3:.3f} ms "
        f"| {residual['update'] / residual['bare']:.2f}x |",
        f"| closed-loop pinch {loop['duration']:.1f} s (sensor + force controller at 100 Hz) "
        f"vs constant force, SAP 1 ms | {loop['loop']:.3f} s (RTR {rtr_loop:.1f}x) "
        f"| {loop['baseline']:.3f} s (RTR {rtr_base:.1f}x) "
        f"| {loop['loop'] / loop['baseline']:.2f}x |",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
