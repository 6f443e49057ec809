"""How far a ray from a point of a shape travels before it leaves (a closing finger's model)."""

from __future__ import annotations

import numpy as np

from drake_grasp._validation import as_finite_array, as_unit_vector
from drake_grasp.errors import GraspInputError

_MAX_CROSSINGS = 32  # walls crossed by one ray (a mug: its wall, its handle twice)


def exit_distance(shape, origin, direction) -> float:
    """The distance t at which ``origin + t direction`` leaves ``shape``.

    From an origin inside the solid: the first exit, ``|shape.ray_exit(origin, direction) -
    origin|`` (closed forms for polyhedra and ellipsoids, sphere tracing otherwise,
    :meth:`Shape.ray_exit`). From an origin outside it (the centre of mass of a mug, a bowl or
    a ring lies in the cavity or the hole): the LAST exit along the ray, where a finger
    closing from outside along that line first touches; when that line misses the solid (out
    through a bowl's opening), a mesh's extent along the ray from the origin (the largest
    ``(v - origin) . direction`` over its vertices). Raises GraspInputError when neither
    exists (an outside origin with the object behind it)."""
    c = as_finite_array(origin, "origin", (3,))
    d = as_unit_vector(direction, "direction")
    if float(shape.signed_distance(c)) < 0.0:
        return float(np.linalg.norm(np.asarray(shape.ray_exit(c, d), dtype=float) - c))
    tol = 1e-9 * float(shape.characteristic_length)
    last = None
    point = c
    for _ in range(_MAX_CROSSINGS):
        x = np.asarray(shape.ray_exit(point, d), dtype=float)
        t = float((x - c) @ d)
        off_ray = float(np.linalg.norm((x - c) - t * d))
        if off_ray > 1e3 * tol or (last is not None and t <= last + tol) or t <= tol:
            break
        last = t
        point = c + t * d
    if last is None and hasattr(shape, "vertices"):
        # the line misses the solid (out through a bowl's opening): the object's extent
        # along d from the origin (its support function), where a finger closing along the
        # line from outside would pass the object
        support = float(((np.asarray(shape.vertices, dtype=float) - c) @ d).max())
        if support > tol:
            return support
    if last is None:
        raise GraspInputError(
            f"the ray from {c.tolist()} along {d.tolist()} does not cross the object"
        )
    return last
