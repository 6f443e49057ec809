"""The pipeline's stages for a fingertip hand (the Allegro: fingertip IK, J^T f torques).

The stages of :mod:`drake_grasp.pipeline.stages` with four replaced where the hand differs
(the others, residuals and quality, force only and force combined, are shared):

1. ``initial grasp``: the stand-in pose (centre offset, a yaw of the pinch direction, a
   squeeze too large; :func:`~drake_grasp.sim.allegro_trial.pinch_contact_positions`) gives
   fingertip targets on the surface; the hand reaches them by IK and squeezes with the
   internal-force pattern (thumb twice each finger on parallel faces) whose largest force is
   the squeeze; the contacts are read from the contact results.
4. ``position optimisation``: the thumb against the index and middle as one virtual finger
   (:func:`~drake_grasp.position.virtual_finger.pinch_candidates`): unit frictionless
   equilibrium of three contacts on a box does not exist, the two-contact one does; the
   regrasp targets are the centred pinch, the UFE pinch or the initial contacts, whichever
   needs the least force (as for two fingers).
5. ``regrasp``: the hand at the optimised targets with the initial squeeze.
7. ``validation (force only)`` / ``validation (combined)``: trials at the initial / optimised
   targets with the optimiser's forces (point contact with friction, exact cones) planned with
   mu / (1 + the hand's ``friction_margin``), so the command lies inside the cones; the trial
   re-plans them from the contacts it measures when every finger touches. For fingertips the
   margin goes on mu, not on the force: scaling a force on the cone's boundary keeps it there.

Lift and hold last the run's ``trial_*`` durations; the time step is the hand's.
"""

from __future__ import annotations

import time

import numpy as np

from drake_grasp.errors import InfeasibleGraspError
from drake_grasp.initial.standin import InitialGrasp, initial_grasp_from_trial
from drake_grasp.pipeline.columns import contacts_columns, per_finger


def _trial(state, name: str, targets, **fields):
    """One Allegro trial at ``targets`` (n x 3 in O); its time and torque-limit report go in
    the row; a failed trial raises (the row's status names it)."""
    from drake_grasp.sim.allegro_trial import AllegroTrial, run_allegro_trial

    config = state.config
    trial = AllegroTrial(
        **config.run.object_fields(),
        fingers=state.hand.grasp_fingers,
        contact_positions=np.asarray(targets, dtype=float).tolist(),
        time_step=state.hand.trial_time_step,
        lift_duration=config.trial.lift_duration,
        hold_duration=config.trial.hold_duration,
        log_period=config.trial.log_period,
        **fields,
    )
    start = time.perf_counter()
    result = run_allegro_trial(trial)
    row = state.row
    row[f"time_trial_{name}_s"] = time.perf_counter() - start
    row[f"held_{name}"] = bool(result.held)
    row[f"slip_{name}"] = float(result.slip)
    row[f"torque_limit_binding_{name}"] = bool(result.torque_limit_binding)
    row[f"binding_joints_{name}"] = " ".join(result.binding_joints)
    row.update(per_finger(f"commanded_force_{name}", result.commanded_forces))
    if result.status != "ok":
        raise RuntimeError(f"{name} trial: {result.status}")
    return result


def _pinch_targets(state) -> np.ndarray:
    from drake_grasp.sim.allegro_trial import pinch_contact_positions

    pose, obj = state.job.pose, state.grasp_object
    return pinch_contact_positions(
        obj, spread=state.hand.pinch_spread, offset_O=pose.pose[:3], yaw=float(pose.pose[3])
    )


def fingertip_initial_grasp(state) -> None:
    from drake_grasp.sim.allegro_trial import allegro_contacts, squeeze_forces

    job, row, obj = state.job, state.row, state.grasp_object
    pose = job.pose
    if pose is None:
        raise RuntimeError(f"the {state.hand.name} hand needs stand-in or policy poses")
    targets = _pinch_targets(state)
    row.update(contacts_columns("target", targets, obj.shape.normal(targets)))
    squeeze = float(pose.squeeze_force)
    row.update({f"pose_{k}": float(v) for k, v in zip(("x", "y", "z", "yaw"), pose.pose)})
    row["squeeze_initial"] = squeeze
    if state.simulation is not None:
        result = _trial(state, "initial", targets, force_mode="squeeze", squeeze_force=squeeze)
        state.initial = initial_grasp_from_trial(result, job.grasp_id, pose.pose)
    else:
        contacts = allegro_contacts(obj, targets)
        forces = squeeze_forces(obj, contacts, squeeze)[:, 0]
        normals = np.array([c.normal for c in contacts])
        state.initial = InitialGrasp(job.grasp_id, targets, normals, forces, pose.pose, "kinematic")
    state.initial_targets = targets
    row["initial_source"] = state.initial.source
    row.update(per_finger("normal_force_initial", state.initial.normal_forces))
    row.update(contacts_columns("initial", state.initial.positions, state.initial.normals))


def fingertip_position_optimisation(state) -> None:
    from drake_grasp.position.virtual_finger import pinch_candidates

    row, config, obj = state.row, state.config, state.grasp_object
    start = time.perf_counter()
    found = pinch_candidates(
        obj.shape,
        state.initial.positions,
        up_O=obj.rest_rotation[2],
        spread=state.hand.pinch_spread,
        center_of_mass=obj.center_of_mass,
        angle_tol_deg=float(np.degrees(np.arctan(obj.friction))),
        controller=config.position.controller,
        **config.position.options.given(),
    )
    row["position_iterations"] = int(found.pair.iterations)
    row["position_converged"] = bool(found.pair.converged)
    row.update(contacts_columns("ufe", found.pair.positions, found.pair.normals))
    # As for two fingers (stages._choose_targets): the centred pinch, the UFE pinch or the
    # initial contacts, whichever needs the least force.
    initial = np.asarray(obj.shape.project(state.initial.positions), dtype=float)
    candidates = [(name, *pinch) for name, pinch in found.pinches.items()]
    if not config.position.centre_on_com:
        candidates = [c for c in candidates if c[0] != "centred"]
    candidates.append(("initial", initial, np.asarray(obj.shape.normal(initial), dtype=float)))
    row["targets_source"], positions, normals = state.cheapest(candidates)
    row["centred"] = row["targets_source"] == "centred"
    row["time_position_opt_s"] = time.perf_counter() - start
    state.record_optimized(positions, normals)
    state.targets = positions


def fingertip_regrasp(state) -> None:
    squeeze = float(state.job.pose.squeeze_force)
    if state.simulation is not None:
        result = _trial(
            state, "regrasp", state.targets, force_mode="squeeze", squeeze_force=squeeze
        )
        regrasped = initial_grasp_from_trial(result, state.job.grasp_id)
    else:
        normals = state.optimized_normals
        regrasped = InitialGrasp(
            state.job.grasp_id, state.targets, normals, np.full(len(normals), squeeze)
        )
    state.row.update(contacts_columns("regrasp", regrasped.positions, regrasped.normals))
    state.regrasped = regrasped


def _validate(state, name: str, targets, optimum) -> None:
    row = state.row
    row[f"squeeze_{name}"] = float(np.max(optimum))
    if state.simulation is None:
        row[f"applied_force_{name}"] = float(np.mean(optimum))
        return
    try:
        result = _trial(
            state,
            name,
            targets,
            force_mode="optimized",
            margin=state.hand.friction_margin,
            objective=state.config.force.objective,
        )
    except InfeasibleGraspError as exc:
        if name != "force_only":
            raise
        # A result: these contacts hold the weight only on the cones' boundary, no force
        # lies inside them by the margin (the trial is not run, as above a hand's limit).
        row["force_only_trial"] = f"not run: {str(exc).splitlines()[0]}"[:200]
        return
    # What the fingers were commanded (after the trial's re-plan) and what they applied.
    row[f"squeeze_{name}"] = float(np.max(result.commanded_forces))
    row[f"applied_force_{name}"] = float(np.mean(result.normal_forces))
    row[f"real_time_rate_{name}"] = float(result.real_time_rate)


def fingertip_validation_force_only(state) -> None:
    if state.force_only is None:
        return  # infeasible on the initial contacts: a result (force_only_status)
    state.row["force_only_model"] = "point_with_friction"
    _validate(state, "force_only", state.initial_targets, state.force_only.normal_forces)


def fingertip_validation_combined(state) -> None:
    _validate(state, "combined", state.targets, state.combined.normal_forces)


__all__ = [
    "fingertip_initial_grasp",
    "fingertip_position_optimisation",
    "fingertip_regrasp",
    "fingertip_validation_combined",
    "fingertip_validation_force_only",
]
