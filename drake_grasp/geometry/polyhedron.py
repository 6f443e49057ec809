"""Convex polyhedra: the convex hull of a vertex set, its faces, and the face rule for normals
on edges and vertices (module docstring of :mod:`drake_grasp.geometry.shapes` for the
conventions).

Normals on edges and vertices (thesis 3.5: "we strictly set the surface normal of contact points
near the edges to the normal of their corresponding surface"): every point is assigned ONE face
by :meth:`ConvexPolyhedron.face_index` and gets that face's normal, tangent frame and zero
curvature. The rule, with ``q`` the projection of ``p``:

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

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_grasp._validation import MIN_SIZE, as_finite_array, as_point
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.shapes import (
    Shape,
    as_points,
    as_rng,
    check_count,
    cross,
    default_tangents,
    positive_sizes,
    row_norm,
)

__all__ = ["ConvexPolyhedron", "Face", "as_face_hint", "read_mesh_vertices"]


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
        radius = float(positive_sizes(circumradius, "circumradius", 1)[0])
        length = float(positive_sizes(height, "height", 1)[0])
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
        p, single = as_points(points)
        q = self._project(p)
        return q[0] if single else q

    def ray_exit(self, origins, directions) -> np.ndarray:
        """Closed form for the convex solid ``N x <= b``: the ray leaves through the first
        plane it crosses outward, ``t = min_{j: n_j . d > 0} (b_j - n_j . o) / (n_j . d)``
        (clamped at 0: an origin on a face the ray leaves through stays where it is)."""
        o, single = as_points(origins, "origins")
        d, _ = as_points(directions, "directions")
        d = d / np.maximum(row_norm(d), 1e-300)[:, None]
        rate = d @ self.face_normals.T  # (n, F)
        gap = self.face_offsets - o @ self.face_normals.T
        t = np.where(rate > 1e-12, gap / np.where(rate > 1e-12, rate, 1.0), np.inf).min(axis=1)
        t = np.maximum(np.where(np.isfinite(t), t, 0.0), 0.0)
        x = self._project(o + t[:, None] * d)
        return x[0] if single else x

    def signed_distance(self, points) -> np.ndarray:
        """|p - project(p)| outside, max_j (n_j . p - b_j) <= 0 inside (the nearest plane)."""
        p, single = as_points(points)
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
            hint = as_face_hint(face_hint, p.shape[0], len(self.faces))
            valid = on[np.arange(p.shape[0]), hint]
            index = np.where(valid, hint, index)
        return index

    def _locate(self, p: np.ndarray, face_hint):
        q = self._project(p)
        return q, self._face_index(p, q, face_hint)

    def face_index(self, points, face_hint=None) -> np.ndarray:
        """Index into ``faces`` of the face each point is assigned to (module docstring rule)."""
        p, single = as_points(points)
        index = np.asarray(self._locate(p, face_hint)[1], dtype=int)
        return index[0] if single else index

    def normal(self, points, face_hint=None) -> np.ndarray:
        p, single = as_points(points)
        n = self.face_normals[self._locate(p, face_hint)[1]]
        return n[0] if single else n

    def tangent_frame(self, points, face_hint=None) -> tuple[np.ndarray, np.ndarray]:
        p, single = as_points(points)
        index = self._locate(p, face_hint)[1]
        t1, t2 = self._face_t1[index], self._face_t2[index]
        return (t1[0], t2[0]) if single else (t1, t2)

    def surface_frame(self, points, face_hint=None):
        p, single = as_points(points)
        q, index = self._locate(p, face_hint)
        frames = self._face_frames[index]
        if single:
            return q[0], frames[0, 0], frames[0, 1], frames[0, 2]
        return q, frames[:, 0], frames[:, 1], frames[:, 2]

    def curvature(self, points, face_hint=None) -> np.ndarray:
        """Zero on every flat face (3.16-3.18), also at edges and vertices by the face rule."""
        p, single = as_points(points)
        k = np.zeros((p.shape[0], 2, 2))
        return k[0] if single else k

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        n = check_count(n)
        rng = as_rng(rng)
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


def as_face_hint(face_hint, count: int, num_faces: int) -> np.ndarray:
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
