"""The Table 4.1 sweep: optimal normal force against the number s of pyramid edges."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from drake_grasp.errors import InaccurateSolutionError, InfeasibleGraspError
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
    non-increasing along s = 4, 8, 16, ... and bounded below by the exact row. A row with no
    admissible forces, or whose solution fails the optimiser's accuracy check (a coarse
    pyramid can need forces hundreds of times the load, where the solver's tolerance is no
    longer small against it), holds NaN and says so in ``status`` (``ok``, ``infeasible``,
    ``inaccurate``): the sweep is a report, and one row it cannot give does not stop a grasp.
    Columns: ``cone``, ``edges`` (0 for exact), ``finger_<i>`` (N), ``mean`` (N), ``status``.
    """
    rows = []
    for cone, s in [("pyramid", int(s)) for s in edges] + [("lorentz", 0)]:
        try:
            kwargs = {"edges": s} if cone == "pyramid" else {}
            solution = optimize_grasp_forces(
                grasp, external_wrench, cone=cone, objective=objective, solver=solver, **kwargs
            )
            forces, status = np.asarray(solution.normal_forces, dtype=float), "ok"
        except InfeasibleGraspError:
            forces, status = np.full(grasp.num_contacts, np.nan), "infeasible"
        except InaccurateSolutionError:
            forces, status = np.full(grasp.num_contacts, np.nan), "inaccurate"
        row = {"cone": str(s) if cone == "pyramid" else "exact", "edges": s}
        row.update({f"finger_{i}": float(f) for i, f in enumerate(forces)})
        row["mean"] = float(np.mean(forces))
        row["status"] = status
        rows.append(row)
    return pd.DataFrame(rows)
