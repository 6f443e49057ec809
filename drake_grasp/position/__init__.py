"""Contact-position optimisation (thesis chapter 3, numpy): the residual controllers, one grasp
or a batch (docs/position_optimization.md)."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "optimize": ["optimize_contact_positions"],
        "batch": ["optimize_contact_positions_batch"],
        "solution": ["PositionSolution", "BatchPositionSolution"],
        "controller": ["ContactPositionController", "ControllerStep"],
    },
)
