"""Grasp mechanics (numpy and scipy only): contacts and their models, the grasp matrix, friction
cones, quality metrics and force closure, and the frictionless residuals of the position
controllers (docs/quality_metrics.md, docs/shapes.md)."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "contact": ["Contact", "ContactModel", "selection_matrix"],
        "grasp": ["Grasp"],
        "cones": ["cone_violation", "pyramid_edges", "pyramid_matrix", "pyramid_violation"],
        "quality": [
            "minimum_singular_value",
            "ellipsoid_volume",
            "isotropy_index",
            "centroid_distance",
            "is_force_closure",
            "epsilon_metric",
            "singular_values",
            "force_closure_margin",
            "ForceClosureMargin",
            "two_finger_force_closure_geometric",
            "primitive_wrenches",
        ],
        "residuals": [
            "force_residual",
            "force_residual_vector",
            "moment_residual",
            "moment_residual_vector",
            "force_residual_jacobian",
            "moment_residual_jacobian",
        ],
    },
)
