"""TrialRunner: steps one trial's Diagram phase by phase, logs it and detects failures.

After every ``log_period`` chunk it records a log row and checks the physics (a NaN state, a
runaway object speed: :class:`PhysicsFailure`) and, while lifting and holding, whether the
object dropped (:class:`Dropped`). Frames as in :mod:`drake_grasp.sim.scene`.
"""

from __future__ import annotations

import time

import numpy as np

#: How far [m] the object may sink relative to the fingers during the lift and hold.
DROP_DISTANCE = 0.02
#: A finger holds the object when it presses with more than this [N] (the held rule and
#: the drop check, every hand alike; docs/hands.md).
HELD_FORCE = 0.5


def sink_in_hand(R_WH_ref, d_W_ref, R_WH, d_W) -> float:
    """How far [m] the object sank relative to the fingers: its position relative to the
    fingers' mean, expressed in the hand frame H, moved by ``-(d_H - d_H,ref) . u_H`` with u_H
    the hand-frame direction that pointed up (+W_z) at the reference. ``d_W`` is p_WO - p_WM
    in W and ``R_WH`` the hand's orientation, now and at the reference. A hand that does not
    turn (the lift, the hold) gives the world-z sink; a hand that turns with the object in it
    (the shake's rotations) gives 0 however far the object swings in W."""
    R_ref, R_now = np.asarray(R_WH_ref, float), np.asarray(R_WH, float)
    d_ref = R_ref.T @ np.asarray(d_W_ref, float)
    d_now = R_now.T @ np.asarray(d_W, float)
    up_H = R_ref.T @ np.array([0.0, 0.0, 1.0])
    return float((d_ref - d_now) @ up_H)


class PhysicsFailure(Exception):
    pass


class Dropped(Exception):
    pass


class TrialRunner:
    """Steps one trial's Diagram phase by phase; keeps logs; detects failures."""

    def __init__(self, trial, scene):
        from pydrake.systems.analysis import Simulator

        self.trial, self.scene = trial, scene
        self.simulator = Simulator(scene.diagram)
        self.root = self.simulator.get_mutable_context()
        plant = scene.plant
        self.plant_context = plant.GetMyMutableContextFromRoot(self.root)
        self.sensor_context = scene.sensor.GetMyContextFromRoot(self.root)
        self.rows: list[dict] = []
        self.drop_reference: tuple[np.ndarray, np.ndarray] | None = None
        self.phase = "init"
        self.sim_wall = 0.0
        self.sim_cpu = 0.0
        scene.apply_parameters(self.root)
        #: The object's height as the lift starts (:meth:`mark_drop_reference`; until then
        #: its height at the start of the trial).
        self.lift_z0 = float(
            plant.EvalBodyPoseInWorld(self.plant_context, scene.object_body).translation()[2]
        )

    # -- measurement ------------------------------------------------------------------------
    def palm_q(self) -> np.ndarray:
        """The hand instance's positions (carriage at ``scene.palm_positions``)."""
        return self.scene.plant.GetPositions(self.plant_context, self.scene.gripper)

    def object_above_fingers(self) -> tuple[np.ndarray, np.ndarray]:
        """(R_WH, p_WO - p_WM): the hand's orientation and the object's position relative to
        the fingers' mean position M, in W."""
        plant, ctx = self.scene.plant, self.plant_context
        p_WO = plant.EvalBodyPoseInWorld(ctx, self.scene.object_body).translation()
        poses = [plant.EvalBodyPoseInWorld(ctx, b) for b in self.scene.finger_bodies]
        hand = plant.GetBodyByName(self.scene.hand.base_body, self.scene.gripper)
        R_WH = plant.EvalBodyPoseInWorld(ctx, hand).rotation().matrix()
        return R_WH, p_WO - np.mean([X.translation() for X in poses], axis=0)

    def object_height_above_fingers(self) -> float:
        """(p_WO - p_WM) . W_z: the object's height above the fingers' mean position."""
        return float(self.object_above_fingers()[1][2])

    def mark_drop_reference(self) -> None:
        """Remember where the object is relative to the fingers, and its height, as the lift
        starts (the height :attr:`lift_z0` is what the lift is measured from: the closing may
        have pushed a floating object up or down before it)."""
        self.drop_reference = self.object_above_fingers()
        plant, ctx = self.scene.plant, self.plant_context
        self.lift_z0 = float(
            plant.EvalBodyPoseInWorld(ctx, self.scene.object_body).translation()[2]
        )

    def p_MO_and_R(self):
        plant, ctx = self.scene.plant, self.plant_context
        X_WO = plant.EvalBodyPoseInWorld(ctx, self.scene.object_body)
        poses = [plant.EvalBodyPoseInWorld(ctx, b) for b in self.scene.finger_bodies]
        if len(poses) == 2:
            p_WM = 0.5 * (poses[0].translation() + poses[1].translation())
        else:
            p_WM = sum(X.translation() for X in poses) / len(poses)
        R_WM = poses[0].rotation()
        return R_WM.inverse() @ (X_WO.translation() - p_WM), (R_WM.inverse() @ X_WO.rotation())

    def finger_contacts(self) -> list:
        return self.scene.sensor.GetOutputPort("finger_contacts").Eval(self.sensor_context)

    def normal_forces(self) -> np.ndarray:
        port = self.scene.sensor.GetOutputPort("finger_normal_forces")
        return np.array(port.Eval(self.sensor_context), dtype=float)

    def commanded(self) -> np.ndarray:
        return self.scene.driver.commanded_forces(self.root)

    def record(self) -> None:
        plant, ctx = self.scene.plant, self.plant_context
        X_WO = plant.EvalBodyPoseInWorld(ctx, self.scene.object_body)
        V_WO = plant.EvalBodySpatialVelocityInWorld(ctx, self.scene.object_body)
        state = plant.GetPositionsAndVelocities(ctx)
        if not np.all(np.isfinite(state)):
            raise PhysicsFailure(f"diverged: non-finite state at t={ctx.get_time():.3f} s")
        speed = float(np.linalg.norm(V_WO.translational()))
        if speed > self.trial.max_object_speed:
            raise PhysicsFailure(
                f"diverged: object speed {speed:.2f} m/s > {self.trial.max_object_speed} m/s "
                f"at t={ctx.get_time():.3f} s"
            )
        q = self.palm_q()
        self.scene.driver.observe(self.root)
        forces = self.normal_forces()
        cmd = self.commanded()
        p_MO, _ = self.p_MO_and_R()
        p = X_WO.translation()
        fingers = {}
        hand = self.scene.hand
        for label, i, sign in zip(hand.finger_labels, self.scene.finger_positions, hand.signs()):
            fingers[f"{label}_opening"] = sign * q[i]
        palm = q[self.scene.palm_positions]
        for suffix, values in (("normal_force", forces), ("command", cmd)):
            for label, value in zip(self.scene.hand.finger_labels, values):
                fingers[f"{label}_{suffix}"] = value
        self.rows.append(
            {
                "time": ctx.get_time(),
                "phase": self.phase,
                "object_x": p[0],
                "object_y": p[1],
                "object_z": p[2],
                "object_yaw": float(X_WO.rotation().ToRollPitchYaw().yaw_angle()),
                "object_speed": speed,
                "palm_x": palm[0],
                "palm_y": palm[1],
                "palm_z": palm[2],
                "palm_yaw": palm[3],
                "palm_pitch": palm[4],
                "palm_roll": palm[5],
                **fingers,
                "p_MO_x": p_MO[0],
                "p_MO_y": p_MO[1],
                "p_MO_z": p_MO[2],
            }
        )

    # -- stepping ---------------------------------------------------------------------------
    def advance(self, phase: str, duration: float, until=None, check_drop: bool = False) -> bool:
        """Advance ``duration`` seconds in log_period chunks; stop early when ``until()``."""
        self.phase = phase
        t_end = self.root.get_time() + duration
        dt = self.trial.log_period
        while self.root.get_time() < t_end - 1e-9:
            t_next = min(self.root.get_time() + dt, t_end)
            start, cpu = time.perf_counter(), time.process_time()
            try:
                self.simulator.AdvanceTo(t_next)
            except Exception as exc:  # solver failure, or a system's callback raised
                raise PhysicsFailure(
                    f"simulator error at t={self.root.get_time():.3f} s: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            finally:
                self.sim_wall += time.perf_counter() - start
                self.sim_cpu += time.process_time() - cpu
            self.record()
            if check_drop and self.trial.stop_on_drop and self.dropped():
                raise Dropped
            if until is not None and until():
                return True
        return False

    def dropped(self) -> bool:
        """Object fell out of the hand: it sank > 2 cm relative to the fingers since the lift
        started (:func:`sink_in_hand`: along the hand-frame direction that was up then, so a
        hand turned by the shake with the object firmly in it is no drop), or every finger
        has lost contact."""
        sank = False
        if self.drop_reference is not None:
            sank = sink_in_hand(*self.drop_reference, *self.object_above_fingers()) > DROP_DISTANCE
        return sank or not np.any(self.normal_forces() > HELD_FORCE)

    def palm_reference(self) -> np.ndarray:
        return self.scene.driver.palm_reference(self.root)

    def move_palm(self, end, duration: float) -> None:
        t = self.root.get_time()
        self.scene.driver.set_palm_segment(self.root, self.palm_reference(), end, t, t + duration)


__all__ = [
    "DROP_DISTANCE",
    "HELD_FORCE",
    "Dropped",
    "PhysicsFailure",
    "TrialRunner",
    "sink_in_hand",
]
