"""The Table 4.1 sweep: optimal normal force against the number s of pyramid edges."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from drake_grasp.errors import InfeasibleGraspError
from drake_grasp.force.optimizer import optimize_grasp_forces
from drake_grasp.mechanics.grasp import Grasp

DEFAULT_EDGES = (4, 8, 16, 32, 64)


def force_against_edges(
    grasp: Grasp,
    external_wrench,
    edges: Sequence[int] = DEFAULT_EDGES,
    objective: str = "seed",
    solver: str = "clarabel",
) -> pd.DataFrame:
    """The Table 4.1 analogue: optimal normal force per contact for inscribed pyramids with
    s = ``edges`` and for the exact cone (last row, ``cone = "exact"``).

    Each row solves (4.21)/(4.25) (pyramid, ``cone="pyramid"``) or the second-order cone
    program (exact, ``cone="lorentz"``) with the thesis objective (4.14/4.15) by default.
    Because the pyramids are inscribed and doubling s keeps the old edges, the rows are
    non-increasing along s = 4, 8, 16, ... and bounded below by the exact row. An
    infeasible row holds NaN. Columns: ``cone``, ``edges`` (0 for exact), ``finger_<i>`` (N),
    ``mean`` (N).
    """
    rows = []
    for cone, s in [("pyramid", int(s)) for s in edges] + [("lorentz", 0)]:
        try:
            kwargs = {"edges": s} if cone == "pyramid" else {}
            solution = optimize_grasp_forces(
                grasp, external_wrench, cone=cone, objective=objective, solver=solver, **kwargs
            )
            forces = np.asarray(solution.normal_forces, dtype=float)
        except InfeasibleGraspError:
            forces = np.full(grasp.num_contacts, np.nan)
        row = {"cone": str(s) if cone == "pyramid" else "exact", "edges": s}
        row.update({f"finger_{i}": float(f) for i, f in enumerate(forces)})
        row["mean"] = float(np.mean(forces))
        rows.append(row)
    return pd.DataFrame(rows)
