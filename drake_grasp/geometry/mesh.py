"""Triangle-mesh shapes: closest points, smooth normals and curvature on non-convex meshes.

:class:`MeshShape` implements the :class:`~drake_grasp.geometry.shapes.Shape` interface on a
triangle mesh of any size and shape (convex or not), so that the position controllers run on
the real surface of a scanned object.

* **Closest point** (``project``): exact point-triangle distances (Ericson, *Real-Time
  Collision Detection*, 5.1.5) on candidate triangles from a spatial index, a scipy
  ``cKDTree`` over proxy points: each triangle's centroid, plus a barycentric grid on the
  triangles larger than ``r0`` (the median centroid-to-vertex radius), so that every point of
  every triangle lies within ``r0`` of one of its own proxies. For a query p the nearest proxy
  gives an upper bound d on the distance; any triangle at distance <= d has a proxy
  within d + r0 of p, so the triangles of all proxies in that ball contain the exact closest
  point. Ties (a point on an edge or vertex) go to the triangle whose plane normal is most
  aligned with ``p - q``, then to the lowest triangle index.
* **Normals** interpolated across faces, so that a tessellated curved surface behaves like a
  smooth one. Triangles are grouped into smoothing groups: connected across edges whose two
  faces are within ``crease_angle_deg`` (default 30) of each other; across any other edge (a
  crease, e.g. a box edge) the normal jumps from one face to the next, as on
  :class:`~drake_grasp.geometry.polyhedron.ConvexPolyhedron`, and the controllers' edge unfolding
  applies. Within a group, ``normals="kernel"`` (default) is a C2 field: the normalised sum of
  the area-weighted face normals of the group's triangles whose centroids lie within
  ``kernel_radius`` h of the point (default: 3 median edge lengths, but at most a tenth of the
  bounding radius L and at least 1.5 edge lengths), weighted by the Wendland
  kernel ``(1 - r)^4 (4 r + 1)``, r = distance / h, and restricted to triangles facing the
  same side as the point's own (a thin wall's other side is not blended in). A flat region
  (all those normals equal) has exactly the face normal and zero curvature.
  ``normals="phong"`` is the classic alternative: per-corner normals (angle-weighted mean of
  the group's face normals around the vertex) interpolated barycentrically, which is only C0
  across triangle edges: good on clean tessellations of smooth surfaces, worst on scans (the
  shares of starts reaching UFE with each field: docs/shapes.md, "Position control on meshes
  (measured)").
* **Curvature**: the derivative of the normal field, ``dn = [t1 t2] K du`` for a step
  ``du`` along (t1, t2) retracted onto the triangle's plane: ``K = T' (dn/dx) P T`` with
  ``dn/dx = (I - n n') dM/dx / |M|`` of the field's unnormalised sum M, P the projector onto
  the triangle's plane. A normal field that is not the exact normal of a smooth surface has a
  non-symmetric derivative, so K is in general NOT symmetric (on a scanned mesh the
  antisymmetric part is as large as the symmetric one); it is returned as is, since the
  controllers' Gauss-Newton steps need the true derivative (their moment gradient uses K').
  About I / r on a tessellated sphere of radius r.
* **Signed distance**: the sign from the angle-weighted pseudo-normal of the closest feature
  (Baerentzen & Aanaes 2005: the face normal inside a face, the sum of the two face normals on
  an edge, the angle-weighted vertex normal at a vertex): correct for closed, consistently
  oriented meshes.
* **Rays** (``ray_exit``, used by the controllers' escape): Moeller-Trumbore over all
  triangles, the first crossing at t > 0 through a triangle facing along the ray.

Mass properties: from the mesh when it is watertight (closed, consistently wound), else from
its convex hull; ``mass_properties_from`` says which ("mesh" or "convex_hull").
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from drake_grasp._validation import as_finite_array, is_file
from drake_grasp.errors import GraspInputError
from drake_grasp.geometry.mesh_files import MESH_SUFFIXES, read_mesh_file
from drake_grasp.geometry.shapes import (
    Shape,
    as_points,
    as_rng,
    check_count,
    cross,
    default_tangents,
    row_norm,
)
from drake_grasp.geometry.triangles import (
    closest_points_on_triangles,
    consistent_winding,
    corner_normals,
    edge_partners,
    smoothing_groups,
    triangle_proxies,
)

__all__ = ["MeshShape"]

_KERNEL_EDGES = 3.0  # default kernel radius, in median edge lengths
_CACHE = 8  # located point sets kept (normal, tangent_frame and curvature share one query)


class MeshShape(Shape):
    """A triangle mesh in its frame O (module docstring).

    Args:
        vertices: (m, 3) finite coordinates [m].
        faces: (k, 3) vertex indices per triangle, k >= 1.
        crease_angle_deg: faces meeting at more than this angle keep separate normals (a
            crease, as on a polyhedron); below it the normal is interpolated (smooth).
        normals: ``"kernel"`` (default, C2) or ``"phong"`` (module docstring).
        kernel_radius: h of the kernel field [m] (default ``min(3 e, max(1.5 e, 0.1 L))``, e the
            median edge length, L the bounding radius).
        name: a label for messages (e.g. the file name).

    Duplicate vertices are merged, degenerate (zero-area) triangles dropped, and the winding
    made consistent and outward (trimesh's repair). Raises GraspInputError for an empty mesh,
    non-finite coordinates, out-of-range indices, no triangle of non-zero area, or a mesh
    enclosing no volume (neither the mesh nor its convex hull).

    Attributes:
        vertices, faces: the cleaned arrays.
        face_normals: (k, 3) unit plane normals, outward.
        corner_normals: (k, 3, 3) the Phong normals at each triangle's corners.
        smoothing_group: (k,) the smoothing group of each triangle; kernel_radius: h [m].
        watertight: the mesh is closed and consistently wound.
        mass_properties_from: ``"mesh"`` (watertight) or ``"convex_hull"``.
        volume: [m^3]; center_of_mass: (3,) [m]; unit_inertia: (3, 3) inertia per unit mass
            about the centre of mass, axes of O [m^2] (see :meth:`inertia`).
        center: centre of the bounding box; characteristic_length: bounding-sphere radius
            about it.
    """

    def __init__(
        self,
        vertices,
        faces,
        *,
        crease_angle_deg: float = 30.0,
        normals: str = "kernel",
        kernel_radius: float | None = None,
        name: str = "mesh",
    ):
        import trimesh

        self.name = str(name)
        points = np.asarray(vertices, dtype=float) if _is_numeric(vertices) else None
        if points is None:
            raise GraspInputError(f"{self.name}: vertices must be numeric")
        if points.size == 0:
            raise GraspInputError(f"{self.name}: the mesh is empty (no vertices)")
        if points.ndim != 2 or points.shape[1] != 3:
            raise GraspInputError(
                f"{self.name}: vertices must have shape (m, 3), got {points.shape}"
            )
        if not np.isfinite(points).all():
            raise GraspInputError(f"{self.name}: vertices must be finite (NaN or inf found)")
        tris = np.asarray(faces)
        if tris.size == 0:
            raise GraspInputError(f"{self.name}: the mesh is empty (no triangles)")
        if tris.ndim != 2 or tris.shape[1] != 3 or not np.issubdtype(tris.dtype, np.integer):
            raise GraspInputError(
                f"{self.name}: faces must be integer triples, shape (k, 3), got {tris.shape} "
                f"of {tris.dtype}"
            )
        if tris.min() < 0 or tris.max() >= len(points):
            raise GraspInputError(
                f"{self.name}: face indices must be in [0, {len(points)}), got "
                f"[{tris.min()}, {tris.max()}]"
            )
        angle = float(as_finite_array(crease_angle_deg, "crease_angle_deg", shape=()))
        if not 0.0 <= angle <= 180.0:
            raise GraspInputError(f"crease_angle_deg must be in [0, 180], got {angle!r}")
        self.crease_angle_deg = angle
        if normals not in ("kernel", "phong"):
            raise GraspInputError(f"normals must be 'kernel' or 'phong', got {normals!r}")
        self.normals_method = normals
        self._kernel_radius_arg = kernel_radius
        mesh = trimesh.Trimesh(points, tris, process=True, validate=False)
        mesh.update_faces(
            mesh.nondegenerate_faces(height=1e-12 * float(np.ptp(points, axis=0).max()))
        )
        mesh.update_faces(mesh.unique_faces())
        if len(mesh.faces) == 0:
            raise GraspInputError(f"{self.name}: no triangle has a non-zero area")
        faces_fixed = consistent_winding(np.asarray(mesh.faces, dtype=np.int64))
        mesh = trimesh.Trimesh(mesh.vertices, faces_fixed, process=False)
        if mesh.is_watertight and mesh.volume < 0.0:
            mesh.invert()  # closed and consistently wound: outward when the volume is positive
        self._mesh = mesh
        self.vertices = np.array(mesh.vertices, dtype=float)
        self.faces = np.array(mesh.faces, dtype=np.int64)
        self.watertight = bool(mesh.is_watertight and mesh.is_winding_consistent)
        self._init_mass_properties(mesh)
        if not self.watertight:
            # an open mesh: orient it so that the normals point away from the hull's interior
            # on average (a closed mesh is oriented by its signed volume above)
            centre = self.center_of_mass
            outward = np.einsum(
                "ij,ij->",
                mesh.face_normals * mesh.area_faces[:, None],
                mesh.triangles_center - centre,
            )
            if outward < 0.0:
                self.faces = self.faces[:, ::-1].copy()
        self._init_geometry()
        self._cache: OrderedDict = OrderedDict()
        self._field_cache: OrderedDict = OrderedDict()

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_file(
        cls,
        path,
        scale: float = 1.0,
        *,
        transform=None,
        crease_angle_deg: float = 30.0,
        normals: str = "kernel",
    ) -> MeshShape:
        """Read an OBJ, STL, PLY, OFF, glTF or GLB file with trimesh (every mesh of a scene
        concatenated with its node transforms; materials and textures ignored).

        Args:
            path: the file.
            scale: multiplies the coordinates (for files not in metres; e.g. 0.001 for mm).
            transform: optional 4x4 pose applied after scaling (e.g. a visual's pose in its
                body frame from an SDF).
            crease_angle_deg: see the class.

        Coordinates are the file's own (glTF files are y-up by the glTF convention; trimesh
        does not rotate them). Raises GraspInputError for a missing or unreadable file, an
        unknown format and every problem the constructor checks."""

        file = Path(path)
        factor = float(as_finite_array(scale, "scale", shape=()))
        if factor <= 0.0:
            raise GraspInputError(f"scale must be > 0, got {scale!r}")
        if not is_file(file):
            raise GraspInputError(f"mesh file {str(path)!r} not found")
        if file.suffix.lower() not in MESH_SUFFIXES:
            raise GraspInputError(
                f"mesh file {str(path)!r}: unknown format {file.suffix!r}; expected one of "
                f"{list(MESH_SUFFIXES)}"
            )
        vertices, faces = read_mesh_file(file)
        vertices = vertices * factor
        if transform is not None:
            pose = as_finite_array(transform, "transform", shape=(4, 4))
            vertices = vertices @ pose[:3, :3].T + pose[:3, 3]
        return cls(
            vertices,
            faces,
            crease_angle_deg=crease_angle_deg,
            normals=normals,
            name=file.name,
        )

    def _init_mass_properties(self, mesh) -> None:
        source = mesh if self.watertight else None
        if source is not None and not mesh.volume > 0.0:
            source = None
        if source is None:
            try:
                source = mesh.convex_hull
            except Exception as exc:  # Qhull: coplanar or collinear points
                raise GraspInputError(
                    f"{self.name}: the mesh encloses no volume (flat or degenerate; its convex "
                    f"hull fails: {exc})"
                ) from exc
            self.mass_properties_from = "convex_hull"
        else:
            self.mass_properties_from = "mesh"
        volume = float(source.volume)
        extent = float(np.ptp(self._mesh.vertices, axis=0).max())
        if not volume > 1e-12 * extent**3:
            raise GraspInputError(
                f"{self.name}: the mesh has zero volume ({volume:.3g} m^3 from its "
                f"{self.mass_properties_from.replace('_', ' ')})"
            )
        self.volume = volume
        self.center_of_mass = np.array(source.center_mass, dtype=float)
        # trimesh: density 1, so the inertia is that of a mass equal to the volume
        self.unit_inertia = np.array(source.moment_inertia, dtype=float) / volume

    def _init_geometry(self) -> None:
        v, f = self.vertices, self.faces
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        self._a, self._b, self._c = a, b, c
        normal = cross(b - a, c - a)
        double_area = row_norm(normal)
        self.face_normals = normal / double_area[:, None]
        self.face_areas = 0.5 * double_area
        # corner angles, for angle-weighted normals
        corners = np.stack([a, b, c], axis=1)  # (k, 3, 3)
        e1 = np.roll(corners, -1, axis=1) - corners
        e2 = np.roll(corners, 1, axis=1) - corners
        cos = np.einsum("kij,kij->ki", e1, e2) / (row_norm(e1) * row_norm(e2))
        corner_angle = np.arccos(np.clip(cos, -1.0, 1.0))  # (k, 3)
        self.corner_normals = corner_normals(
            self.faces, self.face_normals, corner_angle, len(self.vertices), self.crease_angle_deg
        )
        # vertex pseudo-normals (all incident faces, angle-weighted) for the sign
        pseudo = np.zeros_like(v)
        np.add.at(
            pseudo,
            f.reshape(-1),
            (corner_angle[..., None] * self.face_normals[:, None]).reshape(-1, 3),
        )
        self._vertex_pseudo = pseudo
        # edge neighbours: the face across each triangle edge (k, 3); edge j is corners j, j+1
        self._edge_partner = edge_partners(f)
        lo, hi = v.min(axis=0), v.max(axis=0)
        self.center = 0.5 * (lo + hi)
        self._length = float(row_norm(v - self.center).max())
        # spatial index: centroids plus grids on large triangles
        centroid = (a + b + c) / 3.0
        radius = np.max(
            np.stack([row_norm(a - centroid), row_norm(b - centroid), row_norm(c - centroid)]),
            axis=0,
        )
        r0 = max(float(np.median(radius)), 1e-9 * self._length)
        proxies, owners = triangle_proxies(a, b, c, centroid, radius, r0)
        self._init_kernel(centroid)
        self._proxy_owner = owners
        self._tree = cKDTree(proxies)
        self._r0 = r0 * (1.0 + 1e-9) + 1e-12 * self._length

    def _init_kernel(self, centroid: np.ndarray) -> None:
        """Smoothing groups (triangles connected across edges flatter than the crease angle)
        and the centroid index of the kernel normal field."""
        self.smoothing_group = smoothing_groups(
            self._edge_partner, self.face_normals, self.crease_angle_deg
        )
        edges = np.concatenate(
            [row_norm(self._b - self._a), row_norm(self._c - self._b), row_norm(self._a - self._c)]
        )
        if self._kernel_radius_arg is None:
            # 3 median edge lengths (smooths a scan's triangle-scale bumps), but at most a
            # tenth of the bounding radius (the field must follow the shape: a wider kernel on
            # a torus' tube averages over much of it) and at least 1.5 edges (enough triangles)
            edge = float(np.median(edges))
            h = min(_KERNEL_EDGES * edge, max(1.5 * edge, 0.1 * self._length))
        else:
            h = float(as_finite_array(self._kernel_radius_arg, "kernel_radius", shape=()))
            if not h > 0.0:
                raise GraspInputError(f"kernel_radius must be > 0, got {h!r}")
        self.kernel_radius = h
        self._centroids = centroid
        self._centroid_tree = cKDTree(centroid)
        self._weighted_normals = self.face_normals * self.face_areas[:, None]

    def _kernel_field(self, q: np.ndarray, tri: np.ndarray, with_derivative: bool):
        """n(x) = M / |M|, M(x) = sum_j A_j N_j phi(|x - c_j| / h) over the triangles j of the
        smoothing group of x's triangle (A_j area, N_j normal, c_j centroid, phi the Wendland
        C2 kernel (1 - r)^4 (4 r + 1) on r < 1); optionally dn/dx (n, 3, 3)."""
        h = self.kernel_radius
        balls = self._centroid_tree.query_ball_point(q, h)
        sizes = np.fromiter((len(x) for x in balls), dtype=np.int64, count=len(q))
        rows = np.repeat(np.arange(len(q)), sizes)
        cols = np.fromiter((i for b in balls for i in b), dtype=np.int64, count=int(sizes.sum()))
        same = self.smoothing_group[cols] == self.smoothing_group[tri[rows]]
        # only triangles facing the same side (thin walls: the other side is not blended in)
        same &= np.einsum("ij,ij->i", self.face_normals[cols], self.face_normals[tri[rows]]) > 0.0
        rows, cols = rows[same], cols[same]
        gap = q[rows] - self._centroids[cols]
        r = row_norm(gap) / h
        one = 1.0 - r
        phi = one**4 * (4.0 * r + 1.0)
        m = np.zeros((len(q), 3))
        np.add.at(m, rows, phi[:, None] * self._weighted_normals[cols])
        # the triangle itself always counts (a point farther than h from every centroid)
        m += 1e-300 * self.face_normals[tri]
        norm = row_norm(m)
        n = m / norm[:, None]
        if not with_derivative:
            return n, None
        # d phi / dx = -20 r (1 - r)^3 * (x - c) / (r h^2)  =  -20 (1 - r)^3 (x - c) / h^2
        dphi = (-20.0 * one**3 / h**2)[:, None] * gap  # (pairs, 3)
        dm = np.zeros((len(q), 3, 3))
        np.add.at(dm, rows, self._weighted_normals[cols][:, :, None] * dphi[:, None, :])
        dn = (dm - n[:, :, None] * np.einsum("ri,rij->rj", n, dm)[:, None, :]) / norm[:, None, None]
        return n, dn

    def _field(self, p: np.ndarray, with_derivative: bool = False):
        """(q, n, dn/dx or None) at the closest surface points of ``p`` (cached)."""
        q, tri, w = self._locate(p)
        key = (p.tobytes(), with_derivative)
        hit = self._field_cache.get(key)
        if hit is not None:
            return hit
        if self.normals_method == "phong":
            n, _ = self._interpolated(tri, w)
            dn = self._phong_derivative(tri, w, n) if with_derivative else None
        else:
            n, dn = self._kernel_field(q, tri, with_derivative)
        result = (q, n, dn)
        self._field_cache[key] = result
        if len(self._field_cache) > 2 * _CACHE:
            self._field_cache.popitem(last=False)
        return result

    def __repr__(self) -> str:
        return (
            f"MeshShape({self.name!r}, {len(self.vertices)} vertices, {len(self.faces)} "
            f"triangles, watertight={self.watertight})"
        )

    #: The normal field is interpolated (not the exact normal of a smooth surface): the
    #: controllers take joint Gauss-Newton steps on both residuals here.
    interpolated_normals = True

    # -- queries --------------------------------------------------------------------------
    @property
    def characteristic_length(self) -> float:
        return self._length

    def inertia(self, mass: float) -> np.ndarray:
        """Rotational inertia (3, 3) about the centre of mass [kg m^2] for a uniform ``mass``
        [kg] (``mass * unit_inertia``)."""
        m = float(as_finite_array(mass, "mass", shape=()))
        if m <= 0.0:
            raise GraspInputError(f"mass must be > 0, got {mass!r}")
        return m * self.unit_inertia

    def _locate(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, triangle index, barycentric weights) of the closest surface points."""
        key = p.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        n = p.shape[0]
        if n == 0:
            result = (np.empty((0, 3)), np.empty(0, dtype=np.int64), np.empty((0, 3)))
            return result
        # every proxy lies on its triangle: the nearest proxy bounds the distance
        bound, _ = self._tree.query(p, k=1)
        balls = self._tree.query_ball_point(p, bound + self._r0)
        sizes = np.fromiter((len(x) for x in balls), dtype=np.int64, count=n)
        rows = np.repeat(np.arange(n), sizes)
        tri = self._proxy_owner[
            np.fromiter((i for ball in balls for i in ball), dtype=np.int64, count=int(sizes.sum()))
        ]
        # one pair per (point, triangle)
        pair = np.unique(rows * len(self.faces) + tri)
        rows, tri = pair // len(self.faces), pair % len(self.faces)
        q, w = closest_points_on_triangles(p[rows], self._a[tri], self._b[tri], self._c[tri])
        gap = p[rows] - q
        d2 = np.einsum("ij,ij->i", gap, gap)
        best = np.full(n, np.inf)
        np.minimum.at(best, rows, d2)
        tol = (1e-12 * self._length) ** 2 + 1e-12 * best[rows]
        tie = d2 <= best[rows] + tol
        # tie-break: plane normal most aligned with p - q, then lowest triangle index
        dist = np.sqrt(d2)
        align = np.abs(np.einsum("ij,ij->i", gap, self.face_normals[tri])) / np.where(
            dist > 0.0, dist, 1.0
        )
        score = np.where(tie, align, -np.inf)
        order = np.lexsort((tri, -score, rows))
        first = np.ones(order.size, dtype=bool)
        first[1:] = rows[order][1:] != rows[order][:-1]
        chosen = order[first]
        result = (q[chosen], tri[chosen], w[chosen])
        self._cache[key] = result
        if len(self._cache) > _CACHE:
            self._cache.popitem(last=False)
        return result

    def _interpolated(self, tri: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = np.einsum("ki,kij->kj", w, self.corner_normals[tri])
        norm = row_norm(m)
        return m / norm[:, None], norm

    def project(self, points) -> np.ndarray:
        p, single = as_points(points)
        q = self._locate(p)[0]
        return q[0] if single else q

    def signed_distance(self, points) -> np.ndarray:
        """|p - q| with the sign of (p - q) . (pseudo-normal of the closest feature)."""
        p, single = as_points(points)
        q, tri, w = self._locate(p)
        tol = 1e-9
        pseudo = self.face_normals[tri].copy()
        zero = w <= tol  # (n, 3): which barycentric weights vanish
        at_vertex = zero.sum(axis=1) >= 2
        if at_vertex.any():
            corner = np.argmax(w[at_vertex], axis=1)
            pseudo[at_vertex] = self._vertex_pseudo[self.faces[tri[at_vertex], corner]]
        on_edge = zero.sum(axis=1) == 1
        if on_edge.any():
            # weight j = 0: the edge opposite corner j, i.e. edge (j + 1, j + 2) = edge j + 1
            edge = (np.argmax(zero[on_edge], axis=1) + 1) % 3
            other = self._edge_partner[tri[on_edge], edge]
            pseudo[on_edge] += self.face_normals[other]
        gap = p - q
        d = row_norm(gap)
        sign = np.where(np.einsum("ij,ij->i", gap, pseudo) < 0.0, -1.0, 1.0)
        out = sign * d
        return out[0] if single else out

    def triangle_index(self, points) -> np.ndarray:
        """The triangle each point's closest surface point lies on."""
        p, single = as_points(points)
        tri = self._locate(p)[1]
        return tri[0] if single else tri

    def normal(self, points, face_hint=None) -> np.ndarray:
        p, single = as_points(points)
        n = self._field(p)[1]
        return n[0] if single else n

    def tangent_frame(self, points, face_hint=None) -> tuple[np.ndarray, np.ndarray]:
        p, single = as_points(points)
        t1, t2 = default_tangents(self._field(p)[1])
        return (t1[0], t2[0]) if single else (t1, t2)

    def surface_frame(self, points, face_hint=None):
        p, single = as_points(points)
        q, n, _ = self._field(p)
        t1, t2 = default_tangents(n)
        return (q[0], n[0], t1[0], t2[0]) if single else (q, n, t1, t2)

    def curvature(self, points, face_hint=None) -> np.ndarray:
        """K = T' (dn/dx) T, the derivative of the normal field in the tangent basis
        (``dn = [t1 t2] K du``; module docstring); not symmetric in general."""
        p, single = as_points(points)
        _, n, dn = self._field(p, with_derivative=True)
        tri = self._locate(p)[1]
        t1, t2 = default_tangents(n)
        frame = np.stack([t1, t2], axis=2)  # (n, 3, 2)
        # a step du along t moves the retracted point by P t du, P the triangle's projector
        fn = self.face_normals[tri]
        moved = frame - fn[:, :, None] * np.einsum("ri,ria->ra", fn, frame)[:, None, :]
        k = np.einsum("ria,rij,rjb->rab", frame, dn, moved)
        k[np.abs(dn).max(axis=(1, 2)) == 0.0] = 0.0
        return k[0] if single else k

    def _phong_derivative(self, tri: np.ndarray, w: np.ndarray, n: np.ndarray) -> np.ndarray:
        """dn/dx (n, 3, 3) of the Phong field inside each triangle:
        (I - n n') (sum_k N_k grad w_k') / |sum_k w_k N_k|."""
        _, norm = self._interpolated(tri, w)
        corners = self.corner_normals[tri]  # (n, 3, 3): corner k's normal in row k
        dn = np.zeros((len(tri), 3, 3))
        curved = np.abs(corners - corners[:, :1]).max(axis=(1, 2)) > 0.0
        if curved.any():
            rows = np.flatnonzero(curved)
            a, b, c = self._a[tri[rows]], self._b[tri[rows]], self._c[tri[rows]]
            fn = self.face_normals[tri[rows]]
            twice = 2.0 * self.face_areas[tri[rows]]
            # grad w_k = fn x (opposite edge) / (2 area): in the plane, normal to that edge
            grads = np.stack([cross(fn, c - b), cross(fn, a - c), cross(fn, b - a)], axis=1)
            grads /= twice[:, None, None]
            dm = np.einsum("rki,rkj->rij", corners[rows], grads)  # sum_k N_k grad w_k'
            nr = n[rows]
            dn[rows] = (dm - nr[:, :, None] * np.einsum("ri,rij->rj", nr, dm)[:, None, :]) / norm[
                rows, None, None
            ]
        return dn

    def sample_surface(self, n: int, rng=None) -> np.ndarray:
        n = check_count(n)
        rng = as_rng(rng)
        pick = rng.choice(len(self.faces), size=n, p=self.face_areas / self.face_areas.sum())
        u, v = rng.random(n), rng.random(n)
        flip = u + v > 1.0
        u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
        a, b, c = self._a[pick], self._b[pick], self._c[pick]
        return a + u[:, None] * (b - a) + v[:, None] * (c - a)

    def ray_exit(self, origins, directions) -> np.ndarray:
        """The first crossing at t > 1e-9 L of each ray through a triangle whose normal points
        along the ray (Moeller-Trumbore over all triangles); a ray that crosses none returns
        its origin's closest surface point."""
        o, single = as_points(origins, "origins")
        d, _ = as_points(directions, "directions")
        d = d / np.maximum(row_norm(d), 1e-300)[:, None]
        e1, e2 = self._b - self._a, self._c - self._a
        out = np.empty_like(o)
        chunk = max(1, 2_000_000 // max(1, len(self.faces)))
        for start in range(0, len(o), chunk):
            oo, dd = o[start : start + chunk], d[start : start + chunk]
            h = cross(dd[:, None, :], e2[None])  # (r, k, 3)
            det = np.einsum("rki,ki->rk", h, e1)
            ok = np.abs(det) > 1e-300
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            s = oo[:, None, :] - self._a[None]
            u = np.einsum("rki,rki->rk", s, h) * inv
            qv = cross(s, e1[None])
            v = np.einsum("rki,ri->rk", qv, dd) * inv
            t = np.einsum("rki,ki->rk", qv, e2) * inv
            facing = np.einsum("ri,ki->rk", dd, self.face_normals) > 0.0
            eps = 1e-12
            hit = ok & facing & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps)
            hit &= t > 1e-9 * self._length
            t = np.where(hit, t, np.inf).min(axis=1)
            found = np.isfinite(t)
            x = oo.copy()
            x[found] = oo[found] + t[found, None] * dd[found]
            out[start : start + chunk] = x
        out = self._locate(out)[0]
        return out[0] if single else out


def _is_numeric(value) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True
