"""What the position controllers share: the phases and the evaluated state of a batch.

The phases of the controllers (thesis 3.4, 3.32-3.33) are the force residual descent, the
moment residual descent, the null-space step (the force step plus the moment step within the
force residual's null space) and convergence. :data:`PHASE_NAMES` is the one list of their
names (``ControllerStep.phase``, the history, the ResidualGraspController's ``phase``); the
public codes ``Phase.FORCE`` ... ``Phase.CONVERGED`` index it. ``Phase.NULL_SPACE_MOMENT``
(the null-space controller's pure moment step once ``||f|| <= beta``) is internal: it is
reported as ``Phase.NULL_SPACE``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

PHASE_FORCE = "force"
PHASE_MOMENT = "moment"
PHASE_NULL_SPACE = "null_space"
PHASE_CONVERGED = "converged"
PHASE_NAMES = (PHASE_FORCE, PHASE_MOMENT, PHASE_NULL_SPACE, PHASE_CONVERGED)


class Phase(IntEnum):
    """Phase codes, stored in the controllers' per-grasp arrays (the first four index
    :data:`PHASE_NAMES`)."""

    FORCE = 0
    MOMENT = 1
    NULL_SPACE = 2
    CONVERGED = 3
    NULL_SPACE_MOMENT = 4

    @classmethod
    def public(cls, codes: np.ndarray) -> np.ndarray:
        """``codes`` with the internal ``NULL_SPACE_MOMENT`` reported as ``NULL_SPACE``."""
        return np.where(codes == cls.NULL_SPACE_MOMENT, cls.NULL_SPACE, codes)


@dataclass
class BatchState:
    """Evaluated state of a batch of grasps (B grasps, n contacts)."""

    positions: np.ndarray  # (B, n, 3)
    normals: np.ndarray  # (B, n, 3)
    f: np.ndarray  # (B, 3)
    tau: np.ndarray  # (B, 3)
    eps_f: np.ndarray  # (B,)
    eps_tau: np.ndarray  # (B,) scaled by 1/L^2

    def take(self, rows: np.ndarray) -> BatchState:
        """The grasps ``rows`` of the batch."""
        return BatchState(
            self.positions[rows],
            self.normals[rows],
            self.f[rows],
            self.tau[rows],
            self.eps_f[rows],
            self.eps_tau[rows],
        )


def contact_frames(shape, state: BatchState):
    """Tangent bases t1, t2 (B, n, 3) and curvature K (B, n, 2, 2) at a batch's contacts."""
    flat = state.positions.reshape(-1, 3)
    b, n, _ = state.positions.shape
    t1, t2 = shape.tangent_frame(flat)
    curvature = np.asarray(shape.curvature(flat), dtype=float).reshape(b, n, 2, 2)
    return (
        np.asarray(t1, dtype=float).reshape(b, n, 3),
        np.asarray(t2, dtype=float).reshape(b, n, 3),
        curvature,
    )
