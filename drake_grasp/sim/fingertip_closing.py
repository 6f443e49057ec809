"""How a trial puts a fingertip hand (the Allegro) on the object and closes it (docs/allegro.md).

The trial's ``contact_targets`` p_OC_i (n x 3 in O, one per contact finger, thumb first) and
its ``force_mode`` give the fingertip forces (:mod:`drake_grasp.sim.fingertip_plan`; times
``force_scale``); then, in simulated time from the trial's start:

1. ``settle`` (``SETTLE_DURATION``): the hand stands in its pre-grasp configuration (fingertip
   spheres ``PREGRASP_CLEARANCE`` outside the contacts along the normals, collision-free by
   at least ``PREGRASP_MIN_DISTANCE``: IK with a minimum-distance constraint) while the object
   settles.
2. ``close`` (``close_duration``): the posture target moves (cubic, in 70 % of the closing) to
   the contact configuration (finger-only IK, palm fixed: every sphere touching its contact
   point) while a ``TOUCH_FORCE`` along -n ramps up, so that every fingertip meets the
   surface; at its end the optimised forces are re-planned with the measured contacts if
   every finger touches (``replan``).
3. ``squeeze`` (``SQUEEZE_DURATION``): the fingertip forces ramp to the command f_i (in W, the
   forces the fingers apply to the object at rest) in half of it and stay.

The trial (:func:`drake_grasp.sim.trial.run_grasp_trial`) then lifts, holds and judges as for
every hand. The joint torques come from the J^T f controller
(:mod:`drake_grasp.sim.fingertip_torque_controller`); whether any was clipped at its limit
after the squeeze began is in ``report["torque_limit_binding"]``.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.mechanics.contact import ContactModel
from drake_grasp.sim.fingertip_ik import (
    contact_sphere_targets,
    nominal_hand_posture,
    solve_fingertip_ik,
    top_grasp_palm_guess,
)
from drake_grasp.sim.fingertip_plan import fingertip_contacts, optimized_forces, squeeze_forces
from drake_grasp.sim.palm_carriage import carriage_rotation

#: Collision margin of the pre-grasp IK [m]: every unfiltered pair at least this far apart.
PREGRASP_MIN_DISTANCE = 0.001
#: The pre-grasp's fingertip spheres stand this far [m] outside the contacts.
PREGRASP_CLEARANCE = 0.01
#: Force along -n during the closing [N], so that every fingertip touches.
TOUCH_FORCE = 0.5
#: The fingertip IK's tolerance [m] on every sphere centre.
IK_TOLERANCE = 1e-3
SETTLE_DURATION = 0.1
SQUEEZE_DURATION = 0.4


class FingertipClosing:
    """The pre-grasp, closing and squeeze of a fingertip hand (module docstring)."""

    def __init__(self, hand, trial, grasp_object, X_WO):
        self.hand, self.trial, self.grasp_object = hand, trial, grasp_object
        self.contacts = fingertip_contacts(grasp_object, trial.contact_targets)
        if trial.force_mode == "optimized":
            components = optimized_forces(
                grasp_object, self.contacts, trial.safety_margin, trial.force_objective
            )
        else:
            components = squeeze_forces(self.contacts, trial.squeeze_force)
        self.components = components * trial.force_scale
        self.R_WH = hand.top_down_rotation()
        self.target_residual = 0.0
        self.penetration = 0.0
        self.back_off = 0.0
        self.report: dict = {}

    def force_controller_factory(self):
        return None

    def residual_controller_factory(self):
        return None

    def _frames(self, runner):
        """The contacts' points, normals and force directions, and the commanded forces, in W."""
        plant = runner.scene.plant
        X_WO = plant.EvalBodyPoseInWorld(runner.plant_context, runner.scene.object_body)
        R_WO = X_WO.rotation().matrix()
        p_W = np.array([X_WO @ c.position for c in self.contacts])
        n_W = np.array([R_WO @ c.normal for c in self.contacts])
        push_W = np.array([R_WO @ c.rotation[:, 0] for c in self.contacts])
        f_W = np.array([R_WO @ (c.rotation @ f) for c, f in zip(self.contacts, self.components)])
        return p_W, n_W, push_W, f_W

    def place(self, runner) -> str | None:
        """Solve the pre-grasp and contact IK and set the palm, posture and force commands;
        a status when the IK fails (the grasp is not simulated)."""
        scene, root = runner.scene, runner.root
        plant, driver, pctx = scene.plant, scene.driver, runner.plant_context
        driver.binding = None
        p_W, n_W, push_W, f_W = self._frames(runner)
        radius = driver.fingers[0].tip_radius
        thumb = p_W[0] if driver.fingers[0].name == "thumb" else p_W.mean(0)
        axis = p_W[1:].mean(0) - thumb if len(p_W) > 1 else -n_W[0]
        X_WO = plant.EvalBodyPoseInWorld(pctx, scene.object_body)
        q = plant.GetPositions(pctx)
        q[driver.palm_q] = top_grasp_palm_guess(X_WO.translation(), axis)
        q[driver.hand_q] = nominal_hand_posture(self.hand)
        pre_targets = contact_sphere_targets(p_W, n_W, radius, PREGRASP_CLEARANCE)
        contact_targets = contact_sphere_targets(p_W, n_W, radius)
        pre, grasp = _solve(scene, root, q, pre_targets, contact_targets)
        self.report["ik_errors"] = {"pregrasp": pre.tip_errors, "contact": grasp.tip_errors}
        if not (pre.success and grasp.success):
            return f"ik failed: pregrasp {pre.tip_errors} contact {grasp.tip_errors} m"
        # The contact points, fixed in the distal bodies: p_BC = X_WB(q_contact)^-1 p_WC.
        ik_ctx = plant.CreateDefaultContext()
        plant.SetPositions(ik_ctx, grasp.q)
        points_B = [
            plant.EvalBodyPoseInWorld(ik_ctx, plant.GetBodyByName(f.body, scene.gripper)).inverse()
            @ p
            for f, p in zip(driver.fingers, p_W)
        ]
        driver.set_contact_points(root, points_B)
        # The hand's orientation at the grasp (the shake protocol moves along its axes).
        self.R_WH = carriage_rotation(pre.q_palm) @ self.hand.top_down_rotation()
        t_close = SETTLE_DURATION
        t_squeeze = t_close + self.trial.close_duration
        t_reach = t_close + 0.7 * self.trial.close_duration  # then 30 % of the closing to touch
        t_end = t_squeeze + SQUEEZE_DURATION
        self.times = (t_close, t_squeeze, t_end)
        driver.hold(root, pre.q_palm)
        driver.set_posture(
            [0.0, t_close, t_reach, t_end], [pre.q_hand, pre.q_hand, grasp.q_hand, grasp.q_hand]
        )
        self.touch = -TOUCH_FORCE * n_W
        self.push_W = push_W
        self._set_forces(driver, f_W)
        plant.SetPositions(pctx, pre.q)
        return None

    def _set_forces(self, driver, f_W) -> None:
        """0 until the closing, ramp to the touch force by its end, ramp to ``f_W`` over half
        the squeeze, then held."""
        t_close, t_squeeze, t_end = self.times
        zero = np.zeros_like(f_W)
        driver.set_forces(
            [0.0, t_close, t_squeeze, t_squeeze + 0.5 * SQUEEZE_DURATION, t_end],
            [zero, zero, self.touch, f_W, f_W],
            self.push_W,
        )

    def close(self, runner) -> None:
        """Settle, close onto the contacts, re-plan the forces (``replan``) and squeeze."""
        t_close, t_squeeze, t_end = self.times
        runner.advance("settle", t_close)
        runner.advance("close", t_squeeze - t_close)
        trial, driver = self.trial, runner.scene.driver
        if trial.force_mode == "optimized" and trial.replan:
            self._replan(runner, runner.finger_contacts())
        driver.binding = np.zeros(len(self.hand.joint_names), dtype=bool)
        runner.advance("squeeze", t_end - t_squeeze)

    def _replan(self, runner, readings) -> None:
        """Re-optimise with the measured contacts (positions, normals in O) once every finger
        touches; keep the planned forces otherwise."""
        self.report["replanned"] = False
        if not all(r.in_contact for r in readings):
            return
        trial = self.trial
        measured = [r.to_contact(ContactModel.POINT_WITH_FRICTION) for r in readings]
        new = optimized_forces(
            self.grasp_object, measured, trial.safety_margin, trial.force_objective
        )
        self.components = new * trial.force_scale
        self.contacts = measured
        _, _, self.push_W, f_W = self._frames(runner)
        self._set_forces(runner.scene.driver, f_W)
        self.report["replanned"] = True

    def after_close(self, runner, contacts):
        return None

    def finish(self, runner) -> None:
        """The torque-limit report of the trial (from the squeeze on)."""
        binding = runner.scene.driver.binding
        if binding is None:
            binding = np.zeros(len(self.hand.joint_names), dtype=bool)
        self.report["torque_limit_binding"] = bool(binding.any())
        self.report["binding_joints"] = [
            name for name, b in zip(self.hand.joint_names, binding) if b
        ]


def _solve(scene, root, q, pre_targets, contact_targets):
    """The pre-grasp and the contact IK (docs/allegro.md, "Inverse kinematics")."""
    tol = IK_TOLERANCE
    # Two stages: reach the targets, then from there add the collision constraint (SNOPT
    # fails more often with the non-smooth distance constraint from the heuristic guess).
    reach = solve_fingertip_ik(scene, root, pre_targets, q_guess=q, tolerance=tol)
    pre = solve_fingertip_ik(
        scene, root, pre_targets, q_guess=reach.q, tolerance=tol,
        min_distance=PREGRASP_MIN_DISTANCE,
    )  # fmt: skip
    grasp = solve_fingertip_ik(
        scene, root, contact_targets, q_guess=pre.q, palm_positions=pre.q_palm, tolerance=tol
    )
    if pre.success and not grasp.success:
        # The fingers cannot close from that palm pose (a thumb 2 mm short, seen on a cube
        # pinch yawed 12 degrees): choose the palm for the contacts, then back off from it.
        grasp = solve_fingertip_ik(scene, root, contact_targets, q_guess=pre.q, tolerance=tol)
        pre = solve_fingertip_ik(
            scene, root, pre_targets, q_guess=grasp.q, palm_positions=grasp.q_palm,
            tolerance=tol, min_distance=PREGRASP_MIN_DISTANCE,
        )  # fmt: skip
    return pre, grasp


__all__ = ["FingertipClosing"]
