"""External wrenches on the object: its weight, the right-hand side of G f = -w_ext.

The one place the gravity wrench is computed (force optimisation, the force controller, the
pipeline and the reports all call :func:`gravity_wrench`).
"""

from __future__ import annotations

import numpy as np

from drake_grasp._validation import as_finite_array, as_nonnegative_float

#: Standard gravity [m/s^2] (thesis ch. 5 uses 9.81).
GRAVITY = 9.81


def gravity_wrench(mass: float, R_WO=None, gravity: float = GRAVITY) -> np.ndarray:
    """w_ext = [R_OW (0, 0, -m g); 0]: the object's weight at its centre of mass, in O.

    ``R_WO`` is the object's orientation in the world (identity: O upright). Torques are
    about the centre of mass, so the weight contributes none."""
    mass = as_nonnegative_float(mass, "mass")
    gravity = as_nonnegative_float(gravity, "gravity")
    R_WO = np.eye(3) if R_WO is None else as_finite_array(R_WO, "R_WO", (3, 3))
    force_W = np.array([0.0, 0.0, -mass * gravity])
    return np.concatenate([R_WO.T @ force_W, np.zeros(3)])
