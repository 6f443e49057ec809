"""Contact-position optimisation (thesis ch. 3, 6): the names ``drake_grasp`` exports, from
the modules that define them (docs/position_optimization.md describes the methods).

* :mod:`.controller`: :class:`ContactPositionController` (its state and its step) and
  :class:`ControllerStep`;
* :mod:`.steps`: the force, moment, null-space and joint steps and the switching rule;
* :mod:`.line_search`, :mod:`.retraction`, :mod:`.escapes`: the step's line search, the
  retraction onto the surface, the escapes from stalls;
* :mod:`.optimize` and :mod:`.batch`: the one-grasp and batch drivers, with their results in
  :mod:`.solution`; :mod:`.faceted`: the default on meshes (the faces' own normals).
"""

from drake_grasp.position.batch import optimize_contact_positions_batch
from drake_grasp.position.controller import (
    CONTROLLERS,
    PARAMETRIZATIONS,
    ContactPositionController,
    ControllerStep,
)
from drake_grasp.position.escapes import ESCAPE_KINDS
from drake_grasp.position.optimize import optimize_contact_positions
from drake_grasp.position.solution import BatchPositionSolution, PositionSolution

__all__ = [
    "CONTROLLERS",
    "ESCAPE_KINDS",
    "PARAMETRIZATIONS",
    "BatchPositionSolution",
    "ContactPositionController",
    "ControllerStep",
    "PositionSolution",
    "optimize_contact_positions",
    "optimize_contact_positions_batch",
]
