"""The results of the position drivers: one grasp (:class:`PositionSolution`, with its
per-step history) and a batch (:class:`BatchPositionSolution`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = ["BatchPositionSolution", "PositionSolution"]


@dataclass(eq=False)
class PositionSolution:
    """Result of :func:`~drake_grasp.position.optimize.optimize_contact_positions`.

    Attributes:
        positions: (n, 3) final contact positions on the surface (all n input contacts; lifted
            fingers keep their start positions).
        normals: (n, 3) outward normals there.
        force_residual: eps_f of the active contacts (3.1).
        moment_residual: eps_tau of the active contacts (3.3), unscaled [m^2].
        scaled_moment_residual: eps_tau / L^2, the value compared to ``tol``.
        iterations: controller steps taken (including those of a lift search's final run).
        converged: the residuals required by the controller are <= tol.
        history: DataFrame with columns iteration, phase, force_residual, moment_residual
            (unscaled), scaled_moment_residual, step, accepted, alternation, escape,
            escape_contact, escape_kind; row 0 is the start. An escape row's residuals are
            those after the escape.
        stalled: the iteration stopped at a stationary point above tolerance (no acceptable
            step, or no decrease for ``stall_iterations`` steps).
        lift_suggestion: for a stalled grasp with >= 3 contacts, the index (or tuple of
            indices) of the finger(s) whose removal lets the others reach UFE (6.1.2); None if
            not stalled or no subset converges.
        lifted: indices of fingers actually lifted (``lift="auto"``), else ().
        active: indices of the contacts that the residuals refer to.
        normal_model: ``"faces"`` (a mesh's own face normals, edge and vertex cones; the
            default on meshes with two contacts), ``"faces_smoothed"`` (the same result, with
            the controllers' stage run on the interpolated field: ``smoothing=True``) or
            ``"smooth"`` (the shape's normal field, interpolated on a mesh).
        face_angles_deg: on a mesh, per contact the angle between its normal and the nearest
            face normal at it, 0 inside an edge's or vertex's cone (else ()).
        remedy: on ``normal_model="faces"``, the stage that found the equilibrium
            (``"polish"``, ``"pinch"``, ``"start"``, ``"restart"``; ``"none"``: no
            equilibrium; docs/position_optimization.md).
    """

    positions: np.ndarray
    normals: np.ndarray
    force_residual: float
    moment_residual: float
    scaled_moment_residual: float
    iterations: int
    converged: bool
    history_rows: list = field(repr=False, default_factory=list)
    stalled: bool = False
    lift_suggestion: int | tuple[int, ...] | None = None
    lifted: tuple[int, ...] = ()
    active: tuple[int, ...] = field(default_factory=tuple)
    controller: str = "switching"
    parametrization: str = "pole_free"
    length: float = 1.0
    normal_model: str = "smooth"
    face_angles_deg: tuple[float, ...] = ()
    remedy: str = ""
    _history: pd.DataFrame | None = field(default=None, repr=False)

    @property
    def escapes(self) -> list[tuple[int, int, str]]:
        """The escapes taken: (iteration, contact index, kind) per escape, in order (the rows
        of ``history`` with ``escape`` True)."""
        return [(row[0], row[8], row[9]) for row in self.history_rows if row[7]]

    @property
    def history(self) -> pd.DataFrame:
        """The per-iteration DataFrame (built on first access from ``history_rows``)."""
        if self._history is None:
            self._history = history_frame(self.history_rows, self.length)
        return self._history


@dataclass(eq=False)
class BatchPositionSolution:
    """Result of :func:`~drake_grasp.position.batch.optimize_contact_positions_batch` for B
    grasps (arrays over grasps)."""

    positions: np.ndarray  # (B, n, 3)
    normals: np.ndarray  # (B, n, 3)
    force_residual: np.ndarray  # (B,)
    moment_residual: np.ndarray  # (B,) unscaled [m^2]
    scaled_moment_residual: np.ndarray  # (B,)
    iterations: np.ndarray  # (B,) int
    converged: np.ndarray  # (B,) bool
    stalled: np.ndarray  # (B,) bool
    escapes: np.ndarray | None = None  # (B,) int: escapes taken per grasp


def start_row(eps_f: float, eps_tau: float) -> tuple:
    """Row 0 of a history (the start, no step taken)."""
    return (0, "start", eps_f, eps_tau, 0.0, True, False, False, -1, "")


def history_frame(rows, length: float) -> pd.DataFrame:
    """The history rows (iteration, phase, eps_f, eps_tau~, step, accepted, alternation,
    escape, escape_contact, escape_kind) as a DataFrame."""
    columns = list(zip(*rows))
    scaled = np.array(columns[3], dtype=float)
    return pd.DataFrame(
        {
            "iteration": np.array(columns[0], dtype=int),
            "phase": np.array(columns[1], dtype=object),
            "force_residual": np.array(columns[2], dtype=float),
            "moment_residual": scaled * length**2,
            "scaled_moment_residual": scaled,
            "step": np.array(columns[4], dtype=float),
            "accepted": np.array(columns[5], dtype=bool),
            "alternation": np.array(columns[6], dtype=bool),
            "escape": np.array(columns[7], dtype=bool),
            "escape_contact": np.array(columns[8], dtype=int),
            "escape_kind": np.array(columns[9], dtype=object),
        }
    )
