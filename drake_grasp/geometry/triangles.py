"""Triangle-soup geometry and topology (numpy): closest points, winding, edge adjacency,
smoothing groups, corner normals and the proxy points of a triangle index."""

from __future__ import annotations

import numpy as np

from drake_grasp.geometry.shapes import row_norm

__all__ = [
    "closest_points_on_triangles",
    "consistent_winding",
    "corner_normals",
    "edge_partners",
    "smoothing_groups",
    "triangle_proxies",
]


def closest_points_on_triangles(p, a, b, c) -> tuple[np.ndarray, np.ndarray]:
    """Closest points of the triangles (a_i, b_i, c_i) to the points p_i, all (m, 3).

    Returns ``(q, w)``: the points (m, 3) and their barycentric coordinates (m, 3),
    ``q = w_0 a + w_1 b + w_2 c`` (Ericson 5.1.5: the Voronoi regions of the vertices, then the
    edges, then the interior)."""
    ab, ac = b - a, c - a
    ap, bp, cp = p - a, p - b, p - c
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        total = 1.0 / (va + vb + vc)
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    # Ericson's order: vertex A, vertex B, edge AB, vertex C, edge AC, edge BC, interior
    conditions = (
        (d1 <= 0.0) & (d2 <= 0.0),
        (d3 >= 0.0) & (d4 <= d3),
        (vc <= 0.0) & (d1 >= 0.0) & (d3 <= 0.0),
        (d6 >= 0.0) & (d5 <= d6),
        (vb <= 0.0) & (d2 >= 0.0) & (d6 <= 0.0),
        (va <= 0.0) & (d4 - d3 >= 0.0) & (d5 - d6 >= 0.0),
    )
    v, w = vb * total, vc * total
    for condition, v_k, w_k in reversed(
        list(
            zip(
                conditions, (0.0, 1.0, t_ab, 0.0, 0.0, 1.0 - t_bc), (0.0, 0.0, 0.0, 1.0, t_ac, t_bc)
            )
        )
    ):  # the earlier region wins
        v = np.where(condition, v_k, v)
        w = np.where(condition, w_k, w)
    q = a + v[:, None] * ab + w[:, None] * ac
    return q, np.stack([1.0 - v - w, v, w], axis=1)


def consistent_winding(faces: np.ndarray) -> np.ndarray:
    """Flip triangles so that every two triangles sharing an edge traverse it in opposite
    directions (a breadth-first walk over the edge adjacency of each connected piece; the
    first triangle of a piece keeps its winding). Non-manifold edges (three or more
    triangles) are not used for the walk."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    k = faces.shape[0]
    directed = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    key = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    manifold = np.flatnonzero(counts[inverse] == 2)
    order = manifold[np.argsort(inverse[manifold], kind="stable")]
    first, second = order[0::2], order[1::2]  # the two half-edges of each manifold edge
    same = directed[first, 0] == directed[second, 0]  # same direction: inconsistent pair
    f1, f2 = first // 3, second // 3
    graph = coo_matrix(
        (np.concatenate([same, same]).astype(float) + 1.0, (np.r_[f1, f2], np.r_[f2, f1])),
        shape=(k, k),
    ).tocsr()
    flip = np.zeros(k, dtype=bool)
    count, label = connected_components(graph, directed=False)
    for piece in range(count):
        root = int(np.flatnonzero(label == piece)[0])
        nodes, parent = breadth_first_order(graph, root, directed=False)
        weight = graph[parent[nodes[1:]], nodes[1:]].A1 if len(nodes) > 1 else np.empty(0)
        for node, up, w in zip(nodes[1:].tolist(), parent[nodes[1:]].tolist(), weight):
            flip[node] = flip[up] ^ (w > 1.5)
    out = faces.copy()
    out[flip] = out[flip][:, ::-1]
    return out


def edge_partners(faces: np.ndarray) -> np.ndarray:
    """The triangle across each edge (k, 3), edge j of a triangle joining its corners j and
    j + 1; a boundary or non-manifold edge gives the triangle itself."""
    f = faces
    edges = np.sort(np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    _, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    first = np.zeros(counts.shape[0] + 1, dtype=np.int64)
    first[1:] = np.cumsum(counts)
    slot = np.empty_like(order)
    slot[order] = np.arange(order.size) - first[inverse[order]]
    partner = np.arange(edges.shape[0])
    pair = np.flatnonzero(counts[inverse] == 2)  # manifold edges; others keep themselves
    partner[pair] = order[first[inverse[pair]] + (1 - slot[pair])]
    return (partner // 3).reshape(-1, 3)


def smoothing_groups(
    partner: np.ndarray, face_normals: np.ndarray, crease_angle_deg: float
) -> np.ndarray:
    """The smoothing group of each triangle (k,): triangles connected across edges (``partner``,
    :func:`edge_partners`) whose faces are within ``crease_angle_deg`` of each other."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    k = len(partner)
    rows = np.repeat(np.arange(k), 3)
    cols = partner.reshape(-1)
    cos = np.einsum("ij,ij->i", face_normals[rows], face_normals[cols])
    smooth = (cols != rows) & (cos >= np.cos(np.deg2rad(crease_angle_deg)) - 1e-12)
    graph = coo_matrix((np.ones(smooth.sum()), (rows[smooth], cols[smooth])), shape=(k, k))
    return connected_components(graph, directed=False)[1]


def corner_normals(
    faces: np.ndarray,
    face_normals: np.ndarray,
    corner_angle: np.ndarray,
    vertex_count: int,
    crease_angle_deg: float,
) -> np.ndarray:
    """Angle-weighted mean face normal at each corner over the faces around its vertex
    within the crease angle of the corner's face (the face itself always included): (k, 3, 3),
    corner j of triangle i in row ``[i, j]``."""
    f = faces
    k = f.shape[0]
    vertex = f.reshape(-1)  # corner c = 3 * face + j
    order = np.argsort(vertex, kind="stable")
    counts = np.bincount(vertex, minlength=vertex_count)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    degree = counts[vertex]  # per corner
    c1 = np.repeat(np.arange(3 * k), degree)
    offset = np.arange(c1.size) - np.repeat(np.cumsum(degree) - degree, degree)
    c2 = order[start[vertex[c1]] + offset]
    n1, n2 = face_normals[c1 // 3], face_normals[c2 // 3]
    smooth = np.einsum("ij,ij->i", n1, n2) >= np.cos(np.deg2rad(crease_angle_deg)) - 1e-12
    smooth |= c1 // 3 == c2 // 3
    weight = corner_angle.reshape(-1)[c2] * smooth
    total = np.zeros((3 * k, 3))
    np.add.at(total, c1, weight[:, None] * n2)
    total /= row_norm(total)[:, None]
    # a corner whose interpolation normal equals its face normal to round-off is set to it
    # exactly, so that flat regions have zero curvature
    same = np.abs(total - face_normals[np.arange(3 * k) // 3]).max(axis=1) < 1e-12
    total[same] = face_normals[np.arange(3 * k) // 3][same]
    return total.reshape(k, 3, 3)


def triangle_proxies(a, b, c, centroid, radius, r0: float) -> tuple[np.ndarray, np.ndarray]:
    """Proxy points of the triangles (a_i, b_i, c_i) for a nearest-neighbour index and the
    triangle each belongs to: every centroid, plus a barycentric grid on the triangles whose
    centroid-to-vertex ``radius`` exceeds ``r0``, so that every point of every triangle lies
    within ``r0`` of one of its own proxies."""
    proxies, owners = [centroid], [np.arange(len(a))]
    large = np.flatnonzero(radius > r0)
    if large.size:
        longest = np.max(np.stack([row_norm(b - a), row_norm(c - b), row_norm(a - c)]), axis=0)[
            large
        ]
        levels = np.ceil(longest / r0).astype(int)
        for level in np.unique(levels):
            rows = large[levels == level]
            i, j = np.meshgrid(np.arange(level + 1), np.arange(level + 1), indexing="ij")
            keep = i + j <= level
            u, w = i[keep] / level, j[keep] / level  # weights of b and c
            grid = (
                (1.0 - u - w)[None, :, None] * a[rows, None]
                + u[None, :, None] * b[rows, None]
                + w[None, :, None] * c[rows, None]
            )
            proxies.append(grid.reshape(-1, 3))
            owners.append(np.repeat(rows, keep.sum()))
    return np.concatenate(proxies), np.concatenate(owners)
