"""Per-point and per-pad force models of a measured grasp (an extension of thesis ch. 4).

The thesis summarises each finger as ONE soft-finger contact. A simulated pad of 2 x 2 small
spheres touches with up to four points, and what it can hold depends on how its points share
the load. Two models on the measured points (docs/pipeline.md says when each is used):

* :func:`optimize_point_forces`: one point contact with friction per point, free load
  distribution (a LOWER BOUND on the squeeze that holds);
* :func:`optimize_pad_forces`: the same with each pad's measured force shares fixed (what a
  compliant pad can deliver), a linear program.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from drake_grasp._validation import as_finite_array, as_wrench
from drake_grasp.errors import GraspInputError, InfeasibleGraspError
from drake_grasp.force.reuse import shared_optimizer
from drake_grasp.mechanics.cones import check_edges, pyramid_edges
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp

#: Points carrying at most this normal force [N] at the measured closing are not contacts.
POINT_FORCE_THRESHOLD = 1e-6


def point_contact_grasp(
    points, friction: float, min_force: float = POINT_FORCE_THRESHOLD
) -> tuple[Grasp, list[slice]]:
    """The per-point contact model of a measured grasp: one POINT_WITH_FRICTION contact
    (2.3.1, exact cone |f_t| <= mu f_n, 2.5) per measured contact point of every finger
    (``points[i]``: ``positions`` (k, 3), ``normals`` (k, 3), ``normal_forces`` (k,), in O),
    keeping the points with normal force > ``min_force``. Returns the grasp and, per finger,
    the slice of its contacts (so a finger's total normal force is
    ``solution.normal_forces[slices[i]].sum()``). Raises GraspInputError when a finger has
    no such point."""
    contacts: list[Contact] = []
    slices = []
    for i, finger in enumerate(points):
        # Finite forces only: a NaN fails "> min_force" and would drop its point silently.
        forces = as_finite_array(finger.normal_forces, f"finger {i} normal_forces", (None,))
        count = len(forces)
        positions = as_finite_array(finger.positions, f"finger {i} positions", (count, 3))
        normals = as_finite_array(finger.normals, f"finger {i} normals", (count, 3))
        keep = forces > min_force
        if not np.any(keep):
            raise GraspInputError(
                f"finger {i} has no contact point with normal force > {min_force} N"
            )
        start = len(contacts)
        for p, n in zip(positions[keep], normals[keep]):
            contacts.append(Contact(p, n, ContactModel.POINT_WITH_FRICTION))  # n normalised
        slices.append(slice(start, len(contacts)))
    return Grasp(contacts, friction), slices


def optimize_pad_forces(points, external_wrench, friction: float, edges: int = 32) -> np.ndarray:
    """Minimal finger forces when each pad distributes its force as measured.

    The per-point model (:func:`optimize_point_forces`) may load a finger's points however
    it likes; a pad of equal compliant spheres cannot: its points share the finger's total
    F_i in proportions set by their penetrations. This model fixes those proportions to the
    measured ones, w_k = f_n,k^meas / sum_{j in i} f_n,j^meas, and keeps the friction of every
    point free inside its cone, here the inscribed pyramid of ``edges`` edges (2.8, 4.10;
    conservative by at most 1 - cos(pi / edges), 0.5 % at 32):

        minimise sum_i F_i  s.t.  G (I (x) F_c) lambda = -w_ext,
                                  1^T lambda_k = w_k F_i  (k in finger i),  lambda >= 0,

    a linear program (scipy's HiGHS). Scaling the squeeze keeps the proportions only
    approximately (the pad's tilt under the load changes with it). Returns F (per finger);
    raises InfeasibleGraspError when no admissible forces exist.
    """
    wrench = as_wrench(external_wrench)
    edges = check_edges(edges)
    grasp, slices = point_contact_grasp(points, friction)
    num_points, num_fingers = grasp.num_contacts, len(slices)
    measured = np.concatenate(
        [
            np.asarray(f.normal_forces, dtype=float)[
                np.asarray(f.normal_forces, dtype=float) > POINT_FORCE_THRESHOLD
            ]
            for f in points
        ]
    )
    block = pyramid_edges(grasp.friction, edges)  # (3, s), normal first
    G = grasp.grasp_matrix()  # (6, 3 K)
    GE = np.hstack([G[:, 3 * k : 3 * k + 3] @ block for k in range(num_points)])
    a_wrench = np.hstack([GE, np.zeros((6, num_fingers))])
    a_split = np.zeros((num_points, num_points * edges + num_fingers))
    for i, sl in enumerate(slices):
        share = measured[sl] / measured[sl].sum()
        for k, w in zip(range(sl.start, sl.stop), share):
            a_split[k, k * edges : (k + 1) * edges] = 1.0
            a_split[k, num_points * edges + i] = -w
    cost = np.concatenate([np.zeros(num_points * edges), np.ones(num_fingers)])
    result = linprog(
        cost,
        A_eq=np.vstack([a_wrench, a_split]),
        b_eq=np.concatenate([-wrench, np.zeros(num_points)]),
        bounds=(0, None),
        method="highs",
    )
    if result.status != 0:
        raise InfeasibleGraspError(
            f"pad model: no admissible forces ({result.message})", wrench, result.status
        )
    return np.asarray(result.x[num_points * edges :], dtype=float)


def optimize_point_forces(
    points, external_wrench, friction: float, cone: str = "lorentz", edges: int = 32
) -> tuple[np.ndarray, object, list[slice]]:
    """Minimal per-finger normal forces under the per-point contact model.

    With one point contact with friction per measured point k of finger i
    (:func:`point_contact_grasp`) the program is (4.16-4.21 with point contacts, exact
    Lorentz cones by default):

        minimise sum_k f_n,k  s.t.  G f = -w_ext,  |f_t,k| <= mu f_n,k,

    and the finger's squeeze is its TOTAL normal force F_i = sum_{k in i} f_n,k (the
    simulated finger is force-controlled with one number per finger). Returns (F, solution,
    slices); raises InfeasibleGraspError when no admissible forces exist.

    Lower bound: if the grasp holds quasi-statically with finger totals F_i^sim on these
    contact points, and the physics' per-point forces lie in their Coulomb cones, those forces
    are feasible here, so sum_i F_i^sim >= sum_i F_i. On two parallel faces (normals +-n) the
    balance along n forces F_0 = F_1 in both, so the squeeze s that holds satisfies
    s >= F_0 = F_1 = mean(F). Not sufficient: the optimiser may distribute a finger's total
    unevenly among its points while the pad distributes it by its compliance (penetration of
    each sphere), and a smaller squeeze may lose light points. Measured (docs/pipeline.md):
    on off-centre grasps it loads the pad column under the centre of mass and stays at
    m g / (2 mu); 11 of 31 force-only trials it drove dropped at it + 8 %. Hence
    :func:`optimize_pad_forces`, which drives the force-only trial by default.

    The objective is ``"normal_sum"``, not the thesis' 4.14/4.15: with many points
    its linear term on the tangential components (frame-dependent) would add squeeze that
    holding does not need.
    """
    grasp, slices = point_contact_grasp(points, friction)
    optimizer = shared_optimizer(
        grasp.num_contacts, ContactModel.POINT_WITH_FRICTION, cone, edges, "normal_sum"
    )
    solution = optimizer.solve(grasp, external_wrench)
    forces = np.asarray(solution.normal_forces, dtype=float)
    totals = np.array([forces[sl].sum() for sl in slices])
    return totals, solution, slices
