"""What the position controllers share: the phase names and the evaluated state of a batch.

The phases of the switching controller (thesis 3.4, 3.32-3.33) are, in this order, the force
residual descent, the moment residual descent, the null-space (moment within the force
residual's null space) step and convergence. :data:`PHASE_NAMES` is the one list of their
names (``ControllerStep.phase``, the history, the ResidualGraspController's ``phase``);
the integer codes index it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PHASE_FORCE = "force"
PHASE_MOMENT = "moment"
PHASE_NULL_SPACE = "null_space"
PHASE_CONVERGED = "converged"
PHASE_NAMES = (PHASE_FORCE, PHASE_MOMENT, PHASE_NULL_SPACE, PHASE_CONVERGED)
#: Integer codes of the phases (indices into PHASE_NAMES).
FORCE, MOMENT, NULL_SPACE, DONE = range(4)


@dataclass
class BatchState:
    """Evaluated state of a batch of grasps (B grasps, n contacts)."""

    positions: np.ndarray  # (B, n, 3)
    normals: np.ndarray  # (B, n, 3)
    f: np.ndarray  # (B, 3)
    tau: np.ndarray  # (B, 3)
    eps_f: np.ndarray  # (B,)
    eps_tau: np.ndarray  # (B,) scaled by 1/L^2
