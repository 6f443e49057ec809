"""The axis-aligned box: a :class:`~drake_grasp.geometry.polyhedron.ConvexPolyhedron` with
closed-form projection, normals and frames (the hot path of the cube benchmarks)."""

from __future__ import annotations

import numpy as np

from drake_grasp.geometry.polyhedron import ConvexPolyhedron, Face, as_face_hint
from drake_grasp.geometry.shapes import as_points, as_rng, check_count, positive_sizes, row_norm

__all__ = ["Box"]

# Batches up to this size take the scalar-Python path in Box (measured faster than numpy).
_SMALL_BATCH = 8


class Box(ConvexPolyhedron):
    """Axis-aligned box centred at the origin of O.

    Args:
        size: full edge lengths (3,) [m], or one scalar for a cube. Must be finite and > 0.

    Faces are ordered ``[+x, -x, +y, -y, +z, -z]`` (face ``2 k`` has normal ``+e_k``, face
    ``2 k + 1`` has ``-e_k``). Projection, normals and frames are closed-form and vectorised
    (this is the hot path of the cube benchmarks). Tangent frames per face: on ``+-e_k`` the
    tangents are the two other axes in cyclic order, ``t1 = e_{k+1}``, ``t2 = +-e_{k+2}``
    (so t1 x t2 = n).
    """

    def __init__(self, size):
        self.size = positive_sizes(size, "size", 3)
        self.half = 0.5 * self.size
        normals = np.zeros((6, 3))
        t1 = np.zeros((6, 3))
        t2 = np.zeros((6, 3))
        for k in range(3):
            for s_index, s in enumerate((1.0, -1.0)):
                j = 2 * k + s_index
                normals[j, k] = s
                t1[j, (k + 1) % 3] = 1.0
                t2[j, (k + 2) % 3] = s
        h = self.half
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        vertices = signs * h
        offsets = np.repeat(h, 2)
        faces = []
        for j in range(6):
            # relative to the box (np.isclose's absolute 1e-8 merges a 1e-8 m box's faces)
            on = np.flatnonzero(np.abs(vertices @ normals[j] - offsets[j]) <= 1e-9 * h.max())
            rel = vertices[on] - normals[j] * offsets[j]
            order = np.argsort(np.arctan2(rel @ t2[j], rel @ t1[j]))
            loop = tuple(int(i) for i in on[order])
            faces.append(Face(normals[j].copy(), float(offsets[j]), loop, vertices[list(loop)]))
        self._init_faces(vertices, faces, t1, t2)
        self._half_list = h.tolist()

    def __repr__(self) -> str:
        return f"Box(size={self.size.tolist()})"

    def _project(self, p: np.ndarray) -> np.ndarray:
        h = self.half
        q = np.clip(p, -h, h)
        slack = h - np.abs(p)
        inside = (slack > 0.0).all(axis=1)
        if inside.any():
            rows = np.flatnonzero(inside)
            k = np.argmin(slack[rows], axis=1)
            values = p[rows, k]
            q[rows, k] = np.where(values < 0.0, -h[k], h[k])
        return q

    def project(self, points) -> np.ndarray:
        p, single = as_points(points)
        q = self._locate_small(p, None)[0] if p.shape[0] <= _SMALL_BATCH else self._project(p)
        return q[0] if single else q

    def signed_distance(self, points) -> np.ndarray:
        p, single = as_points(points)
        excess = np.abs(p) - self.half
        outside = row_norm(np.maximum(excess, 0.0))
        d = np.where(outside > 0.0, outside, excess.max(axis=1))
        return d[0] if single else d

    def _face_index(self, p: np.ndarray, q: np.ndarray, face_hint) -> np.ndarray:
        h = self.half
        tol = self._tol
        on = np.empty((p.shape[0], 6), dtype=bool)
        on[:, 0::2] = q >= h - tol
        on[:, 1::2] = q <= -h + tol
        # sign of the signed distance: +1 outside, -1 inside, 0 on the surface
        slack = h - np.abs(p)
        outside = (slack < 0.0).any(axis=1)
        inside = (slack > 0.0).all(axis=1)
        sigma = outside.astype(float) - inside.astype(float)
        delta = (p - q) * sigma[:, None]
        score = np.empty((p.shape[0], 6))
        score[:, 0::2] = delta
        score[:, 1::2] = -delta
        score = np.where(on, score, -np.inf)
        best = score.max(axis=1, keepdims=True)
        index = np.argmax(score >= best - tol, axis=1)
        if face_hint is not None:
            hint = as_face_hint(face_hint, p.shape[0], 6)
            valid = on[np.arange(p.shape[0]), hint]
            index = np.where(valid, hint, index)
        return index

    def _locate_small(self, p: np.ndarray, face_hint) -> tuple[np.ndarray, list[int]]:
        """Scalar-Python version of ``_project`` + ``_face_index`` for a few points: the same
        rule, without the per-call overhead of a dozen numpy operations."""
        h = self._half_list
        tol = self._tol
        hints = None if face_hint is None else as_face_hint(face_hint, p.shape[0], 6).tolist()
        q_rows = []
        indices = []
        for row, c in enumerate(p.tolist()):
            q = [min(max(c[0], -h[0]), h[0]), min(max(c[1], -h[1]), h[1])]
            q.append(min(max(c[2], -h[2]), h[2]))
            slack = [h[0] - abs(c[0]), h[1] - abs(c[1]), h[2] - abs(c[2])]
            least = min(slack)
            if least > 0.0:  # inside: move the coordinate with the least slack to its face
                k = slack.index(least)
                q[k] = -h[k] if c[k] < 0.0 else h[k]
                sigma = -1.0
            else:
                sigma = 1.0 if least < 0.0 else 0.0
            candidates = []  # (face, score); at most one face per axis
            for k in range(3):
                if q[k] >= h[k] - tol:
                    candidates.append((2 * k, (c[k] - q[k]) * sigma))
                elif q[k] <= -h[k] + tol:
                    candidates.append((2 * k + 1, (q[k] - c[k]) * sigma))
            if hints is not None and any(j == hints[row] for j, _ in candidates):
                index = hints[row]
            elif len(candidates) == 1:
                index = candidates[0][0]
            else:
                best = max(score for _, score in candidates)
                index = next(j for j, score in candidates if score >= best - tol)
            q_rows.append(q)
            indices.append(index)
        return np.array(q_rows).reshape(-1, 3), indices

    def _locate(self, p: np.ndarray, face_hint) -> tuple[np.ndarray, np.ndarray | list[int]]:
        if p.shape[0] <= _SMALL_BATCH:
            return self._locate_small(p, face_hint)
        q = self._project(p)
        return q, self._face_index(p, q, face_hint)

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        n = check_count(n)
        rng = as_rng(rng)
        s = self.size
        areas = np.repeat([s[1] * s[2], s[2] * s[0], s[0] * s[1]], 2)
        face = rng.choice(6, size=n, p=areas / areas.sum())
        points = rng.uniform(-self.half, self.half, size=(n, 3))
        axis = face // 2
        sign = np.where(face % 2 == 0, 1.0, -1.0)
        points[np.arange(n), axis] = sign * self.half[axis]
        return points
