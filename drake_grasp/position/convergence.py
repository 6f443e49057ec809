"""Residual histories of the position controllers, one start and parametrisation at a time
(the data behind Fig. 5.2 and the analysis notebook's convergence plot)."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from drake_grasp.position.optimize import optimize_contact_positions


def convergence_histories(
    shape,
    initial_positions: Sequence,
    parametrizations: Sequence[str] = ("spherical", "pole_free"),
    controller: str = "switching",
    **options,
) -> pd.DataFrame:
    """Residual histories of the position controller for each start and parametrisation:
    the thesis' sphere-coordinate Algorithms 1-2 (``"spherical"``) against the pole-free
    tangent-basis descent (``"pole_free"``). Columns: ``grasp``, ``parametrization``,
    ``iteration``, ``force_residual``, ``moment_residual`` (3.1, 3.3) and ``converged``."""
    frames = []
    for index, positions in enumerate(initial_positions):
        for parametrization in parametrizations:
            solution = optimize_contact_positions(
                shape,
                positions,
                controller=controller,
                parametrization=parametrization,
                **options,
            )
            history = solution.history[["iteration", "force_residual", "moment_residual"]].copy()
            history.insert(0, "parametrization", parametrization)
            history.insert(0, "grasp", index)
            history["converged"] = bool(solution.converged)
            frames.append(history)
    return pd.concat(frames, ignore_index=True)
