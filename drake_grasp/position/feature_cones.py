"""The cones of a mesh's features as the double-normal search uses them: membership of an edge's
wedge and a vertex's cone, the nearest cone direction, the cap test, the faces, edges and
vertices near a contact, and the planar helpers of the face-face solution (barycentric
coordinates, Sutherland-Hodgman clipping). :mod:`drake_grasp.position.double_normals`."""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from drake_grasp.geometry.normal_cones import INSIDE_DEG
from drake_grasp.geometry.shapes import row_norm

INSIDE = np.radians(INSIDE_DEG)  # a direction this close to a cone lies in it [rad]
WEDGE_TOL = 1e-12  # round-off room of the wedge coefficients


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(row_norm(v), 1e-300)[..., None]


def barycentric(p, a, b, c) -> np.ndarray:
    """Barycentric coordinates (m, 3) of points p in the planes of triangles (a, b, c)."""
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - v - w, v, w], axis=1)


class FeatureSide:
    """The faces, edges and vertices near one contact."""

    def __init__(self, mesh, feats, tris: np.ndarray):
        self.faces = tris
        self.edges = np.unique(feats.triangle_edges[tris].reshape(-1))
        self.vertices = np.unique(mesh.faces[tris].reshape(-1))
        ef = feats.edge_faces[self.edges]
        interior = (ef[:, 1] >= 0) & (ef[:, 0] >= 0)
        self.edges = self.edges[interior]
        ef = ef[interior]
        g1, g2 = mesh.face_normals[ef[:, 0]], mesh.face_normals[ef[:, 1]]
        sharp = row_norm(np.cross(g1, g2)) > 1e-9  # a flat edge's cone is its faces' normal
        self.edges, self.g1, self.g2 = self.edges[sharp], g1[sharp], g2[sharp]
        ends = feats.edges[self.edges]
        self.ea, self.eb = mesh.vertices[ends[:, 0]], mesh.vertices[ends[:, 1]]


def in_wedge(d, g1, g2, slack) -> np.ndarray:
    """d (m, 3) in the edge cone spanned by g1, g2 (m, 3), or within ``slack`` of one."""
    a11 = np.einsum("ij,ij->i", g1, g1)
    a12 = np.einsum("ij,ij->i", g1, g2)
    a22 = np.einsum("ij,ij->i", g2, g2)
    b1 = np.einsum("ij,ij->i", g1, d)
    b2 = np.einsum("ij,ij->i", g2, d)
    den = a11 * a22 - a12 * a12
    alpha = (a22 * b1 - a12 * b2) / den
    beta = (a11 * b2 - a12 * b1) / den
    rest = d - alpha[:, None] * g1 - beta[:, None] * g2
    inside = (alpha >= -WEDGE_TOL) & (beta >= -WEDGE_TOL) & (row_norm(rest) <= INSIDE)
    near = np.maximum(b1, b2) >= np.cos(slack)
    return inside | near


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """The angle [rad] between two unit 3-vectors (atan2: exact near 0)."""
    c0 = a[1] * b[2] - a[2] * b[1]
    c1 = a[2] * b[0] - a[0] * b[2]
    c2 = a[0] * b[1] - a[1] * b[0]
    return float(np.arctan2(np.sqrt(c0 * c0 + c1 * c1 + c2 * c2), float(a @ b)))


def vertex_project(mesh, feats, v: int, d: np.ndarray) -> tuple[np.ndarray, float]:
    """The unit direction of cone(v) nearest d and its angle to d [rad]."""
    g = feats.vertex_generators(mesh, v)
    weights, _ = nnls(g.T, d)
    proj = g.T @ weights
    norm = float(np.linalg.norm(proj))
    if norm <= 1e-15:
        return d, np.pi
    proj = proj / norm
    return proj, angle_between(d, proj)


def in_vertex_cone(mesh, feats, v: int, d: np.ndarray, slack: float) -> bool:
    g = feats.vertex_generators(mesh, v)
    if float((g @ d).max()) >= np.cos(slack):
        return True
    return vertex_project(mesh, feats, v, d)[1] <= INSIDE


def cap_test(feats, vertices, d, slack) -> np.ndarray:
    """(m,) d could lie in the vertices' cones (the cap test, a necessary condition)."""
    cos = np.einsum("ij,ij->i", feats.vertex_axis[vertices], d)
    return np.arccos(np.clip(cos, -1.0, 1.0)) <= feats.vertex_radius[vertices] + slack + 1e-9


def clip_polygon(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the convex polygon ``subject`` (k, 2) clipped by the triangle
    ``clip`` (3, 2) (either winding)."""
    e1, e2 = clip[1] - clip[0], clip[2] - clip[0]
    orient = 1.0 if e1[0] * e2[1] - e1[1] * e2[0] > 0.0 else -1.0
    out = subject
    for i in range(3):
        a, b = clip[i], clip[(i + 1) % 3]
        if len(out) == 0:
            break
        ab, rel = b - a, out - a
        side = orient * (ab[0] * rel[:, 1] - ab[1] * rel[:, 0])
        kept = []
        for j in range(len(out)):
            cur, nxt = out[j], out[(j + 1) % len(out)]
            sc, sn = side[j], side[(j + 1) % len(out)]
            if sc >= 0.0:
                kept.append(cur)
            if (sc >= 0.0) != (sn >= 0.0):
                kept.append(cur + (nxt - cur) * (sc / (sc - sn)))
        out = np.array(kept).reshape(-1, 2)
    return out
