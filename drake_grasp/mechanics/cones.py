"""Friction cones: exact (2.3, 2.4) and inscribed linearised pyramids (2.5-2.9, 4.10).

Components are normal first (see :mod:`drake_grasp.mechanics.contact`), so the thesis' edge vector
``f_j = [mu cos(2 pi (j-1)/s), mu sin(2 pi (j-1)/s), 1]`` (normal along z) becomes
``[1, mu cos(2 pi (j-1)/s), mu sin(2 pi (j-1)/s)]`` here. Each edge lies on the exact cone's
surface, so the pyramid is INSCRIBED: every pyramid force is admissible for the exact cone,
and a pyramid optimum can only be worse (>=) than the exact one. Doubling s keeps all old
edges, so the optimum is non-increasing along s = 4, 8, 16, ... (Table 4.1's shape).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from drake_grasp._validation import as_finite_array, as_nonnegative_float
from drake_grasp.errors import GraspInputError


def check_edges(edges) -> int:
    """Validate a pyramid edge count s (an integer >= 3)."""
    if isinstance(edges, bool) or not isinstance(edges, int | np.integer) or edges < 3:
        raise GraspInputError(f"edges must be an integer >= 3, got {edges!r}")
    return int(edges)


def pyramid_edges(friction: float, edges: int) -> np.ndarray:
    """F_c in R^{3 x s} (2.8): the s edge vectors of the inscribed pyramid, normal first."""
    mu = as_nonnegative_float(friction, "friction")
    s = check_edges(edges)
    angles = 2.0 * np.pi * np.arange(s) / s
    return np.vstack([np.ones(s), mu * np.cos(angles), mu * np.sin(angles)])


def pyramid_matrix(friction: float, edges: int, num_contacts: int) -> np.ndarray:
    """F = blockdiag(F_c, ..., F_c) in R^{3 n_c x s n_c} (4.10, 4.11)."""
    block = pyramid_edges(friction, edges)
    if (
        isinstance(num_contacts, bool)
        or not isinstance(num_contacts, int | np.integer)
        or num_contacts < 0
    ):
        raise GraspInputError(f"num_contacts must be an integer >= 0, got {num_contacts!r}")
    if num_contacts == 0:  # block_diag() of nothing would be (1, 0)
        return np.zeros((0, 0))
    return scipy.linalg.block_diag(*([block] * int(num_contacts)))


def _components(components) -> np.ndarray:
    f = as_finite_array(components, "components", (None,))
    if f.size not in (1, 3, 4):
        raise GraspInputError(
            f"components must have 1, 3 or 4 entries (frictionless, point, soft finger), "
            f"got {f.size}: {components!r}"
        )
    return f


def cone_violation(components, friction: float, torsional_friction: float = 0.0) -> float:
    """How far one contact's components lie outside its exact friction cone (0 if inside).

    The largest of ``-f_n``, ``||f_t|| - mu f_n`` and (soft finger) ``|tau_n| - gamma f_n``.
    """
    f = _components(components)
    friction = as_nonnegative_float(friction, "friction")
    torsional_friction = as_nonnegative_float(torsional_friction, "torsional_friction")
    f = f.tolist()  # Python floats: an overflow gives inf (checked), not a warning
    violation = -f[0]
    if len(f) >= 3:
        violation = max(violation, math.hypot(f[1], f[2]) - friction * f[0])
    if len(f) >= 4:
        violation = max(violation, abs(f[3]) - torsional_friction * f[0])
    return _finite_violation(violation, components)


def _finite_violation(violation: float, components) -> float:
    if not np.isfinite(violation):
        raise GraspInputError(f"the cone violation of components {components!r} overflows float64")
    return max(0.0, float(violation))


def pyramid_violation(components, friction: float, edges: int, torsional_friction=0.0) -> float:
    """How far one contact's components lie outside the inscribed pyramid (0 if inside).

    The pyramid {f : f_n >= 0, <f_t, m_j> <= mu cos(pi/s) f_n} with m_j the facet
    normals at angles 2 pi (j - 1/2)/s.
    """
    f = _components(components)
    friction = as_nonnegative_float(friction, "friction")
    torsional_friction = as_nonnegative_float(torsional_friction, "torsional_friction")
    s = check_edges(edges)
    violation = -f[0]
    if f.size >= 3:
        mid = 2.0 * np.pi * (np.arange(s) + 0.5) / s
        support = np.cos(mid) * f[1] + np.sin(mid) * f[2]
        violation = max(violation, float(np.max(support) - friction * np.cos(np.pi / s) * f[0]))
    if f.size >= 4:
        violation = max(violation, float(abs(f[3]) - torsional_friction * f[0]))
    return _finite_violation(violation, components)
