"""Convex object shapes: closest-point projection, normals, tangent frames, curvature.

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
* Normals on edges and vertices of polyhedra (thesis 3.5: "we strictly set the surface normal of
  contact points near the edges to the normal of their corresponding surface"): every point is
  assigned ONE face by :meth:`ConvexPolyhedron.face_index` and gets that face's normal,
  tangent frame and zero curvature. The rule, with ``q`` the projection of ``p``:

  1. a ``face_hint`` (the face the contact belongs to, e.g. the index returned by a previous
     ``face_index`` call) wins whenever ``q`` lies on that face (within the tolerance
     ``1e-9 * characteristic_length``); a hint whose face does not contain ``q`` is ignored;
  2. otherwise among the faces whose plane contains ``q``, the one whose outward normal is
     most aligned with the direction from the surface to the pre-projection point
     (``n_j . (p - q)`` for an outside ``p``, ``n_j . (q - p)`` for an inside one): a point
     that approached an edge from one face keeps that face;
  3. remaining ties (a point exactly on an edge or vertex, ``p == q``) go to the lowest face
     index.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_grasp._validation import MAX_COORDINATE, MAX_SIZE, MIN_SIZE, as_finite_array, as_point
from drake_grasp.errors import GraspInputError

__all__ = [
    "Box",
    "ConvexPolyhedron",
    "Ellipsoid",
    "Face",
    "Shape",
    "Sphere",
    "check_contacts_on_surface",
    "cross",
    "default_tangents",
    "read_mesh_vertices",
    "row_norm",
]


# Batches up to this size take the scalar-Python path in Box (measured faster than numpy).
_SMALL_BATCH = 8


def _as_points(points, name: str = "points") -> tuple[np.ndarray, bool]:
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


def _positive_sizes(value, name: str, count: int) -> np.ndarray:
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


def _rng(rng) -> np.random.Generator:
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
        o, single = _as_points(origins, "origins")
        d, _ = _as_points(directions, "directions")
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


def _check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise GraspInputError(f"n must be a non-negative integer, got {n!r}")
    return int(n)


@dataclass(frozen=True, eq=False)
class Face:
    """One planar face of a convex polyhedron.

    Attributes:
        normal: outward unit normal n_j.
        offset: b_j, the face plane is n_j . x = b_j and the solid is n_j . x <= b_j.
        vertex_indices: the face's vertex loop, counter-clockwise seen from outside (about
            ``normal``), as indices into the polyhedron's ``vertices``.
        vertices: the same loop as coordinates, (k, 3).
    """

    normal: np.ndarray
    offset: float
    vertex_indices: tuple[int, ...]
    vertices: np.ndarray

    @property
    def area(self) -> float:
        loop = self.vertices
        cross = np.cross(loop - loop[0], np.roll(loop, -1, axis=0) - loop[0]).sum(axis=0)
        return 0.5 * float(cross @ self.normal)

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid of the face polygon."""
        loop = self.vertices
        a = np.cross(loop[1:-1] - loop[0], loop[2:] - loop[0]) @ self.normal
        centres = (loop[0] + loop[1:-1] + loop[2:]) / 3.0
        return (a[:, None] * centres).sum(axis=0) / a.sum()


class ConvexPolyhedron(Shape):
    """Convex hull of a vertex set, with coplanar hull facets merged into polygonal faces.

    Args:
        vertices: (m, 3) points, m >= 4, not all coplanar; interior and duplicate points are
            allowed (only the hull's extreme points are kept).

    Attributes:
        vertices: (k, 3) the hull's corner points (collinear points on edges removed).
        faces: list of :class:`Face` (outward normal, offset, CCW vertex loop), ordered by
            their normals, descending lexicographically in (n_x, n_y, n_z).
        edges: (E, 2) vertex index pairs, each hull edge once (i < j).
        edge_faces: (E, 2) the two faces sharing each edge.
        face_normals, face_offsets: (F, 3) and (F,) the half-spaces n_j . x <= b_j.

    Coplanar facets are merged by a union-find over Qhull's facet adjacency (normals within
    1e-7, offsets within 1e-7 of the vertex extent). Projection (closest surface point):
    inside, onto the nearest face plane; outside, onto the face whose plane projection lands in
    it from the outer side, else the closest point of all edge segments (vectorised over points,
    faces and edges; cost grows with the face count). Normals, tangent frames and the zero
    curvature are per face, with the face rule of the module docstring; each face's frame is
    fixed (t1 from :func:`default_tangents`).
    """

    def __init__(self, vertices):
        points = as_point(vertices, "vertices", shape=(None, 3))
        if points.shape[0] < 4:
            raise GraspInputError(
                f"vertices must hold at least 4 non-coplanar points, got {points.shape[0]}"
            )
        scale = float(np.ptp(points, axis=0).max())
        if scale <= 0.0:
            raise GraspInputError(f"vertices are all the same point: {vertices!r}")
        if scale < MIN_SIZE:
            raise GraspInputError(f"vertices span {scale:g} m, less than {MIN_SIZE:g} m")
        try:
            hull = ConvexHull(points)
        except QhullError as exc:
            raise GraspInputError(
                f"vertices are degenerate (coplanar or collinear), no 3-D hull: {vertices!r}"
            ) from exc
        if hull.volume <= 1e-12 * scale**3:
            raise GraspInputError(f"vertices are (nearly) coplanar, hull volume {hull.volume}")
        tol = 1e-9 * scale
        # merge coplanar facets: union-find over Qhull's facet adjacency (coplanar facets of
        # one face are connected through shared ridges), O(facets)
        normals_all = hull.equations[:, :3]
        offsets_all = -hull.equations[:, 3]
        parent = list(range(len(normals_all)))

        def root(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        same = (
            np.abs(normals_all[:, None, :] - normals_all[hull.neighbors]).max(axis=2) < 1e-7
        ) & (np.abs(offsets_all[:, None] - offsets_all[hull.neighbors]) < 1e2 * tol)
        for i, j in zip(*np.nonzero(same)):
            ri, rj = root(int(i)), root(int(hull.neighbors[i, j]))
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        groups: dict[int, list[int]] = {}
        for i in range(len(normals_all)):
            groups.setdefault(root(i), []).append(i)
        planes = []
        for members in groups.values():
            n = normals_all[members].mean(axis=0)
            n = np.where(np.abs(n) < 1e-14, 0.0, n) + 0.0  # no -0.0 components
            n = n / np.linalg.norm(n)
            corner_ids = np.unique(hull.simplices[members])
            planes.append((n, corner_ids))
        planes.sort(key=lambda plane: tuple(-np.round(plane[0], 9)))
        corner_index: dict[int, int] = {}
        loops: list[list[int]] = []
        for n, corner_ids in planes:
            loop = _polygon_loop(points, corner_ids, n, tol)
            loops.append([corner_index.setdefault(int(i), len(corner_index)) for i in loop])
        corner_array = points[list(corner_index)]
        faces = [
            Face(n, float(n @ corner_array[loop].mean(axis=0)), tuple(loop), corner_array[loop])
            for (n, _), loop in zip(planes, loops)
        ]
        normals = np.array([face.normal for face in faces])
        t1, t2 = default_tangents(normals)
        self._init_faces(corner_array, faces, t1, t2)

    # -- construction helpers -------------------------------------------------------------
    def _init_faces(self, vertices, faces, t1, t2) -> None:
        """Set every derived array from the face list (shared with Box)."""
        self.vertices = vertices
        self.faces = faces
        self.face_normals = np.array([face.normal for face in faces])
        self.face_offsets = np.array([face.offset for face in faces])
        self._face_t1 = t1
        self._face_t2 = t2
        self._face_frames = np.stack([self.face_normals, t1, t2], axis=1)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        self.center = 0.5 * (lo + hi)
        self._length = float(np.linalg.norm(vertices - self.center, axis=1).max())
        self._tol = 1e-9 * self._length
        edge_faces: dict[tuple[int, int], list[int]] = {}
        for j, face in enumerate(faces):
            loop = face.vertex_indices
            for a, b in zip(loop, loop[1:] + loop[:1]):
                edge_faces.setdefault((min(a, b), max(a, b)), []).append(j)
        keys = sorted(edge_faces)
        self.edges = np.array(keys, dtype=int)
        self.edge_faces = np.array([edge_faces[k] for k in keys], dtype=int)
        # padded per-face edge data for the in-polygon test: (F, K, 3)
        k_max = max(len(face.vertex_indices) for face in faces)
        starts = np.empty((len(faces), k_max, 3))
        outward = np.empty((len(faces), k_max, 3))
        for j, face in enumerate(faces):
            loop = face.vertices
            ends = np.roll(loop, -1, axis=0)
            m = cross(ends - loop, face.normal)
            m /= np.linalg.norm(m, axis=1, keepdims=True)
            pad = k_max - len(loop)
            starts[j] = np.vstack([loop, np.repeat(loop[-1:], pad, axis=0)])
            outward[j] = np.vstack([m, np.repeat(m[-1:], pad, axis=0)])
        self._edge_out = outward
        self._edge_out_offset = np.einsum("fkc,fkc->fk", outward, starts)
        self._seg_a = vertices[self.edges[:, 0]]
        self._seg_d = vertices[self.edges[:, 1]] - self._seg_a
        self._seg_dd = np.einsum("ec,ec->e", self._seg_d, self._seg_d)
        self._seg_ad = np.einsum("ec,ec->e", self._seg_a, self._seg_d)

    @classmethod
    def hexagonal_prism(
        cls, circumradius: float = 0.05, height: float = 0.1, slant_angle_deg: float = 45.0
    ) -> ConvexPolyhedron:
        """The thesis' "3d object with hexagonal base" (Fig. 6.1, example 6.1.1).

        The hexagon lies in the x-z plane and the prism's axis is y (``y in [-h/2, h/2]``).
        It has two vertical faces (outward normals (+-1, 0, 0)), apexes at (0, 0, +-R) and
        four slanted faces whose outward normals are (+-cos a, 0, +-sin a), a =
        ``slant_angle_deg``, with all six hexagon edges of equal length.

        Reading of the thesis: eq. (6.3) sums the normals (1/sqrt2, 0, -1/sqrt2) ("bottom
        right" face) and (-1, 0, 0) ("middle left" face), and moving the bottom-right contact
        onto "the next surface" must give f = 0, so that next face has normal (+1, 0, 0).
        A left side made of an upper, a middle and a lower face, with 45-degree slanted faces,
        is this hexagon with a = 45 degrees (interior angles 90 degrees at the apexes and 135
        degrees elsewhere), NOT a regular hexagon; ``slant_angle_deg=60`` gives the regular
        hexagon (normals 60 degrees apart) for comparison.

        Geometry: side vertices (+-s, 0, +-c) and apexes (0, 0, +-R) with
        ``s = R sin a / (1/2 + cos a)``, ``c = s / (2 sin a)`` (equal edges, R - c = s cot a).

        Args:
            circumradius: R, the apex distance from the axis (the hexagon's bounding-circle
                radius) [m].
            height: the prism's length along y [m].
            slant_angle_deg: a in (0, 90), the slanted faces' normal angle from the x axis.
        """
        radius = float(_positive_sizes(circumradius, "circumradius", 1)[0])
        length = float(_positive_sizes(height, "height", 1)[0])
        angle = float(as_finite_array(slant_angle_deg, "slant_angle_deg", shape=()))
        if not 0.0 < angle < 90.0:
            raise GraspInputError(f"slant_angle_deg must be in (0, 90), got {slant_angle_deg!r}")
        a = np.deg2rad(angle)
        s = radius * np.sin(a) / (0.5 + np.cos(a))
        c = s / (2.0 * np.sin(a))
        hexagon = [(0.0, radius), (s, c), (s, -c), (0.0, -radius), (-s, -c), (-s, c)]
        vertices = [(x, y, z) for x, z in hexagon for y in (-0.5 * length, 0.5 * length)]
        return cls(np.array(vertices))

    @classmethod
    def from_mesh(cls, path) -> ConvexPolyhedron:
        """Convex hull of the vertices of an OBJ (``v x y z`` lines) or STL (ASCII or binary)
        mesh file; faces, normals and units are taken from the vertex coordinates only."""
        return cls(read_mesh_vertices(path))

    def __repr__(self) -> str:
        return f"ConvexPolyhedron({len(self.vertices)} vertices, {len(self.faces)} faces)"

    # -- geometry ---------------------------------------------------------------------------
    @property
    def characteristic_length(self) -> float:
        """Bounding-sphere radius about the centre of the vertices' bounding box."""
        return self._length

    def _project(self, p: np.ndarray) -> np.ndarray:
        """Closest surface points, in three cases.

        * inside (every n_j . p - b_j <= 0): ``p`` moved onto its nearest face plane;
        * outside, and the plane projection onto some face j with n_j . p > b_j lands inside
          face j: that projection (``p - q = d_j n_j`` lies in the normal cone at ``q``, the
          optimality condition of projecting onto a convex set);
        * otherwise the closest point over all edge segments.
        """
        d = p @ self.face_normals.T - self.face_offsets  # (n, F) signed plane distances
        nearest = d.argmax(axis=1)
        rows = np.arange(p.shape[0])
        d_max = d[rows, nearest]
        q = p - d_max[:, None] * self.face_normals[nearest]
        outside = np.flatnonzero(d_max > 0.0)
        if len(outside):
            q[outside] = self._project_outside(p[outside], d[outside])
        return q

    def _project_outside(self, p: np.ndarray, d: np.ndarray) -> np.ndarray:
        per_point = len(self.faces) * self._edge_out.shape[1] + 4 * len(self.edges)
        chunk = max(1, 2_000_000 // per_point)  # about 16 MB of temporaries per chunk
        if p.shape[0] > chunk:
            return np.vstack(
                [
                    self._project_outside(p[i : i + chunk], d[i : i + chunk])
                    for i in range(0, len(p), chunk)
                ]
            )
        rows = np.arange(p.shape[0])
        # the in-plane edge normals m_jk are orthogonal to n_j, so m_jk . (plane projection of
        # p onto face j) = m_jk . p: one matrix product tests every face polygon
        faces, k_max = self._edge_out.shape[:2]
        s = (p @ self._edge_out.reshape(-1, 3).T).reshape(-1, faces, k_max)
        in_face = (s - self._edge_out_offset <= self._tol).all(axis=2) & (d > 0.0)
        face = in_face.argmax(axis=1)
        q = p - d[rows, face][:, None] * self.face_normals[face]
        rest = np.flatnonzero(~in_face[rows, face])
        if len(rest):
            x = p[rest][:, None, :]
            t = (p[rest] @ self._seg_d.T - self._seg_ad) / self._seg_dd
            q_edge = self._seg_a + np.clip(t, 0.0, 1.0)[:, :, None] * self._seg_d  # (n, E, 3)
            gap = x - q_edge
            best = np.einsum("nec,nec->ne", gap, gap).argmin(axis=1)
            q[rest] = q_edge[np.arange(len(rest)), best]
        return q

    def project(self, points) -> np.ndarray:
        p, single = _as_points(points)
        q = self._project(p)
        return q[0] if single else q

    def ray_exit(self, origins, directions) -> np.ndarray:
        """Closed form for the convex solid ``N x <= b``: the ray leaves through the first
        plane it crosses outward, ``t = min_{j: n_j . d > 0} (b_j - n_j . o) / (n_j . d)``
        (clamped at 0: an origin on a face the ray leaves through stays where it is)."""
        o, single = _as_points(origins, "origins")
        d, _ = _as_points(directions, "directions")
        d = d / np.maximum(row_norm(d), 1e-300)[:, None]
        rate = d @ self.face_normals.T  # (n, F)
        gap = self.face_offsets - o @ self.face_normals.T
        t = np.where(rate > 1e-12, gap / np.where(rate > 1e-12, rate, 1.0), np.inf).min(axis=1)
        t = np.maximum(np.where(np.isfinite(t), t, 0.0), 0.0)
        x = self._project(o + t[:, None] * d)
        return x[0] if single else x

    def signed_distance(self, points) -> np.ndarray:
        """|p - project(p)| outside, max_j (n_j . p - b_j) <= 0 inside (the nearest plane)."""
        p, single = _as_points(points)
        d = (p @ self.face_normals.T - self.face_offsets).max(axis=1)
        outside = d > 0.0
        if outside.any():
            d[outside] = row_norm(p[outside] - self._project(p[outside]))
        return d[0] if single else d

    def _face_index(self, p: np.ndarray, q: np.ndarray, face_hint) -> np.ndarray:
        tol = self._tol
        on = np.abs(q @ self.face_normals.T - self.face_offsets) <= tol  # (n, F)
        d = (p @ self.face_normals.T - self.face_offsets).max(axis=1)
        sigma = np.sign(np.where(np.abs(d) <= tol * 1e-3, 0.0, d))
        score = ((p - q) * sigma[:, None]) @ self.face_normals.T
        score = np.where(on, score, -np.inf)
        best = score.max(axis=1, keepdims=True)
        index = np.argmax(score >= best - tol, axis=1)
        if face_hint is not None:
            hint = _as_hint(face_hint, p.shape[0], len(self.faces))
            valid = on[np.arange(p.shape[0]), hint]
            index = np.where(valid, hint, index)
        return index

    def _locate(self, p: np.ndarray, face_hint):
        q = self._project(p)
        return q, self._face_index(p, q, face_hint)

    def face_index(self, points, face_hint=None) -> np.ndarray:
        """Index into ``faces`` of the face each point is assigned to (module docstring rule)."""
        p, single = _as_points(points)
        index = np.asarray(self._locate(p, face_hint)[1], dtype=int)
        return index[0] if single else index

    def normal(self, points, face_hint=None) -> np.ndarray:
        p, single = _as_points(points)
        n = self.face_normals[self._locate(p, face_hint)[1]]
        return n[0] if single else n

    def tangent_frame(self, points, face_hint=None) -> tuple[np.ndarray, np.ndarray]:
        p, single = _as_points(points)
        index = self._locate(p, face_hint)[1]
        t1, t2 = self._face_t1[index], self._face_t2[index]
        return (t1[0], t2[0]) if single else (t1, t2)

    def surface_frame(self, points, face_hint=None):
        p, single = _as_points(points)
        q, index = self._locate(p, face_hint)
        frames = self._face_frames[index]
        if single:
            return q[0], frames[0, 0], frames[0, 1], frames[0, 2]
        return q, frames[:, 0], frames[:, 1], frames[:, 2]

    def curvature(self, points, face_hint=None) -> np.ndarray:
        """Zero on every flat face (3.16-3.18), also at edges and vertices by the face rule."""
        p, single = _as_points(points)
        k = np.zeros((p.shape[0], 2, 2))
        return k[0] if single else k

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        n = _check_count(n)
        rng = _rng(rng)
        triangles = np.array(
            [
                [face.vertices[0], face.vertices[i], face.vertices[i + 1]]
                for face in self.faces
                for i in range(1, len(face.vertices) - 1)
            ]
        )
        areas = 0.5 * np.linalg.norm(
            np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]),
            axis=1,
        )
        pick = rng.choice(len(triangles), size=n, p=areas / areas.sum())
        u, v = rng.random(n), rng.random(n)
        flip = u + v > 1.0
        u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
        tri = triangles[pick]
        return (
            tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
        )


def _polygon_loop(points: np.ndarray, ids: np.ndarray, normal: np.ndarray, tol: float) -> list:
    """Indices (into ``points``) of the convex polygon through the coplanar ``points[ids]``:
    near-duplicates and collinear points removed, ordered counter-clockwise about ``normal``."""
    if len(ids) == 3:
        a, b, c = points[ids]
        forward = float(cross(b - a, c - a) @ normal) > 0.0
        return [int(ids[0]), int(ids[1]), int(ids[2])] if forward else [int(i) for i in ids[::-1]]
    kept: list[int] = []
    for i in ids:
        if all(np.abs(points[i] - points[k]).max() > 1e2 * tol for k in kept):
            kept.append(int(i))
    pts = points[kept]
    t1, t2 = default_tangents(normal[None])
    rel = pts - pts.mean(axis=0)
    order = [kept[k] for k in np.argsort(np.arctan2(rel @ t2[0], rel @ t1[0]))]
    changed = True
    while changed and len(order) > 3:
        changed = False
        for k in range(len(order)):
            prev, cur, nxt = (
                points[order[k - 1]],
                points[order[k]],
                points[order[(k + 1) % len(order)]],
            )
            area = float(cross(cur - prev, nxt - cur) @ normal)
            if abs(area) <= 1e2 * tol * float(row_norm(nxt - prev)):
                del order[k]
                changed = True
                break
    return order


def read_mesh_vertices(path) -> np.ndarray:
    """Vertex coordinates (m, 3) of an OBJ or STL (ASCII or binary) file.

    OBJ: every ``v x y z [w]`` line (other records are ignored). STL: binary when the file
    size equals 84 + 50 * (triangle count in the header), otherwise ASCII ``vertex x y z``
    lines. Raises GraspInputError for a missing, unreadable or vertex-less file.
    """
    file = Path(path)
    try:
        data = file.read_bytes()
    except OSError as exc:
        raise GraspInputError(f"cannot read mesh file {str(path)!r}: {exc}") from exc
    suffix = file.suffix.lower()
    rows: list[list[float]] = []
    try:
        if suffix == ".obj":
            for line in data.decode("utf-8", errors="replace").splitlines():
                fields = line.split()
                if len(fields) >= 4 and fields[0] == "v":
                    rows.append([float(x) for x in fields[1:4]])
        elif suffix == ".stl":
            count = int.from_bytes(data[80:84], "little") if len(data) >= 84 else -1
            if len(data) == 84 + 50 * count:
                records = np.frombuffer(
                    data[84:],
                    dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                )
                rows = records["v"].reshape(-1, 3).astype(float).tolist()
            else:
                for line in data.decode("utf-8", errors="replace").splitlines():
                    fields = line.split()
                    if len(fields) == 4 and fields[0].lower() == "vertex":
                        rows.append([float(x) for x in fields[1:4]])
        else:
            raise GraspInputError(f"mesh file must be .obj or .stl, got {str(path)!r}")
    except ValueError as exc:
        if isinstance(exc, GraspInputError):
            raise
        raise GraspInputError(f"malformed vertex in mesh file {str(path)!r}: {exc}") from exc
    if not rows:
        raise GraspInputError(f"mesh file {str(path)!r} has no vertices")
    return as_finite_array(rows, f"vertices of {str(path)!r}", shape=(None, 3))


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
        self.size = _positive_sizes(size, "size", 3)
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
        p, single = _as_points(points)
        q = self._locate_small(p, None)[0] if p.shape[0] <= _SMALL_BATCH else self._project(p)
        return q[0] if single else q

    def signed_distance(self, points) -> np.ndarray:
        p, single = _as_points(points)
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
            hint = _as_hint(face_hint, p.shape[0], 6)
            valid = on[np.arange(p.shape[0]), hint]
            index = np.where(valid, hint, index)
        return index

    def _locate_small(self, p: np.ndarray, face_hint) -> tuple[np.ndarray, list[int]]:
        """Scalar-Python version of ``_project`` + ``_face_index`` for a few points: the same
        rule, without the per-call overhead of a dozen numpy operations."""
        h = self._half_list
        tol = self._tol
        hints = None if face_hint is None else _as_hint(face_hint, p.shape[0], 6).tolist()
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
        n = _check_count(n)
        rng = _rng(rng)
        s = self.size
        areas = np.repeat([s[1] * s[2], s[2] * s[0], s[0] * s[1]], 2)
        face = rng.choice(6, size=n, p=areas / areas.sum())
        points = rng.uniform(-self.half, self.half, size=(n, 3))
        axis = face // 2
        sign = np.where(face % 2 == 0, 1.0, -1.0)
        points[np.arange(n), axis] = sign * self.half[axis]
        return points


def _as_hint(face_hint, count: int, num_faces: int) -> np.ndarray:
    hint = np.asarray(face_hint)
    if hint.ndim == 0:
        hint = np.full(count, hint)
    if hint.shape != (count,) or not np.issubdtype(hint.dtype, np.integer):
        raise GraspInputError(
            f"face_hint must be an integer or {count} integers, got {face_hint!r}"
        )
    if np.any((hint < 0) | (hint >= num_faces)):
        raise GraspInputError(f"face_hint must be in [0, {num_faces}), got {face_hint!r}")
    return hint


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
        self.radii = _positive_sizes(radii, "radii", 3)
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
        p, single = _as_points(points)
        q = self._project(p)
        return q[0] if single else q

    def ray_exit(self, origins, directions) -> np.ndarray:
        """Closed form: the larger root t of ``sum_k ((o_k + t d_k) / a_k)^2 = 1`` (clamped at
        0), projected onto the surface to remove round-off."""
        o, single = _as_points(origins, "origins")
        d, _ = _as_points(directions, "directions")
        d = d / np.maximum(row_norm(d), 1e-300)[:, None]
        a = ((d / self.radii) ** 2).sum(axis=1)
        b = ((o * d) / self._a2).sum(axis=1)
        c = ((o / self.radii) ** 2).sum(axis=1) - 1.0
        t = np.maximum((-b + np.sqrt(np.maximum(b * b - a * c, 0.0))) / a, 0.0)
        x = self._project(o + t[:, None] * d)
        return x[0] if single else x

    def signed_distance(self, points) -> np.ndarray:
        p, single = _as_points(points)
        level = ((p / self.radii) ** 2).sum(axis=1) - 1.0
        dist = row_norm(p - self._project(p))
        d = np.where(level < 0.0, -dist, dist)
        return d[0] if single else d

    def _normals(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = q / self._a2
        norm = row_norm(g)
        return g / norm[:, None], norm

    def normal(self, points, face_hint=None) -> np.ndarray:
        p, single = _as_points(points)
        n = self._normals(self._project(p))[0]
        return n[0] if single else n

    def tangent_frame(self, points, face_hint=None) -> tuple[np.ndarray, np.ndarray]:
        p, single = _as_points(points)
        t1, t2 = default_tangents(self._normals(self._project(p))[0])
        return (t1[0], t2[0]) if single else (t1, t2)

    def surface_frame(self, points, face_hint=None):
        p, single = _as_points(points)
        q = self._project(p)
        n = self._normals(q)[0]
        t1, t2 = default_tangents(n)
        return (q[0], n[0], t1[0], t2[0]) if single else (q, n, t1, t2)

    def curvature(self, points, face_hint=None) -> np.ndarray:
        """K = T^T A T / |A x| at the projected point x (see the class docstring)."""
        p, single = _as_points(points)
        n, norm = self._normals(self._project(p))
        t1, t2 = default_tangents(n)
        frame = np.stack([t1, t2], axis=2)  # (n, 3, 2)
        k = np.einsum("nci,c,ncj->nij", frame, 1.0 / self._a2, frame) / norm[:, None, None]
        return k[0] if single else k

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        """Uniform by area: points a * u (u uniform on the unit sphere) accepted with
        probability a_min |A x| (the area element ratio), so the result is exact."""
        n = _check_count(n)
        rng = _rng(rng)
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
        r = float(_positive_sizes(radius, "radius", 1)[0])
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
        p, single = _as_points(points)
        d = row_norm(p) - self.radius
        return d[0] if single else d

    def curvature(self, points, face_hint=None) -> np.ndarray:
        p, single = _as_points(points)
        k = np.broadcast_to(np.eye(2) / self.radius, (p.shape[0], 2, 2)).copy()
        return k[0] if single else k

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        n = _check_count(n)
        u = _rng(rng).normal(size=(n, 3))
        return self.radius * u / np.linalg.norm(u, axis=1, keepdims=True)


def check_contacts_on_surface(
    shape: Shape, positions, normals, distance_tolerance: float | None = None, min_cos=0.5
) -> None:
    """Raise GraspInputError naming the first contact that is physically inconsistent with
    ``shape``: farther than ``distance_tolerance`` from the surface (default 5 % of
    the shape's characteristic length) or whose normal is not outward, i.e. makes an angle of
    more than ``arccos(min_cos)`` (60 degrees) with the surface normal there. On a polyhedron
    every face through the contact's projection counts (a contact on an edge may carry either
    face's normal)."""
    p, _ = _as_points(positions, "positions")
    n, _ = _as_points(normals, "normals")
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
