"""The drivers' stall test and escape budget (docs/position_optimization.md, "Escapes from
stalls that are not UFE" and "Joint Gauss-Newton steps").

A step "decreases" the merit eps_f + eps_tau~ when it lowers it by the relative ``progress``;
``stall_iterations`` steps without such a decrease are a stall. On meshes (an interpolated
normal field) a decrease must be 1 % within 20 steps, elsewhere 1e-9 within 60; a run may
escape 5 times, 20 times in a mesh's joint-step stage.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import GraspInputError

PROGRESS = 1e-9
MESH_PROGRESS = 1e-2
STALL_ITERATIONS, MESH_STALL_ITERATIONS = 60, 20
MAX_ESCAPES, MESH_MAX_ESCAPES = 5, 20


def stall_defaults(ctrl, stall_iterations, max_escapes) -> tuple:
    """The drivers' defaults: 60 steps and 5 escapes, or 20 steps on a mesh and 20 escapes
    with joint steps."""
    if stall_iterations is None:
        stall_iterations = MESH_STALL_ITERATIONS if ctrl.interpolated else STALL_ITERATIONS
    if max_escapes is None:
        max_escapes = MESH_MAX_ESCAPES if ctrl.joint_step else MAX_ESCAPES
    return stall_iterations, max_escapes


def check_escapes(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise GraspInputError(f"max_escapes must be a non-negative integer, got {value!r}")
    return int(value)


def check_iterations(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise GraspInputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
