"""Exact two-contact UFE on a mesh's faces, edges and vertices (generalised double normals).

Two contacts are in unit frictionless equilibrium when n1 + n2 = 0 and (p1 - p2) x n1 = 0:
the normals are opposite and both lie on the line through the contacts. On a triangle mesh
whose normals are the faces' own (the normals a simulation sees), n_i must lie in the normal
cone of the feature the contact is on (:mod:`drake_grasp.geometry.normal_cones`): the face
normal inside a face, the wedge of the two face normals on an edge, the conic hull of the star
at a vertex. A pair (p1, p2) with ``n1 = s (p1 - p2) / |p1 - p2|`` in cone(p1) and ``-n1`` in
cone(p2) is a *generalised double normal*; ``s = +1`` is a squeeze (each contact's outward
normal points away from the other), ``s = -1`` an expanding grasp (e.g. inside a cup).

:func:`double_normals_near` enumerates the feature pairs of two neighbourhoods (faces F, edges
E, vertices V of the triangles near each contact) and solves each pair's conditions in closed
form:

* F-F: faces antiparallel within ``2 slack``; n1 the bisector, p1 the centroid of the overlap
  of the two triangles projected along n1 (Sutherland-Hodgman clipping);
* F-E, F-V: n1 the direction of -cone(e or v) nearest the face normal (the edge wedge in closed
  form, a vertex cone by non-negative least squares), within ``slack`` of it; p2 on the edge
  (the middle of the interval whose projection along n1 lands in the triangle) or the vertex;
* E-E: the common perpendicular of the two edge lines, both feet inside their edges;
* E-V: the foot of the vertex on the edge line; V-V: the two vertices;

the last three checked for membership of both cones (or within ``slack`` of a face normal of
the feature). ``slack`` (default 0.25 degree) is the room the strict check allows around a
face normal (0.5 degree); inside edge and vertex cones nothing is relaxed. The solutions
satisfy n1 + n2 = 0 exactly and (p1 - p2) x n1 = 0 to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.geometry.normal_cones import mesh_features
from drake_grasp.geometry.shapes import row_norm
from drake_grasp.position.feature_cones import (
    FeatureSide,
    barycentric,
    cap_test,
    clip_polygon,
    in_vertex_cone,
    in_wedge,
    unit,
    vertex_project,
)

__all__ = ["DoubleNormal", "double_normals_near"]

_PER_KIND = 4  # solutions kept per pair type that is solved pair by pair
_MAX_TRIES = 300  # pairs tried per such type


@dataclass(frozen=True)
class DoubleNormal:
    """Candidate solutions (m of them): positions (m, 2, 3), normal n1 (m, 3) (n2 = -n1),
    kind per candidate ("FF", "FE", ...; the first letter is contact 1's feature), sign s."""

    positions: np.ndarray
    normal: np.ndarray
    kind: np.ndarray
    sign: np.ndarray


def _solutions(rows: list) -> DoubleNormal:
    if not rows:
        return DoubleNormal(np.empty((0, 2, 3)), np.empty((0, 3)), np.empty(0, "<U2"), np.empty(0))
    p = np.array([r[0] for r in rows])
    n = np.array([r[1] for r in rows])
    return DoubleNormal(p, n, np.array([r[2] for r in rows]), np.array([r[3] for r in rows]))


def double_normals_near(
    mesh,
    tris1,
    tris2,
    reference,
    *,
    slack_deg: float = 0.25,
    squeeze_only: bool = False,
) -> DoubleNormal:
    """Generalised double normals (module docstring) with contact 1 on a feature of the
    triangles ``tris1`` and contact 2 on one of ``tris2``: every one of the closed-form pair
    types E-E and F-E, and of the pair types that need a clipping or a cone projection per pair
    (F-F, F-V, E-V, V-V) the first ``_PER_KIND`` found in the order of a cheap estimate of
    their distance to ``reference`` (2, 3) (the caller takes the nearest)."""
    feats = mesh_features(mesh)
    slack = np.radians(float(slack_deg))
    s1 = FeatureSide(mesh, feats, np.asarray(tris1, dtype=np.int64))
    s2 = FeatureSide(mesh, feats, np.asarray(tris2, dtype=np.int64))
    ref = np.asarray(reference, dtype=float)
    rows: list = []
    _face_face(mesh, s1, s2, slack, ref, rows)
    for first, a, b in ((True, s1, s2), (False, s2, s1)):
        r = ref if first else ref[::-1]
        _face_edge(mesh, a, b, slack, first, rows)
        _face_vertex(mesh, feats, a, b, slack, first, r, rows)
        _edge_vertex(mesh, feats, a, b, slack, first, r, rows)
    _edge_edge(s1, s2, slack, rows)
    _vertex_vertex(mesh, feats, s1, s2, slack, ref, rows)
    out = _solutions(rows)
    length = mesh.characteristic_length
    keep = row_norm(out.positions[:, 0] - out.positions[:, 1]) > 1e-9 * length
    if squeeze_only:
        keep &= out.sign > 0
    return DoubleNormal(out.positions[keep], out.normal[keep], out.kind[keep], out.sign[keep])


def _add(rows, p1, p2, n1, kind, first: bool):
    """Append solutions given for (near side, far side); ``first`` False swaps them back."""
    for a, b, n in zip(p1, p2, n1):
        t = float((a - b) @ n)
        sign = 1.0 if t > 0.0 else -1.0
        if first:
            rows.append((np.stack([a, b]), n, kind, sign))
        else:
            rows.append((np.stack([b, a]), -n, kind[::-1], sign))


def _face_face(mesh, s1, s2, slack, ref, rows):
    n1f, n2f = mesh.face_normals[s1.faces], mesh.face_normals[s2.faces]
    i, j = np.nonzero(n1f @ n2f.T <= -np.cos(2.0 * slack))
    if i.size == 0:
        return
    a_idx, b_idx = s1.faces[i], s2.faces[j]
    ca, cb = mesh._centroids[a_idx], mesh._centroids[b_idx]
    # the projections along n can overlap only if the centroids' offset across n is at most
    # the sum of the circumradii
    n = unit(mesh.face_normals[a_idx] - mesh.face_normals[b_idx])
    gap = ca - cb
    across = row_norm(gap - np.einsum("ij,ij->i", gap, n)[:, None] * n)
    reach = _radius(mesh, a_idx) + _radius(mesh, b_idx)
    near = across <= reach
    a_idx, b_idx, n = a_idx[near], b_idx[near], n[near]
    cost = row_norm(ca[near] - ref[0]) + row_norm(cb[near] - ref[1])
    found = 0
    for k in np.argsort(cost, kind="stable")[:_MAX_TRIES]:
        a, b, nk = a_idx[k], b_idx[k], n[k]
        fa, fb = mesh.face_normals[a], mesh.face_normals[b]
        e1 = np.cross(nk, [1.0, 0.0, 0.0] if abs(nk[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nk, e1)
        basis = np.stack([e1, e2], axis=1)
        ta = mesh.vertices[mesh.faces[a]]
        tb = mesh.vertices[mesh.faces[b]]
        poly = clip_polygon(ta @ basis, tb @ basis)
        if len(poly) < 3:
            continue
        ring = np.roll(poly, -1, axis=0)
        area = 0.5 * np.sum(poly[:, 0] * ring[:, 1] - ring[:, 0] * poly[:, 1])
        scale = max(np.ptp(ta @ basis, axis=0).max(), 1e-300)
        if abs(area) <= 1e-9 * scale**2:
            continue
        base = basis @ poly.mean(axis=0)
        h1 = (ta[0] @ fa - base @ fa) / (nk @ fa)
        h2 = (tb[0] @ fb - base @ fb) / (nk @ fb)
        rows.append((np.stack([base + h1 * nk, base + h2 * nk]), nk, "FF", np.sign(h1 - h2)))
        found += 1
        if found >= _PER_KIND:
            return


def _radius(mesh, tri) -> np.ndarray:
    c = mesh._centroids[tri]
    return np.maximum(
        np.maximum(row_norm(mesh._a[tri] - c), row_norm(mesh._b[tri] - c)),
        row_norm(mesh._c[tri] - c),
    )


def _face_edge(mesh, side_f, side_e, slack, first, rows):
    if side_e.edges.size == 0:
        return
    nf = mesh.face_normals[side_f.faces]
    axis = unit(side_e.eb - side_e.ea)
    # -n_f with its component along the edge removed: the wedge's nearest direction
    i, j = np.nonzero(np.abs(nf @ axis.T) <= np.sin(slack))
    if i.size == 0:
        return
    f, e = nf[i], axis[j]
    m = unit(-(f - np.einsum("ij,ij->i", f, e)[:, None] * e))
    ok = in_wedge(m, side_e.g1[j], side_e.g2[j], 0.0)
    i, j, m = i[ok], j[ok], m[ok]
    if i.size == 0:
        return
    n1 = -m
    tri = side_f.faces[i]
    a, b, c = mesh._a[tri], mesh._b[tri], mesh._c[tri]
    fn = mesh.face_normals[tri]
    ends = []
    for lam in (0.0, 1.0):
        p2 = side_e.ea[j] + lam * (side_e.eb[j] - side_e.ea[j])
        t = np.einsum("ij,ij->i", a - p2, fn) / np.einsum("ij,ij->i", n1, fn)
        ends.append(barycentric(p2 + t[:, None] * n1, a, b, c))
    w0, w1 = ends
    lo, hi = np.zeros(len(i)), np.ones(len(i))
    slope = w1 - w0
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = -w0 / slope
    for k in range(3):
        up = slope[:, k] > 0
        lo = np.where(up, np.maximum(lo, bound[:, k]), lo)
        hi = np.where(slope[:, k] < 0, np.minimum(hi, bound[:, k]), hi)
        lo = np.where((slope[:, k] == 0) & (w0[:, k] < 0), 2.0, lo)
    good = hi - lo > 1e-9
    if not good.any():
        return
    lam = 0.5 * (lo + hi)[good]
    jj, n1g, fng, ag = j[good], n1[good], fn[good], a[good]
    p2 = side_e.ea[jj] + lam[:, None] * (side_e.eb[jj] - side_e.ea[jj])
    t = np.einsum("ij,ij->i", ag - p2, fng) / np.einsum("ij,ij->i", n1g, fng)
    p1 = p2 + t[:, None] * n1g
    _add(rows, p1, p2, n1g, "FE", first)


def _face_vertex(mesh, feats, side_f, side_v, slack, first, ref, rows):
    from drake_grasp.geometry.triangles import closest_points_on_triangles

    faces, verts = side_f.faces, side_v.vertices
    fi, vi = np.meshgrid(np.arange(len(faces)), np.arange(len(verts)), indexing="ij")
    fi, vi = fi.reshape(-1), vi.reshape(-1)
    nf = mesh.face_normals[faces[fi]]
    keep = cap_test(feats, verts[vi], -nf, slack)
    fi, vi, nf = fi[keep], vi[keep], nf[keep]
    if fi.size == 0:
        return
    # where the vertex lands on the face's plane along n_f; a normal within ``slack`` of n_f
    # moves that point by at most |t| tan(slack)
    tri = faces[fi]
    pv = mesh.vertices[verts[vi]]
    a, b, c = mesh._a[tri], mesh._b[tri], mesh._c[tri]
    t = np.einsum("ij,ij->i", a - pv, nf)
    landing = pv + t[:, None] * nf
    q, _ = closest_points_on_triangles(landing, a, b, c)
    near = row_norm(q - landing) <= np.abs(t) * np.tan(slack) * 1.01 + 1e-12
    idx = np.flatnonzero(near)
    cost = row_norm(landing[idx] - ref[0]) + row_norm(pv[idx] - ref[1])
    found = 0
    for k in idx[np.argsort(cost, kind="stable")][:_MAX_TRIES]:
        m, angle = vertex_project(mesh, feats, int(verts[vi[k]]), -nf[k])
        if angle > slack:
            continue
        n1 = -m
        t1 = float((a[k] - pv[k]) @ nf[k]) / float(n1 @ nf[k])
        p1 = pv[k] + t1 * n1
        w = barycentric(p1[None], a[k : k + 1], b[k : k + 1], c[k : k + 1])[0]
        if w.min() >= 0.0:
            _add(rows, [p1], [pv[k]], [n1], "FV", first)
            found += 1
            if found >= _PER_KIND:
                return


def _edge_vertex(mesh, feats, side_e, side_v, slack, first, ref, rows):
    if side_e.edges.size == 0:
        return
    verts = side_v.vertices
    pv = mesh.vertices[verts]
    d = side_e.eb - side_e.ea
    lam = np.einsum("vk,ek->ve", pv, d) - np.einsum("ek,ek->e", side_e.ea, d)[None]
    lam /= np.einsum("ek,ek->e", d, d)[None]
    vi, ei = np.nonzero((lam >= 0.0) & (lam <= 1.0))
    if vi.size == 0:
        return
    foot = side_e.ea[ei] + lam[vi, ei][:, None] * d[ei]
    u = foot - pv[vi]
    far = row_norm(u) > 1e-9 * mesh.characteristic_length
    vi, ei, foot, u = vi[far], ei[far], foot[far], unit(u[far])
    for sign in (1.0, -1.0):
        n1 = sign * u
        ok = in_wedge(n1, side_e.g1[ei], side_e.g2[ei], slack)
        ok &= cap_test(feats, verts[vi], -n1, slack)
        idx = np.flatnonzero(ok)
        cost = row_norm(foot[idx] - ref[0]) + row_norm(pv[vi[idx]] - ref[1])
        found = 0
        for k in idx[np.argsort(cost, kind="stable")][:_MAX_TRIES]:
            if in_vertex_cone(mesh, feats, int(verts[vi[k]]), -n1[k], slack):
                _add(rows, [foot[k]], [pv[vi[k]]], [n1[k]], "EV", first)
                found += 1
                if found >= _PER_KIND:
                    break


def _edge_edge(s1, s2, slack, rows):
    if s1.edges.size == 0 or s2.edges.size == 0:
        return
    d1 = (s1.eb - s1.ea)[:, None, :]
    d2 = (s2.eb - s2.ea)[None, :, :]
    r = s1.ea[:, None, :] - s2.ea[None, :, :]
    a = np.einsum("ijk,ijk->ij", d1, d1 + 0 * d2)
    e = np.einsum("ijk,ijk->ij", d2 + 0 * d1, d2)
    b = np.einsum("ijk,ijk->ij", d1, d2)
    c = np.einsum("ijk,ijk->ij", d1, r)
    f = np.einsum("ijk,ijk->ij", d2, r)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        lam1 = (b * f - c * e) / den
        lam2 = (a * f - b * c) / den
    ok = (den > 1e-12 * a * e) & (lam1 >= 0) & (lam1 <= 1) & (lam2 >= 0) & (lam2 <= 1)
    i, j = np.nonzero(ok)
    if i.size == 0:
        return
    p1 = s1.ea[i] + lam1[i, j][:, None] * (s1.eb - s1.ea)[i]
    p2 = s2.ea[j] + lam2[i, j][:, None] * (s2.eb - s2.ea)[j]
    w = p1 - p2
    far = row_norm(w) > 0.0
    i, j, p1, p2, u = i[far], j[far], p1[far], p2[far], unit(w[far])
    for sign in (1.0, -1.0):
        n1 = sign * u
        good = in_wedge(n1, s1.g1[i], s1.g2[i], slack) & in_wedge(-n1, s2.g1[j], s2.g2[j], slack)
        _add(rows, p1[good], p2[good], n1[good], "EE", True)


def _vertex_vertex(mesh, feats, s1, s2, slack, ref, rows):
    v1, v2 = s1.vertices, s2.vertices
    i, j = np.meshgrid(np.arange(len(v1)), np.arange(len(v2)), indexing="ij")
    i, j = i.reshape(-1), j.reshape(-1)
    w = mesh.vertices[v1[i]] - mesh.vertices[v2[j]]
    far = row_norm(w) > 1e-9 * mesh.characteristic_length
    i, j, u = i[far], j[far], unit(w[far])
    for sign in (1.0, -1.0):
        n1 = sign * u
        ok = cap_test(feats, v1[i], n1, slack) & cap_test(feats, v2[j], -n1, slack)
        idx = np.flatnonzero(ok)
        cost = row_norm(mesh.vertices[v1[i[idx]]] - ref[0]) + row_norm(
            mesh.vertices[v2[j[idx]]] - ref[1]
        )
        found = 0
        for k in idx[np.argsort(cost, kind="stable")][:_MAX_TRIES]:
            a, b = int(v1[i[k]]), int(v2[j[k]])
            if in_vertex_cone(mesh, feats, a, n1[k], slack) and in_vertex_cone(
                mesh, feats, b, -n1[k], slack
            ):
                _add(rows, [mesh.vertices[a]], [mesh.vertices[b]], [n1[k]], "VV", True)
                found += 1
                if found >= _PER_KIND:
                    break
