"""The physical consistency check of contacts against a shape: on its surface, normals outward."""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.polyhedron import ConvexPolyhedron
from drake_grasp.geometry.shapes import Shape, as_points, row_norm

__all__ = ["check_contacts_on_surface"]


def check_contacts_on_surface(
    shape: Shape, positions, normals, distance_tolerance: float | None = None, min_cos=0.5
) -> None:
    """Raise GraspInputError naming the first contact that is physically inconsistent with
    ``shape``: farther than ``distance_tolerance`` from the surface (default 5 % of
    the shape's characteristic length) or whose normal is not outward, i.e. makes an angle of
    more than ``arccos(min_cos)`` (60 degrees) with the surface normal there. On a polyhedron
    every face through the contact's projection counts (a contact on an edge may carry either
    face's normal)."""
    p, _ = as_points(positions, "positions")
    n, _ = as_points(normals, "normals")
    if p.shape != n.shape:
        raise GraspInputError(f"positions {p.shape} and normals {n.shape} differ in shape")
    length = shape.characteristic_length
    tol = 0.05 * length if distance_tolerance is None else float(distance_tolerance)
    distance = np.atleast_1d(shape.signed_distance(p))
    for i in range(len(p)):
        if abs(distance[i]) > tol:
            where = "outside" if distance[i] > 0 else "inside"
            raise GraspInputError(
                f"contact {i} at {p[i].tolist()} is {1e3 * abs(distance[i]):.3g} mm {where} the "
                f"{type(shape).__name__}'s surface (tolerance {1e3 * tol:.3g} mm)"
            )
    unit = n / row_norm(n)[:, None]
    if isinstance(shape, ConvexPolyhedron):
        q = shape.project(p)
        on = np.abs(q @ shape.face_normals.T - shape.face_offsets) <= max(tol, shape.tolerance)
        agreement = np.where(on, unit @ shape.face_normals.T, -np.inf).max(axis=1)
    else:
        agreement = np.einsum("ij,ij->i", unit, np.atleast_2d(shape.normal(p)))
    for i in range(len(p)):
        if not agreement[i] >= min_cos:
            raise GraspInputError(
                f"contact {i} at {p[i].tolist()} has normal {n[i].tolist()}, not the outward "
                f"surface normal there (cosine {agreement[i]:.3g} < {min_cos:g}): inward or "
                "off the surface"
            )
