"""Quadrics: the axis-aligned :class:`Ellipsoid` and the :class:`Sphere` (closed forms)."""

from __future__ import annotations

import numpy as np

from drake_grasp.geometry.shapes import (
    Shape,
    as_points,
    as_rng,
    check_count,
    default_tangents,
    positive_sizes,
    row_norm,
)

__all__ = ["Ellipsoid", "Sphere"]


class Ellipsoid(Shape):
    """Axis-aligned ellipsoid ``sum_k (x_k / a_k)^2 = 1`` centred at the origin of O.

    Args:
        radii: semi-axes (a_x, a_y, a_z) [m], finite and > 0 (a scalar gives a sphere).

    Projection (closest surface point, from inside or outside) solves the Lagrange condition
    ``x_k = a_k^2 p_k / (a_k^2 + t)`` with the constraint
    ``F(t) = sum_k (a_k p_k / (a_k^2 + t))^2 - 1 = 0`` for the largest root
    ``t > -a_min^2`` (Eberly, "Distance from a point to an ellipse, an ellipsoid, or a
    hyperellipsoid"). With ``s = t + a_min^2`` and ``d_k = a_k^2 - a_min^2`` the root is
    found on the secular-equation form ``phi(s) = 1 / ||(a_k p_k / (s + d_k))_k|| - 1 = 0``,
    which is concave and increasing for s > 0 (Moré-Sorensen trust-region theory) and nearly
    linear, so Newton's method started left of the root at
    ``s0 = max(0, max_k (a_k |p_k| - d_k))`` converges monotonically, without bracketing.
    The axis cases: if every component of p along the smallest axes is zero and
    ``F(-a_min^2) <= 0`` (an interior point near the plane of the smallest axis, e.g. the
    centre) the closest point is ``x_k = a_k^2 p_k / d_k`` off the smallest axes and
    ``a_min sqrt(-F(-a_min^2))`` along the FIRST smallest axis (the closest point is then not
    unique: the side of the sign of p_k, + for 0, is chosen). Components below
    ``1e-14 a_min`` count as zero.

    Normal ``n = A x / |A x|`` with ``A = diag(1 / a_k^2)``; curvature from the second
    fundamental form of ``F(x) = x^T A x - 1``: ``K = T^T A T / |A x|`` with ``T = [t1 t2]``
    (symmetric positive definite; ``I / r`` for a sphere). Tangent frames: the default rule
    (:func:`default_tangents`).
    """

    def __init__(self, radii):
        self.radii = positive_sizes(radii, "radii", 3)
        self._a2 = self.radii**2
        self._a_min = float(self.radii.min())
        self._d = self._a2 - self._a_min**2
        self._is_min = self._d == 0.0
        self._first_min = int(np.flatnonzero(self._is_min)[0])

    def __repr__(self) -> str:
        return f"Ellipsoid(radii={self.radii.tolist()})"

    @property
    def characteristic_length(self) -> float:
        return float(self.radii.max())

    def _project(self, p: np.ndarray) -> np.ndarray:
        a, d = self.radii, self._d
        y = np.abs(p)
        # components below 1e-14 a_min are treated as 0 (the singular-axis branch below): this
        # moves the result by at most that much and keeps the root find away from subnormals
        y = np.where(y < 1e-14 * self._a_min, 0.0, y)
        w = a * y  # (n, 3)
        x = np.empty_like(y)
        lead = np.maximum(0.0, (w - d).max(axis=1))  # s0, left of the root
        # singular candidates: no component along the smallest axes
        no_min = ~(y[:, self._is_min] > 0.0).any(axis=1)
        s_zero_ok = no_min & (lead == 0.0)
        singular = np.zeros(len(p), dtype=bool)
        if s_zero_ok.any():
            rows = np.flatnonzero(s_zero_ok)
            xs = np.zeros((len(rows), 3))
            off = ~self._is_min
            xs[:, off] = self._a2[off] * y[rows][:, off] / d[off]
            value = ((xs / a) ** 2).sum(axis=1)  # F(-a_min^2) + 1
            ok = value <= 1.0
            xs[:, self._first_min] = self._a_min * np.sqrt(np.maximum(0.0, 1.0 - value))
            x[rows[ok]] = xs[ok]
            singular[rows[ok]] = True
        regular = np.flatnonzero(~singular)
        if len(regular):
            w_r = w[regular]
            s = lead[regular].copy()
            active = w_r > 0.0  # zero components (possible with s = 0, d_k = 0) drop out
            for _ in range(100):
                denominator = np.where(active, s[:, None] + d, 1.0)
                z = w_r / denominator
                ss = (z * z).sum(axis=1)
                tt = (z * z / denominator).sum(axis=1)
                step = ss * (np.sqrt(ss) - 1.0) / tt
                step = np.maximum(step, 0.0)  # monotone from the left
                s = s + step
                # relative to s itself: the root can be tiny (an interior point a hair off
                # the plane of the smallest axis puts it near 1e-16), where a tolerance on the
                # scale a_min^2 stopped Newton early (|x|_A off 1 by 4e-4; found by hypothesis)
                if (step <= 1e-15 * s).all():
                    break
            denominator = np.where(active, s[:, None] + d, 1.0)
            x[regular] = self._a2 * y[regular] / denominator
        return np.where(p < 0.0, -x, x)

    def project(self, points) -> np.ndarray:
        p, single = as_points(points)
        q = self._project(p)
        return q[0] if single else q

    def ray_exit(self, origins, directions) -> np.ndarray:
        """Closed form: the larger root t of ``sum_k ((o_k + t d_k) / a_k)^2 = 1`` (clamped at
        0), projected onto the surface to remove round-off."""
        o, single = as_points(origins, "origins")
        d, _ = as_points(directions, "directions")
        d = d / np.maximum(row_norm(d), 1e-300)[:, None]
        a = ((d / self.radii) ** 2).sum(axis=1)
        b = ((o * d) / self._a2).sum(axis=1)
        c = ((o / self.radii) ** 2).sum(axis=1) - 1.0
        t = np.maximum((-b + np.sqrt(np.maximum(b * b - a * c, 0.0))) / a, 0.0)
        x = self._project(o + t[:, None] * d)
        return x[0] if single else x

    def signed_distance(self, points) -> np.ndarray:
        p, single = as_points(points)
        level = ((p / self.radii) ** 2).sum(axis=1) - 1.0
        dist = row_norm(p - self._project(p))
        d = np.where(level < 0.0, -dist, dist)
        return d[0] if single else d

    def _normals(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = q / self._a2
        norm = row_norm(g)
        return g / norm[:, None], norm

    def normal(self, points, face_hint=None) -> np.ndarray:
        p, single = as_points(points)
        n = self._normals(self._project(p))[0]
        return n[0] if single else n

    def tangent_frame(self, points, face_hint=None) -> tuple[np.ndarray, np.ndarray]:
        p, single = as_points(points)
        t1, t2 = default_tangents(self._normals(self._project(p))[0])
        return (t1[0], t2[0]) if single else (t1, t2)

    def surface_frame(self, points, face_hint=None):
        p, single = as_points(points)
        q = self._project(p)
        n = self._normals(q)[0]
        t1, t2 = default_tangents(n)
        return (q[0], n[0], t1[0], t2[0]) if single else (q, n, t1, t2)

    def curvature(self, points, face_hint=None) -> np.ndarray:
        """K = T^T A T / |A x| at the projected point x (see the class docstring)."""
        p, single = as_points(points)
        n, norm = self._normals(self._project(p))
        t1, t2 = default_tangents(n)
        frame = np.stack([t1, t2], axis=2)  # (n, 3, 2)
        k = np.einsum("nci,c,ncj->nij", frame, 1.0 / self._a2, frame) / norm[:, None, None]
        return k[0] if single else k

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        """Uniform by area: points a * u (u uniform on the unit sphere) accepted with
        probability a_min |A x| (the area element ratio), so the result is exact."""
        n = check_count(n)
        rng = as_rng(rng)
        out = np.empty((0, 3))
        while len(out) < n:
            u = rng.normal(size=(2 * (n - len(out)) + 8, 3))
            x = self.radii * u / np.linalg.norm(u, axis=1, keepdims=True)
            accept = rng.random(len(x)) < self._a_min * np.linalg.norm(x / self._a2, axis=1)
            out = np.vstack([out, x[accept]])
        return out[:n]


class Sphere(Ellipsoid):
    """Sphere of ``radius`` centred at the origin of O (closed forms: q = r p / |p|,
    n = q / r, K = I / r). The centre projects to (r, 0, 0), as the Ellipsoid rule does."""

    def __init__(self, radius):
        r = float(positive_sizes(radius, "radius", 1)[0])
        super().__init__([r, r, r])
        self.radius = r

    def __repr__(self) -> str:
        return f"Sphere(radius={self.radius})"

    def _project(self, p: np.ndarray) -> np.ndarray:
        norm = row_norm(p)[:, None]
        centre = norm[:, 0] == 0.0
        safe = np.where(norm > 0.0, norm, 1.0)
        q = self.radius * p / safe
        q[centre] = [self.radius, 0.0, 0.0]
        return q

    def signed_distance(self, points) -> np.ndarray:
        p, single = as_points(points)
        d = row_norm(p) - self.radius
        return d[0] if single else d

    def curvature(self, points, face_hint=None) -> np.ndarray:
        p, single = as_points(points)
        k = np.broadcast_to(np.eye(2) / self.radius, (p.shape[0], 2, 2)).copy()
        return k[0] if single else k

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        n = check_count(n)
        u = as_rng(rng).normal(size=(n, 3))
        return self.radius * u / np.linalg.norm(u, axis=1, keepdims=True)
