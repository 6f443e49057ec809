"""Seeded families of triangle meshes that no one tuned on (issue 19 item 3).

``family_meshes(family, count, seed)`` returns ``count`` meshes ``(name, vertices, faces)`` of
one family, drawn from ``numpy.random.default_rng([seed, family index])``, so a family is the
same on every machine for a given seed and the families do not share draws:

* ``"low_poly_convex"``: icospheres of subdivision 0-2 (20, 80, 320 triangles) stretched by
  random axis scales, and convex hulls of 12-240 random points near an ellipsoid (20-500 triangles);
* ``"organic"``: superquadrics (exponents 0.4-1.6, random axes) and noisy blobs (a sphere
  displaced by a random sum of low-frequency waves), built directly at the target resolution
  on an icosphere of subdivision 3 (1,280 triangles);
* ``"cavity"``: dishes, bowls and cups, surfaces of revolution of a closed wall profile (outer
  wall, rim, inner wall, inner bottom) with 16-48 sections; the centre of mass of a bowl or a
  dish lies in its cavity;
* ``"blocks"``: L- and T-shaped prisms with random arm lengths and widths.

Sizes are 2-8 cm (bounding radius), like objects a gripper picks up. Run as a script to print
each mesh's triangle count and watertightness: ``python benchmarks/mesh_families.py``.
"""

from __future__ import annotations

import numpy as np
import trimesh

FAMILIES = ("low_poly_convex", "organic", "cavity", "blocks")


def _rng(family: str, seed: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), FAMILIES.index(family)])


def _low_poly_convex(rng, k: int):
    if k % 3 == 0:
        sphere = trimesh.creation.icosphere(subdivisions=int(rng.integers(0, 3)), radius=1.0)
        v = sphere.vertices * rng.uniform(0.02, 0.05, size=3)
        return "icosphere", v, sphere.faces
    for _ in range(100):
        d = rng.normal(size=(int(rng.integers(12, 240)), 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        points = d * rng.uniform(0.9, 1.1, (len(d), 1)) * rng.uniform(0.015, 0.04, 3)
        hull = trimesh.convex.convex_hull(points)
        if 20 <= len(hull.faces) <= 500:
            return "polytope", hull.vertices, hull.faces
    raise RuntimeError("no hull with 20-500 triangles")


def _organic(rng, k: int):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    d = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    axes = rng.uniform(0.02, 0.05, size=3)
    if k % 2 == 0:
        e = rng.uniform(0.4, 1.6)
        # superquadric |x|^(2/e) + |y|^(2/e) + |z|^(2/e) = 1 along each direction d
        r = np.sum(np.abs(d) ** (2.0 / e), axis=1) ** (-e / 2.0)
        return "superquadric", d * r[:, None] * axes, sphere.faces
    r = np.ones(len(d))
    for _ in range(int(rng.integers(3, 7))):
        w = rng.normal(size=3)
        w *= rng.uniform(1.0, 4.0) / np.linalg.norm(w)
        r += rng.uniform(0.03, 0.12) * np.sin(d @ w + rng.uniform(0, 2 * np.pi))
    return "blob", d * r[:, None] * axes, sphere.faces


def _cavity(rng, k: int):
    kind = ("dish", "bowl", "cup")[k % 3]
    radius = rng.uniform(0.03, 0.07)
    wall = rng.uniform(0.002, 0.005)
    if kind == "dish":
        height = radius * rng.uniform(0.15, 0.3)
    elif kind == "bowl":
        height = radius * rng.uniform(0.5, 0.9)
    else:
        height = radius * rng.uniform(1.2, 2.0)
    base = radius * rng.uniform(0.4, 0.9)
    # outer wall from the base rim to the top rim, bulging for a bowl
    steps = int(rng.integers(3, 7))
    s = np.linspace(0.0, 1.0, steps + 1)[1:]
    bulge = {"dish": 0.0, "bowl": 0.5, "cup": 0.05}[kind]
    r_out = base + (radius - base) * (s + bulge * np.sin(np.pi * s) * (1 - s))
    z_out = height * s
    outer = np.column_stack([r_out, z_out])
    normal = np.gradient(outer, axis=0)[:, ::-1] * [1.0, -1.0]
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    inner = (outer - wall * normal)[::-1]
    inner = inner[inner[:, 1] > 2.0 * wall]
    profile = np.vstack([[0.0, 0.0], [base, 0.0], outer, inner, [base - wall, wall], [0.0, wall]])
    mesh = trimesh.creation.revolve(profile, sections=int(rng.integers(16, 49)))
    return kind, mesh.vertices, mesh.faces


def _blocks(rng, k: int):
    width = rng.uniform(0.02, 0.06)
    arm = rng.uniform(0.004, 0.45 * width)
    depth = rng.uniform(0.01, 0.05)
    if k % 2 == 0:
        height = rng.uniform(0.02, 0.06)
        outline = np.array(
            [[0, 0], [width, 0], [width, arm], [arm, arm], [arm, height], [0, height]]
        )
        triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]])
        kind = "L-block"
    else:
        height = rng.uniform(0.02, 0.06)
        s0 = rng.uniform(0.1, 0.4) * width
        s1 = s0 + rng.uniform(0.15, 0.5) * width
        h1 = height - arm
        outline = np.array(
            [
                [s0, 0],
                [s1, 0],
                [s1, h1],
                [width, h1],
                [width, height],
                [0, height],
                [0, h1],
                [s0, h1],
            ]
        )
        triangles = np.array([[0, 1, 2], [0, 2, 7], [5, 6, 7], [5, 7, 2], [5, 2, 3], [5, 3, 4]])
        kind = "T-block"
    prism = trimesh.creation.extrude_triangulation(outline, triangles, depth)
    return kind, prism.vertices, prism.faces


_BUILDERS = {
    "low_poly_convex": _low_poly_convex,
    "organic": _organic,
    "cavity": _cavity,
    "blocks": _blocks,
}


def family_meshes(family: str, count: int = 20, seed: int = 0) -> list[tuple]:
    """``count`` meshes ``(name, vertices, faces)`` of ``family`` (module docstring)."""
    rng = _rng(family, seed)
    out = []
    for k in range(count):
        kind, v, f = _BUILDERS[family](rng, k)
        v = np.asarray(v, dtype=float)
        v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
        out.append((f"{family}/{k:02d}-{kind}", v, np.asarray(f, dtype=np.int64)))
    return out


def main() -> int:
    for family in FAMILIES:
        for name, v, f in family_meshes(family):
            mesh = trimesh.Trimesh(v, f, process=True)
            print(f"{name}: {len(f)} triangles, watertight {mesh.is_watertight}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
