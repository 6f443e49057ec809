"""Normal cones of a triangle mesh: the normals a simulation sees at faces, edges and vertices.

A contact simulated against a triangle mesh feels the plane of the triangle it touches. Inside
a face that is the face normal; on an edge or at a vertex it is any direction of the **normal
cone**, the conic hull of the normals of the faces that meet there (the subgradient of the
mesh's signed distance; the Clarke generalised gradient on a concave edge). This module gives

* :func:`incident_triangles`: the triangles within a tolerance of each point (one inside a
  face, two on an edge, the star at a vertex);
* :func:`contact_features`: whether each point lies inside a face, on an edge or at a vertex
  (by the distinct planes of its incident triangles);
* :func:`cone_angle`: the angle between a direction and a cone (0 inside), by non-negative
  least squares;
* :func:`surface_normals`: the normal a simulation sees at points of a shape: on a mesh the
  face normal of the triangle each point is on (on an edge or at a vertex, that of the
  closest-point query's triangle: a generator of the cone); the shape's normal elsewhere;
* :func:`face_angles_deg`: per contact, the angle between its normal and the nearest face
  normal of the faces at the contact, or 0 when the normal lies inside their cone (the
  ``optimized_n{i}_face_angle_deg`` columns of a result row);
* :func:`strict_equilibrium_check`: the strict UFE test of docs/position_optimization.md
  (contacts within 1e-9 L of a triangle, normals within 0.5 degree of a face normal or inside
  the cone, eps_f <= 1e-12 and eps_tau / L^2 <= 1e-12).

Everything here is evaluated from the triangles themselves (exact point-triangle distances),
independently of the mesh's closest-point index and of the optimiser that produced the contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from drake_grasp.geometry.shapes import row_norm

__all__ = [
    "CONTACT_TOL",
    "FACE_ANGLE_DEG",
    "StrictCheck",
    "cone_angle",
    "contact_features",
    "face_angles_deg",
    "incident_triangles",
    "strict_equilibrium_check",
    "surface_normals",
]

CONTACT_TOL = 1e-9  # a contact is on a triangle within this times L
FACE_ANGLE_DEG = 0.5  # a normal this close to a face normal counts as that face's
INSIDE_DEG = 1e-6  # a normal this close to a cone lies inside it (round-off)


def incident_triangles(mesh, points, tol: float | None = None) -> list[np.ndarray]:
    """Per point, the indices of the triangles within ``tol`` (default 1e-9 L) of it, by exact
    point-triangle distances over the triangles near it (an empty array for a point farther
    than ``tol`` from every triangle)."""
    from drake_grasp.geometry.triangles import closest_points_on_triangles

    p = np.atleast_2d(np.asarray(points, dtype=float))
    tol = CONTACT_TOL * mesh.characteristic_length if tol is None else float(tol)
    # every point of a triangle lies within r0 of one of its proxies
    balls = mesh._tree.query_ball_point(p, tol + mesh._r0)
    out = []
    for point, ball in zip(p, balls):
        tri = np.unique(mesh._proxy_owner[np.asarray(ball, dtype=np.int64)])
        if tri.size == 0:
            out.append(tri)
            continue
        q, _ = closest_points_on_triangles(
            np.broadcast_to(point, (tri.size, 3)), mesh._a[tri], mesh._b[tri], mesh._c[tri]
        )
        out.append(tri[row_norm(q - point) <= tol])
    return out


def contact_features(mesh, points, tol: float | None = None) -> tuple[str, ...]:
    """Per point, ``"face"``, ``"edge"`` or ``"vertex"``: how many distinct planes (face
    normals more than 1e-6 rad apart) its incident triangles (:func:`incident_triangles`) have,
    1, 2 or more (``"off"`` for a point on no triangle). Coplanar triangles count as one face."""
    out = []
    for tri in incident_triangles(mesh, points, tol):
        if tri.size == 0:
            out.append("off")
            continue
        planes: list[np.ndarray] = []
        for g in mesh.face_normals[tri]:
            if all(float(g @ h) < 1.0 - 5e-13 for h in planes):
                planes.append(g)
        out.append(("face", "edge")[len(planes) - 1] if len(planes) <= 2 else "vertex")
    return tuple(out)


def surface_normals(shape, points) -> np.ndarray:
    """(n, 3) outward normals at surface ``points`` (n, 3): on a triangle mesh (a shape with
    ``face_normals`` and ``triangle_index``) the normal of the triangle each point is on,
    inside the normal cone on an edge or at a vertex; ``shape.normal`` on any other shape."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if getattr(shape, "face_normals", None) is None or not hasattr(shape, "triangle_index"):
        return np.asarray(shape.normal(p), dtype=float)
    tri = np.asarray(shape.triangle_index(p)).reshape(-1)
    return np.asarray(shape.face_normals[tri], dtype=float)


def cone_angle(direction, generators) -> float:
    """The angle [rad] between the unit ``direction`` (3,) and the conic hull of the rows of
    ``generators`` (k, 3): 0 inside (to round-off), else the angle to the cone's nearest
    direction (the Euclidean projection, by non-negative least squares). When the whole cone
    is 90 degrees or more away (the projection is 0), the angle to its nearest generator."""
    d = np.asarray(direction, dtype=float)
    g = np.asarray(generators, dtype=float).reshape(-1, 3)
    weights, _ = nnls(g.T, d)
    proj = g.T @ weights
    norm = float(np.linalg.norm(proj))
    if norm <= 1e-15:
        # the whole cone is at 90 degrees or more: the angle to its nearest generator
        cos = np.clip(g @ d / np.maximum(row_norm(g), 1e-300), -1.0, 1.0)
        return float(np.arccos(cos.max()))
    return float(np.arctan2(np.linalg.norm(np.cross(d, proj)), float(d @ proj)))


def face_angles_deg(mesh, positions, normals, tol: float | None = None) -> np.ndarray:
    """Per contact, the angle [deg] between its normal and the nearest face normal of the
    triangles at the contact (:func:`incident_triangles`; the closest triangle when none is
    within ``tol``), or 0 when the normal lies inside the cone of those faces."""
    p = np.atleast_2d(np.asarray(positions, dtype=float))
    n = np.atleast_2d(np.asarray(normals, dtype=float))
    n = n / row_norm(n)[:, None]
    tris = incident_triangles(mesh, p, tol)
    out = np.empty(len(p))
    for i, tri in enumerate(tris):
        if tri.size == 0:
            tri = np.array([int(mesh.triangle_index(p[i]))])
        g = mesh.face_normals[tri]
        cos = np.clip(g @ n[i], -1.0, 1.0)
        nearest = float(np.degrees(np.arccos(cos.max())))
        inside = tri.size > 1 and np.degrees(cone_angle(n[i], g)) <= INSIDE_DEG
        out[i] = 0.0 if inside or nearest <= INSIDE_DEG else nearest
    return out


@dataclass(frozen=True)
class StrictCheck:
    """Result of :func:`strict_equilibrium_check` (every field per grasp, all must hold)."""

    on_surface: bool  # every contact within 1e-9 L of a triangle
    normals_ok: bool  # every normal within 0.5 deg of a face normal or inside the cone
    residuals_ok: bool  # eps_f <= tol and eps_tau / L^2 <= tol
    gap: float  # the largest contact-to-triangle distance [m]
    face_angles_deg: tuple[float, ...]
    force_residual: float
    scaled_moment_residual: float

    @property
    def ufe(self) -> bool:
        return self.on_surface and self.normals_ok and self.residuals_ok


def strict_equilibrium_check(mesh, positions, normals, tol: float = 1e-12) -> StrictCheck:
    """The strict UFE test (module docstring) of contacts ``positions`` with the ``normals``
    an optimiser reports, both (n, 3); the residuals are recomputed from them."""
    from drake_grasp.geometry.triangles import closest_points_on_triangles

    p = np.atleast_2d(np.asarray(positions, dtype=float))
    n = np.atleast_2d(np.asarray(normals, dtype=float))
    length = mesh.characteristic_length
    tri = np.asarray(mesh.triangle_index(p)).reshape(-1)
    q, _ = closest_points_on_triangles(p, mesh._a[tri], mesh._b[tri], mesh._c[tri])
    gap = float(row_norm(q - p).max())
    angles = face_angles_deg(mesh, p, n)
    unit = n / row_norm(n)[:, None]
    f = unit.sum(axis=0)
    c = p.mean(axis=0)
    tau = np.cross(p - c, unit).sum(axis=0)
    eps_f = 0.5 * float(f @ f)
    eps_tau = 0.5 * float(tau @ tau) / length**2
    unit_ok = bool(np.all(np.abs(row_norm(n) - 1.0) <= 1e-9))
    return StrictCheck(
        on_surface=gap <= CONTACT_TOL * length,
        normals_ok=unit_ok and bool(np.all(angles <= FACE_ANGLE_DEG)),
        residuals_ok=eps_f <= tol and eps_tau <= tol,
        gap=gap,
        face_angles_deg=tuple(float(a) for a in angles),
        force_residual=eps_f,
        scaled_moment_residual=eps_tau,
    )


@dataclass(frozen=True)
class MeshFeatures:
    """The edges and vertex stars of a mesh, with their normal-cone generators.

    Attributes:
        edges: (E, 2) vertex indices; edge_faces: (E, 2) the incident triangles (-1: none, a
            boundary edge); triangle_edges: (k, 3) edge j of triangle t joins corners j, j+1.
        vertex_faces: per vertex, the incident triangles (CSR: ``vertex_face_start`` (m + 1,),
            ``vertex_face_index``).
        vertex_axis: (m, 3) unit mean of each vertex's face normals; vertex_radius: (m,) the
            largest angle [rad] between it and a face normal of the star (the cone lies in
            that cap when it is below 90 degrees).
    """

    edges: np.ndarray
    edge_faces: np.ndarray
    triangle_edges: np.ndarray
    vertex_face_start: np.ndarray
    vertex_face_index: np.ndarray
    vertex_axis: np.ndarray
    vertex_radius: np.ndarray

    def vertex_generators(self, mesh, v: int) -> np.ndarray:
        s, e = self.vertex_face_start[v], self.vertex_face_start[v + 1]
        return mesh.face_normals[self.vertex_face_index[s:e]]


def mesh_features(mesh) -> MeshFeatures:
    """The :class:`MeshFeatures` of ``mesh`` (computed once, kept on the mesh)."""
    cached = getattr(mesh, "_normal_cone_features", None)
    if cached is not None:
        return cached
    f = mesh.faces
    k = len(f)
    half = np.sort(np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    edges, inverse = np.unique(half, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    owner = np.repeat(np.arange(k), 3)
    edge_faces = np.full((len(edges), 2), -1, dtype=np.int64)
    order = np.argsort(inverse, kind="stable")
    first = np.ones(order.size, dtype=bool)
    first[1:] = inverse[order][1:] != inverse[order][:-1]
    edge_faces[inverse[order][first], 0] = owner[order][first]
    second = ~first
    edge_faces[inverse[order][second], 1] = owner[order][second]
    m = len(mesh.vertices)
    vertex = f.reshape(-1)
    vorder = np.argsort(vertex, kind="stable")
    start = np.zeros(m + 1, dtype=np.int64)
    start[1:] = np.cumsum(np.bincount(vertex, minlength=m))
    index = owner[vorder]
    total = np.zeros((m, 3))
    np.add.at(total, vertex, mesh.face_normals[owner])
    axis = total / np.maximum(row_norm(total), 1e-300)[:, None]
    cos = np.einsum("ij,ij->i", mesh.face_normals[owner], axis[vertex])
    radius = np.zeros(m)
    np.maximum.at(radius, vertex, np.arccos(np.clip(cos, -1.0, 1.0)))
    features = MeshFeatures(
        edges=edges,
        edge_faces=edge_faces,
        triangle_edges=inverse.reshape(k, 3),
        vertex_face_start=start,
        vertex_face_index=index,
        vertex_axis=axis,
        vertex_radius=radius,
    )
    mesh._normal_cone_features = features
    return features


def pair_cone_normals(mesh, positions, slack_deg: float = 0.0):
    """The equilibrium test of two contacts on a mesh's own normals: outward normals n1 = s u,
    n2 = -n1 with u = (p1 - p2) / |p1 - p2| and s = +1 (a squeeze) or -1, each in the normal
    cone of the faces at its contact (:func:`incident_triangles`) or within ``slack_deg`` of
    one of their face normals. Returns the (2, 3) normals (the squeeze first) or None when
    neither sign fits (or a contact is off the surface)."""
    p = np.asarray(positions, dtype=float).reshape(2, 3)
    w = p[0] - p[1]
    distance = float(np.linalg.norm(w))
    if distance <= CONTACT_TOL * mesh.characteristic_length:
        return None
    u = w / distance
    tris = incident_triangles(mesh, p)
    if any(t.size == 0 for t in tris):
        return None
    slack = np.radians(float(slack_deg))
    for sign in (1.0, -1.0):
        normals = np.stack([sign * u, -sign * u])
        ok = True
        for n, tri in zip(normals, tris):
            g = mesh.face_normals[tri]
            near = float((g @ n).max()) >= np.cos(slack) if slack > 0.0 else False
            if not near and np.degrees(cone_angle(n, g)) > INSIDE_DEG:
                ok = False
                break
        if ok:
            return normals
    return None
