"""One grasp through the pipeline (thesis chapter 5): a short sequence of named stages.

:func:`process_grasp` runs :data:`STAGES` in order on a :class:`GraspState`; each stage is
one function that reads what the earlier ones left on the state and adds its columns to the
results row:

1. ``initial grasp``: the gripper closes at the initial pose with the initial squeeze
   (75-160 N per finger from the stand-in, :mod:`drake_grasp.initial.standin`), lifts and
   holds in the Drake simulation; the contacts are read from the contact results
   (``held_initial``, ``normal_force_initial``). Contacts files skip this trial; without the
   simulation the closing is kinematic (:func:`~drake_grasp.initial.standin.closing_contacts`).
2. ``residuals and quality (initial)``: eps_f = 0.5 |sum n_i|^2 (3.1, 3.2) and
   eps_tau = 0.5 |sum r_i x n_i|^2 (3.3, 3.4), r_i about the contact centroid; quality metrics.
3. ``force only``: minimal forces on the initial contacts (chapter 4, exact soft-finger cones,
   objective 4.14/4.15 by default); an infeasible problem is a result
   (``force_only_status``), not a failure. Also the per-point and per-pad models on the points
   measured at the end of the initial hold (:mod:`drake_grasp.force.point_models`,
   docs/pipeline.md) and the Table 4.1 edge sweep.
4. ``position optimisation``: the switching controller (3.4) from the measured contacts, then
   (an extension, on by default) the regrasp targets chosen among the UFE grasp slid onto the
   centre of mass (:func:`~drake_grasp.position.centring.centre_on_com`), the UFE grasp and
   the initial contacts by their optimal force (``choose_targets``).
5. ``regrasp``: the gripper commanded to the optimised targets with the initial squeeze: the
   contacts the fingers really make there.
6. ``force optimisation (combined)``: minimal forces on the regrasped contacts.
7. ``validation (force only)`` and ``validation (combined)``: trials at the optimum x
   (1 + safety margin) (``held_*``, ``slip_*``, ``applied_force_combined``); the combined
   optimum is the larger of the soft-finger and the per-pad one when the regrasp measured
   the pad points (``combined_model``).

One list for every hand: where hands differ a stage asks the hand (``hands/base.py``): the
trial fields of a stand-in pose (``hand.standin_grasp``: a prismatic hand's
``initial_gripper_pose``, a fingertip hand's pinch ``contact_targets``), the position search
(``hand.position_search``: the contacts, a radial hand's palm pose or a pinch through its
virtual finger), and whether the trial plans the fingertip forces itself
(``hand.plans_fingertip_forces``: the validations then ask for the optimiser's forces planned
with mu / (1 + ``friction_margin``) instead of a squeeze; docs/allegro.md).

The object's weight is taken in its rest orientation (the grasp is slow; inertial forces are
left to the safety margin). Mass, friction and shape all come from the run's object
description (:meth:`PipelineConfig.grasp_object`). A failure in any stage ends that grasp
with ``status = "<stage> failed: <error>"`` and keeps the columns computed before it; a
write that ran out of room (ENOSPC, EDQUOT, EFBIG) is not the grasp's failure but the
machine's: ``status = "out of space writing <file> (<error>) in <stage>"``, which
``--resume`` runs again.
"""

from __future__ import annotations

import math
import time
import traceback

import numpy as np

from drake_grasp.errors import GraspInputError, InfeasibleGraspError
from drake_grasp.force.edge_sweep import force_against_edges
from drake_grasp.force.point_models import (
    POINT_FORCE_THRESHOLD,
    optimize_pad_forces,
    optimize_point_forces,
)
from drake_grasp.geometry.surface_check import check_contacts_on_surface
from drake_grasp.hands import load_hand
from drake_grasp.initial.standin import (
    InitialGrasp,
    closing_contacts,
    initial_grasp_from_trial,
)
from drake_grasp.pipeline.columns import (
    contacts_columns,
    edge_sweep_columns,
    per_finger,
    quality_columns,
)
from drake_grasp.pipeline.config import GraspJob, PipelineConfig
from drake_grasp.pipeline.journal import is_out_of_space, out_of_space_message
from drake_grasp.pipeline.searches import SEARCHES, contact_position_optimisation
from drake_grasp.pipeline.state import GraspState
from drake_grasp.pipeline.targets import (
    predicted_combined,
    protocol_squeeze,
    target_grasp,
)
from drake_grasp.position.centring import unit_residuals
from drake_grasp.trials import rest_opening


def _simulation_module():
    """``drake_grasp.sim.trial`` or the reason it is unavailable."""
    try:
        from drake_grasp.sim import trial
    except Exception as exc:  # any import failure: the run records it and goes on
        return None, f"simulation unavailable: {type(exc).__name__}: {exc}"
    return trial, None


def _object_turn(result) -> float:
    """How far [rad] the object turned about the vertical during the closing (its yaw at the
    end of the ``close`` phase minus at the start of the trial): the contacts are read in
    the turned object's frame, so a radial hand's closing lines are turned back by it."""
    logs = result.logs
    if not len(logs) or "object_yaw" not in logs:
        return 0.0
    closing = logs[logs["phase"] == "close"]
    end = closing["object_yaw"].iloc[-1] if len(closing) else logs["object_yaw"].iloc[-1]
    turn = float(end - logs["object_yaw"].iloc[0])
    return math.remainder(turn, 2.0 * math.pi)


def _check(result, what: str) -> None:
    if result.status != "ok":
        raise RuntimeError(f"{what} trial: {result.status}")


# ----------------------------------------------------------------------------- stages


def _kinematic_radial_closing(state: GraspState, pose, source: str) -> InitialGrasp:
    """A radial hand's fingertips closed kinematically at ``pose`` (along the closing lines,
    :func:`~drake_grasp.position.palm_pose.fingertip_contacts`), each with the squeeze."""
    from drake_grasp.position.palm_pose import fingertip_contacts

    obj = state.grasp_object
    opening = -state.closing_directions_O(obj.grasp_yaw + float(pose.pose[3]))
    points, normals, _ = fingertip_contacts(
        obj.shape, pose.pose[:3], opening, state.hand.fingertip_radius
    )
    return InitialGrasp(
        state.job.grasp_id,
        points,
        normals,
        np.full(len(points), float(pose.squeeze_force)),
        pose=np.asarray(pose.pose, dtype=float),
        source=source,
    )


def initial_grasp(state: GraspState) -> None:
    job, row = state.job, state.row
    pose = job.pose
    if job.contacts is not None:
        # Given contacts must lie on the object with outward normals: an inward normal or a
        # contact off the surface is a failed row, not an "ok" one.
        check_contacts_on_surface(
            state.grasp_object.shape, job.contacts.positions, job.contacts.normals
        )
        state.initial = job.contacts
    elif job.hand_pose is not None:
        _initial_grasp_6dof(state)
    elif state.simulation is not None:
        grasp = state.hand.standin_grasp(state.grasp_object, pose)
        state.initial_grasp_fields = grasp
        result = state.trial(
            "initial",
            squeeze_force=pose.squeeze_force,
            replay_path=state.replay("initial"),
            **grasp,
        )
        row["held_initial"] = bool(result.held)
        row["slip_initial"] = float(result.slip)
        row["real_time_rate_initial"] = float(result.real_time_rate)
        _check(result, "initial")
        lost = any(not c.in_contact for c in result.contacts) or not result.contacts
        if lost and state.hand.squeeze_along_closing_lines:
            # Fingers at bad angles with a large squeeze can shoot the object out of the
            # hand (a result: held_initial False). The palm-pose search does not start from
            # the measured contacts, so the grasp goes on from the kinematic closing.
            state.initial = _kinematic_radial_closing(state, pose, "kinematic (object lost)")
        else:
            state.initial = initial_grasp_from_trial(result, job.grasp_id, pose.pose)
            state.initial_object_turn = _object_turn(result)
    elif (given := state.hand.standin_contacts(state.grasp_object, pose)) is not None:
        state.initial = InitialGrasp(job.grasp_id, *given, pose=pose.pose, source="kinematic")
    elif state.hand.squeeze_along_closing_lines:
        state.initial = _kinematic_radial_closing(state, pose, "kinematic")
    else:
        obj = state.grasp_object
        state.initial = closing_contacts(
            obj.shape, pose, R_WO=obj.rest_rotation, base_yaw=obj.grasp_yaw
        )
    if pose is not None:
        row.update(
            {
                "pose_x": pose.pose[0],
                "pose_y": pose.pose[1],
                "pose_z": pose.pose[2],
                "pose_yaw": pose.pose[3],
                "squeeze_initial": pose.squeeze_force,
            }
        )
        if pose.policy_clipped is not None:
            row["policy_clipped"] = int(pose.policy_clipped)
    row["initial_source"] = state.initial.source
    row.update(per_finger("normal_force_initial", state.initial.normal_forces))
    row.update(contacts_columns("initial", state.initial.positions, state.initial.normals))


def _initial_grasp_6dof(state: GraspState) -> None:
    """A 6-DoF initial grasp (GraspJob.hand_pose): a simulated closing from its direction. Its
    hand pose (in the hand frame) is the reference of the regrasp's approach."""
    job, hand = state.job, state.hand
    if state.simulation is None:
        raise GraspInputError("a 6-DoF hand pose is closed in simulation; run with simulation")
    if not hasattr(hand, "hand_pose_for_targets"):
        raise GraspInputError(
            f"6-DoF hand poses are refined for two-finger hands, not the {hand.name}"
        )
    X_OH = hand.hand_frame_of(job.hand_pose.X_OH, job.hand_pose.convention)
    state.reference_X_OH = X_OH
    result = state.trial(
        "initial",
        hand_pose=np.asarray(X_OH, dtype=float).tolist(),
        squeeze_force=job.hand_pose.squeeze_force,
        replay_path=state.replay("initial"),
    )
    state.row["held_initial"] = bool(result.held)
    state.row["slip_initial"] = float(result.slip)
    state.row["squeeze_initial"] = float(job.hand_pose.squeeze_force)
    _check(result, "initial")
    state.initial = initial_grasp_from_trial(result, job.grasp_id)


def residuals_and_quality_initial(state: GraspState) -> None:
    initial = state.initial
    eps_f, eps_tau = unit_residuals(initial.positions, initial.normals)
    state.row["force_residual_initial"] = eps_f
    state.row["moment_residual_initial"] = eps_tau
    state.row.update(quality_columns(state.grasp(initial.positions, initial.normals), "initial"))


def force_only(state: GraspState) -> None:
    row, config, initial = state.row, state.config, state.initial
    grasp = state.grasp(initial.positions, initial.normals)
    start = time.perf_counter()
    try:
        state.force_only = state.optimizer(grasp.num_contacts).solve(grasp, state.wrench)
        row["force_only_status"] = "ok"
        row.update(per_finger("normal_force_force_only", state.force_only.normal_forces))
    except InfeasibleGraspError as exc:
        # A result: no admissible forces on these contacts under the contact model (moving
        # the contacts may still make the grasp good).
        row["force_only_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
    row["time_force_opt_s"] = time.perf_counter() - start

    points = initial.hold_points if initial.hold_points is not None else initial.points
    state.points = points
    if points is None:
        row["force_only_points_status"] = row["force_only_pad_status"] = "no per-point contacts"
    else:
        row["points_source"] = "hold" if initial.hold_points is not None else "closing"
        for i, finger in enumerate(points):
            row[f"num_points_initial_finger{i}"] = int(
                np.sum(np.asarray(finger.normal_forces) > POINT_FORCE_THRESHOLD)
            )
        mu, cone = state.grasp_object.friction, config.force.cone
        for name, solve in (
            ("points", lambda: optimize_point_forces(points, state.wrench, mu, cone)[0]),
            ("pad", lambda: optimize_pad_forces(points, state.wrench, mu)),
        ):
            start = time.perf_counter()
            try:
                forces = solve()
                setattr(state, f"force_only_{name}", forces)
                row[f"force_only_{name}_status"] = "ok"
                row.update(per_finger(f"normal_force_force_only_{name}", forces))
            except InfeasibleGraspError as exc:
                row[f"force_only_{name}_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
            row[f"time_force_opt_{name}_s"] = time.perf_counter() - start

    sweep = force_against_edges(
        grasp, state.wrench, config.force.edge_sweep, objective=config.force.objective
    )
    row.update(edge_sweep_columns(sweep))


def position_optimisation(state: GraspState) -> None:
    """The position search the hand names (``Hand.position_search``)."""
    SEARCHES.get(state.hand.position_search, contact_position_optimisation)(state)


def regrasp(state: GraspState) -> None:
    pose = state.job.pose or state.job.hand_pose
    squeeze = float(pose.squeeze_force) if pose is not None else 100.0
    if state.simulation is not None:
        regrasp_options = state.config.trial.regrasp.given()
        result = state.trial(
            "regrasp", regrasp_options, squeeze_force=squeeze, **target_grasp(state)
        )
        state.row["held_regrasp"] = bool(result.held)
        state.row["target_residual_regrasp"] = float(result.target_residual)
        _check(result, "regrasp")
        regrasped = initial_grasp_from_trial(result, state.job.grasp_id)
        state.regrasp_object_turn = _object_turn(result)
    else:
        normals = state.optimized_normals
        positions = (
            state.targets if state.optimized_positions is None else state.optimized_positions
        )
        regrasped = InitialGrasp(
            state.job.grasp_id, positions, normals, np.full(len(positions), squeeze)
        )
    state.row.update(contacts_columns("regrasp", regrasped.positions, regrasped.normals))
    state.regrasped = regrasped


def force_combined(state: GraspState) -> None:
    regrasped = state.regrasped
    grasp = state.grasp(regrasped.positions, regrasped.normals)
    points = getattr(regrasped, "points", None)
    try:
        state.combined = state.optimizer(grasp.num_contacts).solve(grasp, state.wrench)
    except InfeasibleGraspError as exc:
        # One soft finger per pad, at the pad's mean point and normal, can misread a pad that
        # straddles an edge; the per-pad model of its measured points then sizes the squeeze.
        if (
            points is None
            or state.hand.squeeze_along_closing_lines
            or state.hand.plans_fingertip_forces
        ):
            raise
        state.combined = None
        state.row["combined_soft_finger_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
    if state.combined is not None:
        state.row.update(per_finger("normal_force_combined", state.combined.normal_forces))
        state.protocol_squeeze = protocol_squeeze(state, grasp)
    if state.hand.squeeze_along_closing_lines:
        # The squeeze the measured contacts need along the closing lines; when the measured
        # normals admit none (a contact read on an edge), the palm-pose optimum's prediction.
        try:
            yaw = state.palm_yaw - state.regrasp_object_turn
            squeeze = state.closing_line_squeeze(regrasped.positions, regrasped.normals, yaw)
            state.row["squeeze_combined_source"] = "measured"
        except InfeasibleGraspError:
            squeeze = state.row["squeeze_required_optimized"]
            state.row["squeeze_combined_source"] = "predicted"
        state.squeeze_combined = squeeze
        return
    if points is not None:
        try:
            pad = optimize_pad_forces(points, state.wrench, state.grasp_object.friction)
            state.row.update(per_finger("normal_force_combined_pad", pad))
            state.combined_pad = pad
        except InfeasibleGraspError as exc:
            state.row["combined_pad_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
            if state.combined is None:
                measured = InfeasibleGraspError(
                    "the regrasp's measured contacts admit no forces, as soft fingers or as "
                    f"pads: {str(exc).splitlines()[0]}"
                )
                state.combined, targets = predicted_combined(state, measured)
                state.row.update(per_finger("normal_force_combined", state.combined.normal_forces))
                state.protocol_squeeze = protocol_squeeze(state, targets)
        if state.combined is None and state.config.trial.protocol != "lift":
            raise InfeasibleGraspError(
                "the regrasp's measured contacts admit no soft-finger forces to size the "
                "protocol's loads with"
            )


def _force_only_squeeze(state: GraspState) -> float | None:
    """The optimum that drives the force-only trial (``config.force.force_only_model``; the soft
    finger when no per-point contacts are known); None when that model is infeasible."""
    if state.hand.squeeze_along_closing_lines:
        state.row["force_only_model"] = "closing_lines"
        pose, initial = state.job.pose, state.initial
        if pose is None:
            return None
        try:
            yaw = state.grasp_object.grasp_yaw + float(pose.pose[3])
            yaw -= state.initial_object_turn
            return state.closing_line_squeeze(initial.positions, initial.normals, yaw)
        except InfeasibleGraspError:
            return None
    model = state.config.force.force_only_model if state.points is not None else "soft_finger"
    state.row["force_only_model"] = model
    forces = {
        "points": state.force_only_points,
        "pad": state.force_only_pad,
        "soft_finger": None if state.force_only is None else state.force_only.normal_forces,
    }[model]
    return None if forces is None else float(np.max(forces))


def _validate_planned(state: GraspState, name: str, grasp: dict, optimum, replay=None) -> None:
    """A validation trial of a hand that plans its fingertip forces: the optimiser's forces
    for the weight planned with mu / (1 + the hand's ``friction_margin``), so the command lies
    inside the cones (for fingertips the margin goes on mu, not on the force: scaling a force
    on the cone's boundary keeps it there), re-planned from the contacts the trial measures
    when every finger touches."""
    row = state.row
    row[f"squeeze_{name}"] = float(np.max(optimum))
    if state.simulation is None:
        row[f"applied_force_{name}"] = float(np.mean(optimum))
        return
    try:
        result = state.trial(
            name,
            force_mode="optimized",
            safety_margin=state.hand.friction_margin,
            force_objective=state.config.force.objective,
            replay_path=replay,
            **grasp,
        )
    except InfeasibleGraspError as exc:
        if name != "force_only":
            raise
        # A result: these contacts hold the weight only on the cones' boundary, no force
        # lies inside them by the margin (the trial is not run, as above a hand's limit).
        row["force_only_trial"] = f"not run: {str(exc).splitlines()[0]}"[:200]
        return
    row[f"held_{name}"] = bool(result.held)
    row[f"slip_{name}"] = float(result.slip)
    row.update(per_finger(f"commanded_force_{name}", result.commanded_forces))
    _check(result, name.replace("_", "-"))
    # What the fingers were commanded (after the trial's re-plan) and what they applied.
    row[f"squeeze_{name}"] = float(np.max(result.commanded_forces))
    row[f"applied_force_{name}"] = float(np.mean(result.normal_forces))
    row[f"real_time_rate_{name}"] = float(result.real_time_rate)


def validation_force_only(state: GraspState) -> None:
    if state.hand.plans_fingertip_forces:
        if state.force_only is None:
            return  # infeasible on the initial contacts: a result (force_only_status)
        state.row["force_only_model"] = state.hand.contact_model.name.lower()
        if state.initial_grasp_fields is not None:
            optimum = state.force_only.normal_forces
            _validate_planned(state, "force_only", state.initial_grasp_fields, optimum)
        return
    margin = 1.0 + float(state.config.force.safety_margin)
    squeeze = _force_only_squeeze(state)
    if squeeze is not None:
        state.row["squeeze_force_only"] = squeeze * margin
    job = state.job
    if state.simulation is None or squeeze is None or (job.pose is None and job.hand_pose is None):
        return
    if state.row["squeeze_force_only"] > state.hand.max_force:
        # A result: these contacts need more than the fingers can give (never clipped).
        state.row["force_only_trial"] = f"not run: exceeds the {state.hand.max_force:g} N limit"
        return
    if job.hand_pose is not None:
        grasp = {"hand_pose": np.asarray(state.reference_X_OH, dtype=float).tolist()}
    else:
        grasp = {"initial_gripper_pose": [float(v) for v in job.pose.pose]}
    result = state.trial("force_only", squeeze_force=state.row["squeeze_force_only"], **grasp)
    state.row["held_force_only"] = bool(result.held)
    state.row["slip_force_only"] = float(result.slip)
    _check(result, "force-only")


def validation_combined(state: GraspState) -> None:
    if state.hand.plans_fingertip_forces:
        optimum = state.combined.normal_forces
        grasp = target_grasp(state)
        _validate_planned(state, "combined", grasp, optimum, state.replay("combined"))
        return
    row = state.row
    required = state.squeeze_combined
    if required is not None:  # a radial hand's closing-line squeeze
        row["combined_model"] = "closing_lines"
    else:
        if state.combined is None:  # the soft-finger model was infeasible (force_combined)
            forces = np.asarray(state.combined_pad, dtype=float)
            row["combined_model"] = "pad"
        else:
            forces = state.combined.normal_forces
            row["combined_model"] = "soft_finger"
            if row.get("combined_source") == "predicted":
                row["combined_model"] = "soft_finger_targets"
        if (
            state.combined is not None
            and state.config.force.combined_model == "pad"
            and state.combined_pad is not None
        ):
            # what the pads can transmit: the per-pad optimum on the regrasp's measured points
            # (the larger of it and the soft-finger optimum)
            forces = np.maximum(np.max(state.combined_pad), np.max(forces))
            row["combined_model"] = "pad"
        required = float(np.max(forces))
    if state.protocol_squeeze is not None:
        required = max(required, state.protocol_squeeze)
        row["combined_model"] += "+protocol"
    row["squeeze_combined"] = float(required) * (1.0 + float(state.config.force.safety_margin))
    if state.simulation is None:
        row["applied_force_combined"] = row["squeeze_combined"]
        return
    result = state.trial(
        "combined",
        squeeze_force=row["squeeze_combined"],
        replay_path=state.replay("combined"),
        **target_grasp(state),
    )
    row["held_combined"] = bool(result.held)
    row["slip_combined"] = float(result.slip)
    row["real_time_rate_combined"] = float(result.real_time_rate)
    if len(np.atleast_1d(result.normal_forces)):
        row["applied_force_combined"] = float(np.mean(result.normal_forces))
    _check(result, "combined")


#: The stages in order: (name used in a failure's status, function).
STAGES = (
    ("initial grasp", initial_grasp),
    ("residuals and quality (initial)", residuals_and_quality_initial),
    ("force optimisation (force only)", force_only),
    ("position optimisation", position_optimisation),
    ("regrasp", regrasp),
    ("force optimisation (combined)", force_combined),
    ("validation (force only)", validation_force_only),
    ("validation (combined)", validation_combined),
)


def process_grasp(job: GraspJob, config: PipelineConfig, replay_dir: str | None = None) -> dict:
    """Run every stage for one grasp and return its results row (plain numbers).

    Never raises for a physics or optimisation failure: the row's ``status`` names it."""
    start, cpu_start = time.perf_counter(), time.process_time()
    state = GraspState(job, config, replay_dir, {"grasp_id": job.grasp_id, "status": "ok"})
    if config.run.simulate:
        state.simulation, why_not = _simulation_module()
    else:
        why_not = "simulation disabled"
    state.row["simulation_status"] = "ok" if state.simulation is not None else why_not
    stage = "setup"
    try:
        state.hand, state.rest_opening = load_hand(config.run.hand), rest_opening()
        state.grasp_object = config.run.grasp_object(state.hand, state.rest_opening)
        state.wrench = state.grasp_object.weight_wrench()
        state.row["object"] = state.grasp_object.name
        for name, run in STAGES:
            stage = name
            run(state)
    except Exception as exc:  # a failing grasp becomes a row; the batch goes on
        message = str(exc).splitlines()[0] if str(exc) else ""
        if is_out_of_space(exc):  # the disk, not the grasp: --resume runs it again
            state.row["status"] = f"{out_of_space_message(exc)} in {stage}"[:300]
        else:
            state.row["status"] = f"{stage} failed: {type(exc).__name__}: {message}"[:300]
        state.row["traceback"] = traceback.format_exc(limit=4)[-2000:]
    state.row["time_total_s"] = time.perf_counter() - start
    state.row["cpu_time_s"] = time.process_time() - cpu_start
    return state.row


__all__ = ["STAGES", "GraspState", "process_grasp"]
