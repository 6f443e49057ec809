"""The object shape interface (:class:`Shape`) and the helpers every shape shares.

Implementations: the polyhedra :class:`~drake_grasp.geometry.polyhedron.ConvexPolyhedron`
and :class:`~drake_grasp.geometry.box.Box`, the quadrics
:class:`~drake_grasp.geometry.ellipsoid.Ellipsoid` and
:class:`~drake_grasp.geometry.ellipsoid.Sphere`, and the triangle mesh
:class:`~drake_grasp.geometry.mesh.MeshShape`.

Every shape is expressed in its object frame O. All point arguments accept one point ``(3,)``
or a batch ``(n, 3)``; results keep that leading shape (``(3,)`` -> ``(3,)``, ``(n, 3)`` ->
``(n, 3)``, scalars per point -> ``()`` or ``(n,)``).

Conventions (thesis 3.2, eq. 3.5-3.6, 3.16-3.18):

* ``normal`` is the OUTWARD unit surface normal n at the (projected) point.
* ``tangent_frame`` returns unit tangents (t1, t2) with ``t1 x t2 = n`` (the thesis' right-hand
  frame (grad_u r, grad_v r, n) of 3.5). Note that :mod:`drake_grasp.mechanics.contact` uses
  the frame
  ``[-n, t1', t2']`` with ``t1' x t2' = -n``: pass ``t1`` as ``Contact(tangent=...)`` and the
  contact frame's second tangent is ``-t2``.
* ``curvature`` is the Weingarten map (shape operator) K in the (t1, t2) basis:
  ``dn = [t1 t2] K [du dv]^T`` for a surface displacement ``dp = du t1 + dv t2`` (3.16).
  K = 0 on flat faces, K = I / r on a sphere, K = T^T H T / |grad F| on an implicit surface
  F(x) = 0 (ellipsoid), from the second fundamental form.
* Normals on edges and vertices of polyhedra: one face per point, by the face rule of
  :mod:`drake_grasp.geometry.polyhedron`.
"""

from __future__ import annotations

import abc

import numpy as np

from drake_grasp._validation import MAX_COORDINATE, MAX_SIZE, MIN_SIZE, as_finite_array
from drake_grasp.errors import GraspInputError

__all__ = [
    "Shape",
    "as_points",
    "as_rng",
    "check_count",
    "cross",
    "default_tangents",
    "positive_sizes",
    "row_norm",
]


def as_points(points, name: str = "points") -> tuple[np.ndarray, bool]:
    """Return ``points`` as an (n, 3) float array and whether the input was a single (3,)."""
    array = points if isinstance(points, np.ndarray) and points.dtype == float else None
    if array is None:
        array = as_finite_array(points, name)
    single = array.ndim == 1
    if single:
        if array.shape != (3,):
            raise GraspInputError(f"{name} must have shape (3,) or (n, 3), got {array.shape}")
        array = array[None, :]
    elif array.ndim != 2 or array.shape[1] != 3:
        raise GraspInputError(f"{name} must have shape (3,) or (n, 3), got {array.shape}")
    # One comparison checks finiteness and range (NaN compares False).
    if array.size and not float(np.abs(array).max()) <= MAX_COORDINATE:
        if not np.isfinite(array).all():
            raise GraspInputError(f"{name} must be finite, got {points!r}")
        raise GraspInputError(
            f"{name} must have coordinates of at most {MAX_COORDINATE:g} m in magnitude, "
            f"got {points!r}"
        )
    return array, single


def positive_sizes(value, name: str, count: int) -> np.ndarray:
    """A scalar or ``count``-vector of finite, strictly positive sizes."""
    array = as_finite_array(value, name)
    if array.ndim == 0:
        array = np.full(count, float(array))
    if array.shape != (count,):
        raise GraspInputError(f"{name} must be a scalar or have shape ({count},), got {value!r}")
    if np.any(array <= 0.0):
        raise GraspInputError(f"{name} must be > 0, got {value!r}")
    if np.any(array < MIN_SIZE) or np.any(array > MAX_SIZE):
        raise GraspInputError(
            f"{name} must be between {MIN_SIZE:g} m and {MAX_SIZE:g} m, got {value!r}"
        )
    return array.astype(float)


def as_rng(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (numpy's ``np.cross`` costs ~20x more per
    call on small arrays, which matters in the controllers' inner loop)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def row_norm(a: np.ndarray) -> np.ndarray:
    """Euclidean norm along the last axis of (..., 3) arrays, by ``hypot`` (no overflow or
    underflow of the squares, and faster than einsum + sqrt for a few rows)."""
    return np.hypot(np.hypot(a[..., 0], a[..., 1]), a[..., 2])


def default_tangents(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic tangent frames (t1, t2), t1 x t2 = n, for unit normals (n, 3).

    t1 is the coordinate axis least aligned with n (lowest index on ties), with its component
    along n removed and normalised (the rule of
    :func:`drake_grasp.mechanics.contact.default_tangent`);
    t2 = n x t1. The field is smooth except where the chosen axis switches.
    """
    k = np.argmin(np.abs(normals), axis=1)
    rows = np.arange(normals.shape[0])
    helper = np.zeros_like(normals)
    helper[rows, k] = 1.0
    t1 = helper - normals * normals[rows, k][:, None]
    t1 /= row_norm(t1)[:, None]
    t2 = cross(normals, t1)
    return t1, t2


class Shape(abc.ABC):
    """A convex object in its frame O (abstract interface)."""

    @abc.abstractmethod
    def project(self, points) -> np.ndarray:
        """The closest point ON the surface to each point, from inside or outside."""

    @abc.abstractmethod
    def signed_distance(self, points) -> np.ndarray:
        """Signed distance to the surface: > 0 outside, < 0 inside, 0 on the surface."""

    @abc.abstractmethod
    def normal(self, points, face_hint=None) -> np.ndarray:
        """Outward unit normal at the projection of each point (``face_hint``: polyhedra only,
        see the module docstring; smooth shapes ignore it)."""

    @abc.abstractmethod
    def tangent_frame(self, points, face_hint=None) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents (t1, t2) at the projection of each point, t1 x t2 = n (3.5)."""

    @abc.abstractmethod
    def curvature(self, points, face_hint=None) -> np.ndarray:
        """Weingarten map K, (2, 2) or (n, 2, 2), in the (t1, t2) basis: dn = [t1 t2] K du."""

    @property
    @abc.abstractmethod
    def characteristic_length(self) -> float:
        """Radius of the bounding sphere about the shape's centre (a length scale for steps
        and tolerances)."""

    @abc.abstractmethod
    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        """``n`` points (n, 3) drawn uniformly (by area) on the surface."""

    def ray_exit(self, origins, directions) -> np.ndarray:
        """Where rays ``origins + t directions`` (t > 0) first leave the solid (the far side
        of the object seen from a surface point along its inward normal; the position
        controllers' escape uses it to restart a finger "on the face opposite").

        ``origins`` on the surface or inside; ``directions`` need not be unit. Generic
        version: sphere tracing inside the solid with the signed distance (each step moves
        ``-signed_distance`` along the ray, which cannot cross the surface), started a
        ``1e-6 L`` step in. Shapes override it with closed forms. A ray that leaves at once
        (an origin on the surface, direction outward) returns its origin."""
        o, single = as_points(origins, "origins")
        d, _ = as_points(directions, "directions")
        d = d / np.maximum(row_norm(d), 1e-300)[:, None]
        length = self.characteristic_length
        t = np.full(o.shape[0], 1e-6 * length)
        for _ in range(200):
            s = np.asarray(self.signed_distance(o + t[:, None] * d), dtype=float)
            inside = s < -1e-12 * length
            if not inside.any():
                break
            t = np.where(inside, t - s, t)
        x = self.project(o + t[:, None] * d)
        return x[0] if single else x

    def surface_frame(
        self, points, face_hint=None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, n, t1, t2) at once: projection, normal and tangent frame (a convenience for
        controllers; shapes override it when one pass is cheaper)."""
        q = self.project(points)
        t1, t2 = self.tangent_frame(points, face_hint)
        return q, self.normal(points, face_hint), t1, t2

    @property
    def tolerance(self) -> float:
        """Geometric tolerance used for on-face tests: ``1e-9 * characteristic_length``."""
        return 1e-9 * self.characteristic_length


def check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise GraspInputError(f"n must be a non-negative integer, got {n!r}")
    return int(n)
