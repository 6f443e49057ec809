"""Fingertip inverse kinematics for the Allegro hand on its free palm (Drake InverseKinematics).

Given target positions p_WT_i for the fingertip sphere centres T_i of the contact fingers,
:func:`solve_fingertip_ik` finds the palm carriage's joints (x, y, z, yaw, pitch, roll,
:mod:`drake_grasp.sim.palm_carriage`) and the hand's joints (those of its model) with

    |p_WT_i(q) - p_WT_i,target|_inf <= tolerance / (2 sqrt 3)      (AddPositionConstraint)
    q_lower <= q <= q_upper                                (the SDF's joint limits)
    signed distance >= min_distance for every unfiltered collision pair (optional; the
        object-table pair is filtered in the IK's own context, the hand's self-collisions are
        filtered in the scene)
    q_object fixed at its pose in ``context``

minimising |q_hand - q_nominal|^2 + w_palm |q_palm - q_palm,guess|^2 (a preferred posture:
curled fingers, opposed thumb; the palm near the heuristic guess). A fixed palm
(``palm_positions``) turns it into finger-only IK (the closing motion). Solved with Drake's
default solver for the program (SNOPT in the pip wheels) from ``q_guess``. (A box on the
position, not AddPointToPointDistanceConstraint: that one bounds the squared distance, which
SNOPT's 1e-6 feasibility tolerance lets reach 1 mm.)

:func:`contact_sphere_targets` gives the sphere-centre targets of contacts: a sphere of
radius r touching the surface at p with outward normal n has its centre at p + r n (plus a
``clearance`` along n for a pre-grasp just outside the contacts). :func:`top_grasp_palm_guess`
is the heuristic palm pose of a top grasp (palm down, the grip axis from the thumb's contact
to the fingers' along the hand's z), in the carriage's coordinates with the hand's top-down
orientation at zero angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from drake_grasp._validation import as_finite_array, as_nonnegative_float, as_positive_float
from drake_grasp.errors import GraspInputError

#: Preferred finger posture [rad] (FRoGGeR's guess): fingers half curled, thumb opposed.
NOMINAL_FINGER = (0.0, 0.5, 0.5, 0.5)
NOMINAL_THUMB = (1.2, 0.5, 0.5, 0.4)


@dataclass
class FingertipIKResult:
    """An IK solution: full plant positions ``q``, palm (6,) and hand joints, the
    fingertip-centre errors |p_WT_i - target_i| [m] per contact finger, success (every error
    within the tolerance), the solver's name and its own status."""

    q: np.ndarray
    q_palm: np.ndarray
    q_hand: np.ndarray
    tip_errors: np.ndarray
    success: bool
    solver: str
    solver_success: bool = True


def contact_sphere_targets(points_W, normals_W, radius: float, clearance: float = 0.0):
    """Sphere-centre targets p + (r + clearance) n for contacts at ``points_W`` (n x 3) with
    outward normals ``normals_W``."""
    p = as_finite_array(points_W, "points_W")
    n = as_finite_array(normals_W, "normals_W", p.shape)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    offset = as_positive_float(radius, "radius") + as_nonnegative_float(clearance, "clearance")
    return p + offset * n


def nominal_hand_posture(hand) -> np.ndarray:
    """The preferred posture q_nominal in ``hand.joint_names`` order."""
    posture = {}
    for finger in hand.fingers:
        values = NOMINAL_THUMB if finger.name == "thumb" else NOMINAL_FINGER
        posture.update(zip(finger.joints, values))
    return np.array([posture[n] for n in hand.joint_names])


def top_grasp_palm_guess(center_W, grip_axis_W, height: float = 0.08, reach: float = 0.095):
    """Palm joints [x, y, z, yaw, pitch, roll] of a top grasp: the palm faces down ``height``
    above ``center_W``, the hand's z (finger direction) along the horizontal part of
    ``grip_axis_W`` (thumb contact towards the fingers' contacts), the knuckles ``reach`` back
    from the centre along it. At zero carriage angles the hand is top-down (R_WH = RotY(90
    deg): z_H along +W_x), so yaw = atan2(u_y, u_x)."""
    c = as_finite_array(center_W, "center_W", (3,))
    u = as_finite_array(grip_axis_W, "grip_axis_W", (3,)).copy()
    u[2] = 0.0
    if np.linalg.norm(u) < 1e-9:
        raise GraspInputError(f"grip_axis_W {grip_axis_W!r} has no horizontal part")
    u /= np.linalg.norm(u)
    p = c + np.array([0.0, 0.0, height]) - reach * u
    return np.array([p[0], p[1], p[2], np.arctan2(u[1], u[0]), 0.0, 0.0])


def solve_fingertip_ik(
    scene,
    context,
    targets_W,
    *,
    q_guess=None,
    palm_positions=None,
    tolerance: float = 1e-3,
    min_distance: float | None = None,
    palm_weight: float = 10.0,
) -> FingertipIKResult:
    """IK for ``scene`` (a :class:`~drake_grasp.sim.scene.Scene` of a fingertip hand, whose
    driver is a :class:`~drake_grasp.sim.fingertip_driver.FingertipDriver`): the contact
    fingers' sphere centres at ``targets_W`` (n x 3, the driver's ``fingers`` order).
    ``context`` is a root context of ``scene.diagram`` (its object pose is kept; it is not
    modified).
    ``q_guess`` is the full plant q to start from (default: the context's). The result says
    whether every tip is within ``tolerance`` (measured by forward kinematics; the solver's
    own status, which may report failure at a point within tolerance, is ``solver_success``)."""
    plant, driver = scene.plant, scene.driver
    fingers, palm_q, hand_q = driver.fingers, driver.palm_q, driver.hand_q
    targets = as_finite_array(targets_W, "targets_W", (len(fingers), 3))
    tol = as_positive_float(tolerance, "tolerance")
    work = context.Clone()
    plant_context = plant.GetMyMutableContextFromRoot(work)
    if min_distance is not None:
        _filter_object_table(scene, work)
    ik = InverseKinematics(plant, plant_context)
    q = ik.q()
    prog = ik.get_mutable_prog()
    q0 = plant.GetPositions(plant_context)
    obj = plant.GetBodyByName(scene.grasp_object.body_name)
    obj_q = np.arange(obj.floating_positions_start(), obj.floating_positions_start() + 7)
    prog.AddBoundingBoxConstraint(q0[obj_q], q0[obj_q], q[obj_q])
    for finger, target in zip(fingers, targets):
        frame = plant.GetBodyByName(finger.body, scene.gripper).body_frame()
        box = 0.5 * tol / np.sqrt(3.0)  # |error| <= tol / 2 inside the box
        ik.AddPositionConstraint(
            frame, np.asarray(finger.p_BT), plant.world_frame(), target - box, target + box
        )
    guess = q0.copy() if q_guess is None else as_finite_array(q_guess, "q_guess", q0.shape)
    if palm_positions is not None:
        palm = as_finite_array(palm_positions, "palm_positions", (6,))
        prog.AddBoundingBoxConstraint(palm, palm, q[palm_q])
        guess[palm_q] = palm
    else:
        prog.AddQuadraticErrorCost(palm_weight * np.eye(6), guess[palm_q], q[palm_q])
    prog.AddQuadraticErrorCost(np.eye(len(hand_q)), nominal_hand_posture(scene.hand), q[hand_q])
    if min_distance is not None:
        ik.AddMinimumDistanceLowerBoundConstraint(float(min_distance), 0.01)
    result = Solve(prog, guess)
    q_sol = result.GetSolution(q)
    plant.SetPositions(plant_context, q_sol)
    errors = np.array(
        [
            np.linalg.norm(
                plant.CalcPointsPositions(
                    plant_context,
                    plant.GetBodyByName(f.body, scene.gripper).body_frame(),
                    np.asarray(f.p_BT),
                    plant.world_frame(),
                )[:, 0]
                - t
            )
            for f, t in zip(fingers, targets)
        ]
    )
    return FingertipIKResult(
        q=q_sol,
        q_palm=q_sol[palm_q],
        q_hand=q_sol[hand_q],
        tip_errors=errors,
        success=bool(np.all(errors <= tol)),
        solver_success=bool(result.is_success()),
        solver=result.get_solver_id().name(),
    )


def _filter_object_table(scene, root) -> None:
    """Filter the object's collisions with the table in ``root`` only (it rests on it)."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    plant = scene.plant
    if not plant.HasBodyNamed("table"):
        return
    sg_context = scene.scene_graph.GetMyMutableContextFromRoot(root)
    table = plant.GetBodyByName("table")
    declaration = CollisionFilterDeclaration().ExcludeBetween(
        GeometrySet(plant.GetCollisionGeometriesForBody(scene.object_body)),
        GeometrySet(plant.GetCollisionGeometriesForBody(table)),
    )
    scene.scene_graph.collision_filter_manager(sg_context).Apply(declaration)
