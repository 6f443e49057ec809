"""How far a ray from inside a shape travels before it leaves (a closing finger's model)."""

from __future__ import annotations

import numpy as np

from drake_grasp._validation import as_finite_array, as_unit_vector
from drake_grasp.errors import GraspInputError


def exit_distance(shape, origin, direction) -> float:
    """The distance t at which ``origin + t direction`` leaves ``shape`` (``origin`` inside):
    ``|shape.ray_exit(origin, direction) - origin|`` (closed forms for polyhedra and
    ellipsoids, sphere tracing otherwise, :meth:`Shape.ray_exit`)."""
    c = as_finite_array(origin, "origin", (3,))
    d = as_unit_vector(direction, "direction")
    if float(shape.signed_distance(c)) >= 0.0:
        raise GraspInputError(f"the ray origin {c.tolist()} is not inside the object")
    return float(np.linalg.norm(np.asarray(shape.ray_exit(c, d), dtype=float) - c))
