"""Position optimisation for a radial hand: search the palm pose, not the contacts.

A radial hand's finger i can only touch the object where its closing line leaves it: the line
through the grasp centre c along the finger's opening axis. Its contacts are therefore not free
(n contacts x 2 surface coordinates > the palm's 4 joints), and the thesis' residual controllers,
which drive contacts independently towards unit frictionless equilibrium (UFE), aim at grasps the
hand cannot reach: three fingers at 120 degrees on the hexagonal prism meet faces whose normals
never sum to zero. So the palm pose is optimised directly, with the contacts where the
fingertips would touch:

* :func:`fingertip_contacts`: the fingertip (a sphere of radius r, or a point for r = 0) moves
  inwards along each line from outside until it first touches the shape; the contact point is
  the shape's closest point to the sphere's centre and the contact normal points from it to
  the centre (on a face the face normal; on an edge or vertex the direction the sphere sees,
  as in Drake's sphere-versus-box point contact);
* :func:`optimise_palm_pose`: minimise the squeeze those contacts need,
  :func:`drake_grasp.force.closing_lines.closing_line_squeeze` (the hand's contact model), over
  the palm yaw psi and the horizontal offset of c (c at the centre of mass's height): a grid over
  one yaw period (the hand's symmetry) with c on the centre of mass, then Nelder-Mead over
  (dx, dy, psi) from the best grid point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InfeasibleGraspError
from drake_grasp.force.closing_lines import closing_line_squeeze
from drake_grasp.geometry.transforms import rotation_z

#: Squeeze standing in for "no squeeze holds" in the search [N].
_INFEASIBLE = 1e6


def fingertip_contacts(shape, centre, opening_directions, radius: float = 0.0):
    """Where fingertips closing along ``centre + t u_i`` (``opening_directions`` u_i (n, 3),
    in O, t decreasing from outside) first touch ``shape``: ``(points, normals, tips)``, each
    (n, 3): the contact points, the outward contact normals and the points where the lines
    leave the shape (``centre`` must be inside the shape)."""
    centre = np.asarray(centre, dtype=float)
    u = np.asarray(opening_directions, dtype=float)
    u = u / np.linalg.norm(u, axis=1)[:, None]
    exits = np.asarray(shape.ray_exit(np.repeat(centre[None], len(u), axis=0), u), dtype=float)
    if radius <= 0.0:
        scale = float(shape.characteristic_length)
        normals = np.asarray(shape.normal(exits + 1e-6 * scale * u), dtype=float)
        return exits, normals / np.linalg.norm(normals, axis=1)[:, None], exits
    # The sphere's centre stops where the signed distance along the line reaches the radius
    # (it grows monotonically outside a convex shape): bisection on every line at once.
    low = np.einsum("ij,ij->i", exits - centre, u)
    high = low + radius

    def distance(t):
        return np.asarray(shape.signed_distance(centre + t[:, None] * u), dtype=float)

    while np.any(short := distance(high) < radius):
        high = np.where(short, high + radius, high)
    for _ in range(50):
        mid = 0.5 * (low + high)
        inside = distance(mid) < radius
        low, high = np.where(inside, mid, low), np.where(inside, high, mid)
    tips = centre + high[:, None] * u
    points = np.asarray(shape.project(tips), dtype=float)
    normals = tips - points
    return points, normals / np.linalg.norm(normals, axis=1)[:, None], exits


@dataclass(frozen=True)
class PalmPoseSolution:
    """The optimum of :func:`optimise_palm_pose` (all in O except ``yaw``).

    Attributes:
        yaw: the palm yaw psi in W [rad].
        centre: the grasp centre c [m].
        positions, normals: the predicted fingertip contacts (n, 3).
        line_targets: where the closing lines leave the shape (n, 3): the targets that put
            the palm back on this pose (:meth:`RadialHand.grasp_centre_for_targets`).
        squeeze: the least squeeze per finger these contacts need [N].
        evaluations: squeeze problems solved.
        converged: the local search met its tolerance.
    """

    yaw: float
    centre: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    line_targets: np.ndarray
    squeeze: float
    evaluations: int
    converged: bool


def optimise_palm_pose(
    shape,
    opening_axes_P,
    R_WO,
    external_wrench,
    friction: float,
    center_of_mass=(0.0, 0.0, 0.0),
    radius: float = 0.0,
    yaw_period: float = 2.0 * math.pi,
    reference_yaw: float = 0.0,
    grid_step_deg: float = 2.0,
    max_offset: float | None = None,
) -> PalmPoseSolution:
    """The palm pose whose fingertip contacts need the least squeeze (module docstring).

    ``opening_axes_P`` (n, 3): the fingers' opening directions in the palm frame; ``R_WO``
    the object's rest orientation; the palm yaw psi is searched over
    ``reference_yaw + [-period/2, period/2)``; the centre's horizontal offset from the centre of
    mass is kept within ``max_offset`` (default a quarter of the shape's characteristic
    length). Raises InfeasibleGraspError when no pose searched holds the object."""
    from scipy.optimize import minimize

    u_P = np.asarray(opening_axes_P, dtype=float)
    R_OW = np.asarray(R_WO, dtype=float).T
    com = np.asarray(center_of_mass, dtype=float)
    limit = 0.25 * float(shape.characteristic_length) if max_offset is None else max_offset
    count = [0]

    def contacts(x):
        dx, dy, yaw = x
        centre = com + R_OW @ np.array([dx, dy, 0.0])
        u_O = (R_OW @ rotation_z(yaw) @ u_P.T).T
        return centre, u_O, fingertip_contacts(shape, centre, u_O, radius)

    def cost(x):
        count[0] += 1
        if math.hypot(x[0], x[1]) > limit:
            return _INFEASIBLE + math.hypot(x[0], x[1])
        _, u_O, (points, normals, _) = contacts(x)
        try:
            solution = closing_line_squeeze(points, normals, -u_O, external_wrench, friction, com)
        except InfeasibleGraspError:
            return _INFEASIBLE
        return solution.squeeze

    period = float(yaw_period)
    steps = max(2, round(math.degrees(period) / grid_step_deg))
    grid = reference_yaw - 0.5 * period + period * np.arange(steps) / steps
    costs = [cost(np.array([0.0, 0.0, yaw])) for yaw in grid]
    best = int(np.argmin(costs))
    if costs[best] >= _INFEASIBLE:
        raise InfeasibleGraspError(
            f"no palm yaw on a {grid_step_deg:g} degree grid holds the object with these fingers"
        )
    start = np.array([0.0, 0.0, grid[best]])
    step = math.radians(grid_step_deg)
    simplex = start + np.array(
        [[0.0, 0.0, 0.0], [0.2 * limit, 0.0, 0.0], [0.0, 0.2 * limit, 0.0], [0.0, 0.0, step]]
    )
    result = minimize(
        cost,
        start,
        method="Nelder-Mead",
        options={"initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-3, "maxfev": 150},
    )
    x = result.x if result.fun <= costs[best] else start
    centre, u_O, (points, normals, tips) = contacts(x)
    squeeze = closing_line_squeeze(points, normals, -u_O, external_wrench, friction, com).squeeze
    return PalmPoseSolution(
        yaw=float(x[2]),
        centre=centre,
        positions=points,
        normals=normals,
        line_targets=tips,
        squeeze=float(squeeze),
        evaluations=count[0],
        converged=bool(result.success),
    )


__all__ = ["PalmPoseSolution", "fingertip_contacts", "optimise_palm_pose"]
