"""Where a ray from inside a shape leaves it (the kinematic model of a closing finger)."""

from __future__ import annotations

from drake_grasp._validation import as_finite_array, as_unit_vector
from drake_grasp.errors import GraspInputError


def ray_exit(shape, origin, direction, rel_tol: float = 1e-12) -> float:
    """The distance t at which ``origin + t direction`` leaves ``shape`` (``origin`` inside).

    Bisection on ``shape.signed_distance`` along the ray between 0 and 4 x the shape's
    characteristic length, to ``rel_tol`` of that length: exact for convex shapes; for a
    non-convex one it finds a crossing of the surface, not necessarily the first."""
    c = as_finite_array(origin, "origin", (3,))
    d = as_unit_vector(direction, "direction")
    if float(shape.signed_distance(c)) >= 0.0:
        raise GraspInputError(f"the ray origin {c.tolist()} is not inside the object")
    scale = float(shape.characteristic_length)
    inside, outside = 0.0, 4.0 * scale
    for _ in range(200):
        middle = 0.5 * (inside + outside)
        if float(shape.signed_distance(c + middle * d)) < 0.0:
            inside = middle
        else:
            outside = middle
        if outside - inside < rel_tol * scale:
            break
    return 0.5 * (inside + outside)
