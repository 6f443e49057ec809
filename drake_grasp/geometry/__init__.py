"""Object shapes in their frame O (numpy and scipy): the Shape interface, polyhedra, quadrics
and triangle meshes (docs/shapes.md)."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "shapes": ["Shape"],
        "box": ["Box"],
        "polyhedron": ["ConvexPolyhedron"],
        "ellipsoid": ["Ellipsoid", "Sphere"],
        "mesh": ["MeshShape"],
    },
)
