"""Grasp quality metrics and force closure (thesis 2.3.2, 2.4), numpy/scipy only.

All functions take a :class:`~drake_grasp.mechanics.grasp.Grasp`. The grasp matrix ``G`` (2.22)
maps the
stacked contact-frame components ``f_c`` to the wrench ``[force; torque]`` on the object at the
centre of mass, in O; forces are in N, torques in N m, so the torque rows of ``G`` carry a length
[m] and the singular values mix units (see ``docs/quality_metrics.md``).

Metrics from the singular values ``sigma_1 >= ... >= sigma_6`` of ``G`` (2.32-2.34):

* ``Q_MSV = sigma_6`` (2.32), ``Q_VEW = sigma_1 ... sigma_6 = sqrt(det(G G^T))`` (2.33),
  ``Q_GII = sigma_6 / sigma_1`` (2.34). When ``G`` has fewer than 6 columns the missing singular
  values are 0.
* All three are unchanged by the choice of tangent t1 at any contact (that right-multiplies
  ``G`` by an orthogonal block-diagonal matrix) and by rotations of the object frame O (left
  multiplication by ``blockdiag(R, R)``). Moving the reference point by ``d`` left-multiplies
  ``G`` by ``T = [[I, 0], [-hat(d), I]]``: ``det T = 1``, so ``Q_VEW`` is unchanged (it is
  ``sqrt(det(G G^T))``) while ``Q_MSV`` and ``Q_GII`` change. The thesis says Q_MSV "is not
  invariant to changes in its reference frame": true for the reference POINT, not for the
  orientation of O. Changing the length unit scales the torque rows, so ``Q_VEW`` scales as
  ``length^3`` and none of the three is unit-free.

Force closure (2.27, 2.28) lives in :mod:`drake_grasp.mechanics.force_closure` and is
re-exported here (``is_force_closure``, ``force_closure_margin``, ``ForceClosureMargin``,
``two_finger_force_closure_geometric``).
The Ferrari-Canny epsilon metric uses the inscribed pyramid and ``scipy.spatial.ConvexHull``.
"""

from __future__ import annotations

import numpy as np
import scipy.spatial

from drake_grasp._validation import as_positive_float
from drake_grasp.mechanics.cones import check_edges, pyramid_edges
from drake_grasp.mechanics.contact import ContactModel
from drake_grasp.mechanics.force_closure import (
    MIN_CONDITIONING,
    ForceClosureMargin,
    _check_grasp,
    characteristic_length,
    force_closure_margin,
    is_force_closure,
    two_finger_force_closure_geometric,
)
from drake_grasp.mechanics.grasp import Grasp

__all__ = [
    "MIN_CONDITIONING",
    "ForceClosureMargin",
    "centroid_distance",
    "ellipsoid_volume",
    "epsilon_metric",
    "force_closure_margin",
    "is_force_closure",
    "isotropy_index",
    "minimum_singular_value",
    "primitive_wrenches",
    "singular_values",
    "two_finger_force_closure_geometric",
]


# ---------------------------------------------------------------------------------------------
# Singular-value metrics (2.32-2.34) and the centroid distance
# ---------------------------------------------------------------------------------------------


def singular_values(grasp: Grasp) -> np.ndarray:
    """The 6 singular values ``sigma_1 >= ... >= sigma_6`` of ``G`` (2.22), padded with zeros
    when ``G`` has fewer than 6 columns (l < 6 components).

    Values below numpy's rank tolerance ``sigma_1 max(6, l) eps`` are set to exactly 0, so that
    the metrics are 0 exactly when ``np.linalg.matrix_rank(G) < 6``.
    """
    G = _check_grasp(grasp).grasp_matrix()
    sigma = np.linalg.svd(G, compute_uv=False)
    sigma[sigma <= sigma[0] * max(G.shape) * np.finfo(float).eps] = 0.0
    return np.concatenate([sigma, np.zeros(6 - sigma.size)])


def minimum_singular_value(grasp: Grasp) -> float:
    """Q_MSV = sigma_min(G) (2.32): how far the grasp is from a singular configuration.

    Units mix N and N m (the torque rows of G carry the lever arms in m). Invariant to the
    tangent frames and to rotations of O, NOT to moving the reference point (centre of mass).
    """
    return float(singular_values(grasp)[-1])


def ellipsoid_volume(grasp: Grasp) -> float:
    """Q_VEW = sigma_1 sigma_2 ... sigma_6 = sqrt(det(G G^T)) (2.33); 0 when rank G < 6.

    Proportional to the volume of the wrench ellipsoid {G f : ||f|| <= 1}. Invariant to the
    tangent frames, to rotations of O AND to moving the reference point (the shift matrix
    ``[[I, 0], [-hat(d), I]]`` has determinant 1); it scales as length^3 with the length unit.
    """
    return float(np.prod(singular_values(grasp)))


def isotropy_index(grasp: Grasp) -> float:
    """Q_GII = sigma_min(G) / sigma_max(G) (2.34), in [0, 1]; 1 for an isotropic grasp.

    Dimensionless only in form: sigma_min and sigma_max may belong to the torque and force
    directions respectively, so it depends on the length unit and on the reference point.
    """
    sigma = singular_values(grasp)
    return float(sigma[-1] / sigma[0]) if sigma[0] > 0.0 else 0.0


def centroid_distance(grasp: Grasp) -> float:
    """||c - p_com|| [m], c = (1/n_c) sum_i p_OC_i the mean of the contact points (2.4.1).

    The thesis says "centroid of the contact polygon"; for two contacts (the midpoint) and three
    (the triangle) the vertex mean IS that centroid; for more contacts, which need not be
    coplanar, we keep the vertex mean.
    """
    grasp = _check_grasp(grasp)
    centroid = grasp.positions.mean(axis=0)
    return float(np.linalg.norm(centroid - grasp.center_of_mass))


# ---------------------------------------------------------------------------------------------
# Ferrari-Canny epsilon (L1)
# ---------------------------------------------------------------------------------------------


def _torque_scale(grasp: Grasp, torque_scale) -> float:
    if torque_scale is not None:
        return as_positive_float(torque_scale, "torque_scale")
    return characteristic_length(grasp)


def primitive_wrenches(grasp: Grasp, edges: int = 8, torque_scale: float | None = None):
    """The primitive contact wrenches of the L1 Ferrari-Canny metric, one per row (k x 6).

    Per contact, with unit normal force, in O about the centre of mass, torques divided by the
    torque scale rho (see :func:`epsilon_metric`):

    * frictionless: the pure normal force ``[1]``;
    * point with friction: the s pyramid edges ``[1, mu cos(2 pi j/s), mu sin(2 pi j/s)]``
      (2.5, 2.8), inscribed in the exact cone;
    * soft finger: the 2 s vertices ``[1, mu cos, mu sin, +-gamma]`` of the product of the
      pyramid section and the torsion interval |tau_n| <= gamma f_n (2.4): the convex hull of
      these is exactly the linearised soft-finger cone at f_n = 1.

    Duplicate rows (mu = 0 or gamma = 0) are removed.
    """
    grasp = _check_grasp(grasp)
    s = check_edges(edges)
    rho = _torque_scale(grasp, torque_scale)
    section = pyramid_edges(grasp.friction, s)  # 3 x s, normal first
    rows = []
    for contact in grasp.contacts:
        if contact.model is ContactModel.FRICTIONLESS:
            components = np.array([[1.0]])
        elif contact.model is ContactModel.POINT_WITH_FRICTION:
            components = section.T
        else:
            gamma = grasp.torsional_friction
            components = np.vstack(
                [np.column_stack([section.T, np.full(s, sign * gamma)]) for sign in (1.0, -1.0)]
            )
        full = np.zeros((len(components), 6))
        full[:, : components.shape[1]] = components
        forces = full[:, :3] @ contact.rotation.T  # (2.17)
        torques = np.cross(contact.position - grasp.center_of_mass, forces)  # (2.18)
        torques += full[:, 3:] @ contact.rotation.T
        rows.append(np.hstack([forces, torques / rho]))
    wrenches = np.vstack(rows)
    return np.unique(np.round(wrenches, 14), axis=0)


def _convex_hull(points: np.ndarray):
    """Qhull's hull of ``points``, or None when the points span less than their dimension.

    Qhull's default (merged facets) can fail with a precision/topology error on many nearly
    coplanar primitive wrenches of a full-dimensional hull (seen with 16 and 32 pyramid edges);
    the retry joggles the input ("QJ", perturbations of about 1e-11 relative), which always
    gives simplicial facets. A lower-dimensional point set (checked by its rank first) has no
    interior and gives None without joggling.
    """
    centred = points - points.mean(axis=0)
    scale = float(np.abs(centred).max(initial=0.0))
    if scale == 0.0 or np.linalg.matrix_rank(centred, tol=1e-9 * scale) < points.shape[1]:
        return None  # flat: no interior at all (joggling would invent one)
    for options in (None, "QJ"):
        try:
            return scipy.spatial.ConvexHull(points, qhull_options=options)
        except scipy.spatial.QhullError:
            continue
    return None


def epsilon_metric(grasp: Grasp, edges: int = 8, torque_scale: float | None = None) -> float:
    """Ferrari-Canny L1 epsilon: radius of the largest origin-centred ball inside W.

    W = conv{w_ij} is the convex hull (``scipy.spatial.ConvexHull``) of the primitive wrenches of
    :func:`primitive_wrenches`: the wrenches the contacts can apply with total normal force 1
    (sum_i f_n,i = 1, Ferrari & Canny's L1 bound) through the inscribed pyramids. With Qhull's
    facets a_k . w + b_k <= 0 (||a_k|| = 1), epsilon = min_k (-b_k) when the origin is strictly
    inside W, and 0 otherwise, also when Qhull fails (QhullError, also after joggling: a flat
    or lower-dimensional hull, i.e. rank G < 6, or too few points).

    Units: forces in N, torques divided by ``torque_scale`` rho [m] so both are in N and a
    Euclidean ball makes sense. Default rho = max_i ||p_OC_i - p_com||, the largest contact
    distance from the centre of mass: a force of 1 N at that distance then gives a scaled
    moment of at most 1 (this also makes epsilon invariant to the length unit).

    epsilon > 0 implies force closure (the pyramid is inscribed in the exact cone); with the
    margin tolerance of :func:`is_force_closure`, epsilon > 1e-6 implies that it returns True
    (fuzzed over 1,200 grasps from 1e-9 m to 1e3 m, ``benchmarks/studies/fuzz_counts.py``); it is
    non-decreasing in mu and in the number of edges along s = 4, 8, 16, ... It does depend on
    the tangent frames (the pyramid is not rotation invariant about the normal) except for
    frictionless contacts and rotations of a tangent by multiples of 2 pi / s; it is invariant
    to rotations of O.
    """
    wrenches = primitive_wrenches(grasp, edges, torque_scale)
    if len(wrenches) < 7:
        return 0.0
    hull = _convex_hull(wrenches)
    if hull is None:
        return 0.0
    distance = float(np.min(-hull.equations[:, -1]))
    # The origin on (or within rounding of) the boundary is not strictly inside W.
    return distance if distance > 1e-9 * float(np.abs(wrenches).max()) else 0.0
