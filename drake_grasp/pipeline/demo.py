"""``drake-grasp demo``: optimal forces on the thesis cube and the Table 4.1 analogue."""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.force.edge_sweep import force_against_edges
from drake_grasp.force.optimizer import optimize_grasp_forces
from drake_grasp.initial.standin import InitialPose, closing_contacts
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.objects.load import load_object
from drake_grasp.pipeline.report import markdown_table


def _grasp(cube, positions, normals) -> Grasp:
    return Grasp.from_arrays(positions, normals, cube.friction, cube.torsional_friction)


def demo_grasps() -> dict[str, Grasp]:
    """The demo's two thesis-cube grasps (edge 0.05 m, mu = 0.33, gamma = 0.2, soft fingers).

    * ``centred``: the fingertips at the centres of the +-y faces;
    * ``offset``: a closing 8 mm off-centre along x, 5 mm high and yawed by 10 degrees (the
      kinematic closing of :func:`drake_grasp.initial.standin.closing_contacts`), so the two
      contacts are not opposite each other and friction must also resist the normal forces'
      moment about z.
    """
    cube = load_object("cube")
    half = 0.5 * cube.shape.size[1]
    centred = _grasp(cube, [[0, half, 0], [0, -half, 0]], [[0, 1, 0], [0, -1, 0]])
    pose = InitialPose("offset", np.array([0.008, 0.0, 0.005, math.radians(10.0)]), 100.0)
    offset = closing_contacts(cube.shape, pose)
    return {"centred": centred, "offset": _grasp(cube, offset.positions, offset.normals)}


def demo_tables(objective: str = "seed") -> str:
    """The text ``drake-grasp demo`` prints: optimal forces for the centred and the offset
    cube grasp under the cube's weight (2.0 kg), the closed-form m g / (2 mu) for the centred
    one, and the Table 4.1 analogue (normal force against s, plus the exact cone) for both."""
    cube = load_object("cube")
    wrench = cube.weight_wrench()
    lines = [
        f"drake-grasp demo: the thesis cube (edge {cube.shape.size[0]:g} m, {cube.mass:g} kg, "
        f"mu = {cube.friction:g}, gamma = {cube.torsional_friction:g}),",
        f"two soft fingers, exact friction cones, objective {objective!r}.",
        "",
    ]
    grasps = demo_grasps()
    for name, grasp in grasps.items():
        solution = optimize_grasp_forces(grasp, wrench, objective=objective)
        lines.append(f"{name} grasp:")
        for i, (p, f) in enumerate(zip(grasp.positions, solution.forces)):
            components = ", ".join(f"{v:8.3f}" for v in f)
            lines.append(
                f"  finger {i} at p_OC = ({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}) m: "
                f"[f_n, f_t1, f_t2, tau_n] = [{components}]"
            )
        lines.append(f"  solve time {solution.solve_time_s * 1e3:.2f} ms ({solution.solver_name})")
        if name == "centred":
            lines.append(f"  closed form m g / (2 mu) = {cube.two_finger_bound():.3f} N per finger")
        lines.append("")
    for name, grasp in grasps.items():
        table = force_against_edges(grasp, wrench, objective=objective)
        table = table.rename(columns={"cone": "s"}).drop(columns=["edges"])
        lines += [f"Table 4.1 analogue, {name} grasp: normal force [N] against s", ""]
        lines += [markdown_table(table), ""]
    return "\n".join(lines)
