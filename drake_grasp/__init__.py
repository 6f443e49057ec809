"""drake_grasp: turn a rough robotic grasp into a good one.

The top level holds the public API of the guide's contract (GUIDE section 2): contacts and
grasps, their quality, the force and position optimisers, the shapes, one simulated trial, and
the objects and hands they act on. Everything else is one level down, in the subpackage that
defines it: :mod:`drake_grasp.mechanics`, :mod:`drake_grasp.force`,
:mod:`drake_grasp.geometry`, :mod:`drake_grasp.position`, :mod:`drake_grasp.hands`,
:mod:`drake_grasp.sim`, :mod:`drake_grasp.pipeline`, :mod:`drake_grasp.initial`, and the
typed errors in :mod:`drake_grasp.errors`.

Names are resolved lazily on first access (through their subpackage) so that
``import drake_grasp`` stays cheap and numpy-only users never load pydrake.
"""

from __future__ import annotations

from drake_grasp._lazy import lazy_exports

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "mechanics": [
            "Contact",
            "ContactModel",
            "Grasp",
            "minimum_singular_value",
            "ellipsoid_volume",
            "isotropy_index",
            "centroid_distance",
            "is_force_closure",
            "epsilon_metric",
        ],
        "force": ["optimize_grasp_forces", "GraspForceOptimizer", "ForceSolution"],
        "geometry": ["Box", "ConvexPolyhedron", "Sphere", "Ellipsoid"],
        "position": ["optimize_contact_positions", "PositionSolution"],
        "sim": ["GraspTrial", "TrialResult"],
        "trials": ["run_grasp_trial"],
        "objects": ["GraspObject", "load_object"],
        "hands": ["load_hand"],
    },
)
