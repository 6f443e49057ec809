"""One force optimiser per program structure and process, built once and re-solved.

Building a :class:`~drake_grasp.force.optimizer.GraspForceOptimizer` costs more than a solve;
a batch re-solves the same structure (number of contacts, contact model, cone, objective) for
every grasp, so each process keeps one per structure.
"""

from __future__ import annotations

from functools import lru_cache

from drake_grasp.mechanics.contact import ContactModel


@lru_cache(maxsize=64)
def shared_optimizer(
    num_contacts: int,
    model: ContactModel = ContactModel.SOFT_FINGER,
    cone: str = "lorentz",
    edges: int = 32,
    objective: str = "seed",
):
    """The process's GraspForceOptimizer for this structure (built on first use)."""
    from drake_grasp.force.optimizer import GraspForceOptimizer

    return GraspForceOptimizer(
        num_contacts, model=model, cone=cone, edges=edges, objective=objective
    )
