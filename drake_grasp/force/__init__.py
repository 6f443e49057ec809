"""Contact-force optimisation (thesis chapter 4) in Drake's MathematicalProgram
(``pydrake.solvers`` only): the soft-finger program and its reusable optimiser, and the
per-point models of the simulated pads (docs/force_optimization.md)."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "optimizer": ["optimize_grasp_forces", "GraspForceOptimizer", "ForceSolution"],
        "point_models": ["optimize_point_forces", "optimize_pad_forces", "point_contact_grasp"],
    },
)
