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
   the initial contacts by their optimal force (``_choose_targets``).
5. ``regrasp``: the gripper commanded to the optimised targets with the initial squeeze: the
   contacts the fingers really make there.
6. ``force optimisation (combined)``: minimal forces on the regrasped contacts.
7. ``validation (force only)`` and ``validation (combined)``: trials at the optimum x
   (1 + safety margin) (``held_*``, ``slip_*``, ``applied_force_combined``); the combined
   optimum is the larger of the soft-finger and the per-pad one when the regrasp measured
   the pad points (``combined_model``).

The object's weight is taken in its rest orientation (the grasp is slow; inertial forces are
left to the safety margin). Mass, friction and shape all come from the run's object
description (:meth:`PipelineConfig.grasp_object`). A failure in any stage ends that grasp
with ``status = "<stage> failed: <error>"`` and keeps the columns computed before it.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_grasp.errors import InfeasibleGraspError
from drake_grasp.force.edge_sweep import force_against_edges
from drake_grasp.force.point_models import (
    POINT_FORCE_THRESHOLD,
    optimize_pad_forces,
    optimize_point_forces,
)
from drake_grasp.force.reuse import shared_optimizer
from drake_grasp.geometry.shapes import check_contacts_on_surface
from drake_grasp.initial.standin import (
    InitialGrasp,
    closing_contacts,
    initial_grasp_from_trial,
)
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.pipeline.columns import contacts_columns, per_finger, quality_columns
from drake_grasp.pipeline.config import GraspJob, PipelineConfig
from drake_grasp.position.centring import centre_on_com, unit_residuals


@dataclass
class GraspState:
    """What the stages of one grasp share: inputs, intermediate results and the row."""

    job: GraspJob
    config: PipelineConfig
    replay_dir: str | None
    row: dict
    grasp_object: object = None
    simulation: object = None
    wrench: np.ndarray | None = None
    initial: InitialGrasp | None = None
    force_only: object = None
    force_only_points: np.ndarray | None = None
    force_only_pad: np.ndarray | None = None
    points: tuple | None = None
    targets: np.ndarray | None = None
    combined: object = None
    extra: dict = field(default_factory=dict)

    def grasp(self, positions, normals) -> Grasp:
        """Soft-finger contacts (the hand's model) with the object's friction."""
        obj = self.grasp_object
        return Grasp.from_arrays(
            positions,
            normals,
            obj.friction,
            obj.torsional_friction,
            center_of_mass=obj.center_of_mass,
        )

    def optimizer(self, num_contacts: int):
        config = self.config
        return shared_optimizer(
            num_contacts, cone=config.cone, edges=config.edges, objective=config.objective
        )

    def trial(self, name: str, overrides: dict | None = None, **fields):
        """Run one simulated trial; record its time; raise if its physics failed."""
        simulation = self.simulation
        options = {**self.config.trial_fields(), **(overrides or {}), **fields}
        start = time.perf_counter()
        result = simulation.run_grasp_trial(simulation.GraspTrial(**options))
        self.row[f"time_trial_{name}_s"] = time.perf_counter() - start
        return result

    def replay(self, name: str) -> str | None:
        return None if self.replay_dir is None else str(Path(self.replay_dir) / f"{name}.html")


def _simulation_module():
    """``drake_grasp.sim.trial`` or the reason it is unavailable."""
    try:
        from drake_grasp.sim import trial
    except Exception as exc:  # any import failure: the run records it and goes on
        return None, f"simulation unavailable: {type(exc).__name__}: {exc}"
    return trial, None


def _check(result, what: str) -> None:
    if result.status != "ok":
        raise RuntimeError(f"{what} trial: {result.status}")


# ----------------------------------------------------------------------------- stages


def initial_grasp(state: GraspState) -> None:
    job, row = state.job, state.row
    pose = job.pose
    if job.contacts is not None:
        # Given contacts must lie on the object with outward normals (before: an inward
        # normal or a contact off the surface got status "ok").
        check_contacts_on_surface(
            state.grasp_object.shape, job.contacts.positions, job.contacts.normals
        )
        state.initial = job.contacts
    elif state.simulation is not None:
        result = state.trial(
            "initial",
            initial_gripper_pose=[float(v) for v in pose.pose],
            squeeze_force=pose.squeeze_force,
            replay_path=state.replay("initial"),
        )
        row["held_initial"] = bool(result.held)
        row["slip_initial"] = float(result.slip)
        row["real_time_rate_initial"] = float(result.real_time_rate)
        _check(result, "initial")
        state.initial = initial_grasp_from_trial(result, job.grasp_id, pose.pose)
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
    row["initial_source"] = state.initial.source
    row.update(per_finger("normal_force_initial", state.initial.normal_forces))
    row.update(contacts_columns("initial", state.initial.positions, state.initial.normals))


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
        mu = state.grasp_object.friction
        for name, solve in (
            ("points", lambda: optimize_point_forces(points, state.wrench, mu, config.cone)[0]),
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

    sweep = force_against_edges(grasp, state.wrench, config.edge_sweep, objective=config.objective)
    for _, entry in sweep.iterrows():
        name = "exact" if entry["cone"] == "exact" else f"pyramid_s{int(entry['edges'])}"
        row[f"normal_force_{name}"] = float(entry["mean"])


def position_optimisation(state: GraspState) -> None:
    from drake_grasp.position.controllers import optimize_contact_positions

    row, config, shape = state.row, state.config, state.grasp_object.shape
    start = time.perf_counter()
    solution = optimize_contact_positions(
        shape,
        state.initial.positions,
        controller=config.position_controller,
        **config.position_options,
    )
    row["position_iterations"] = int(solution.iterations)
    row["position_converged"] = bool(solution.converged)
    positions, normals = np.asarray(solution.positions), np.asarray(solution.normals)
    row.update(contacts_columns("ufe", positions, normals))
    row["centred"] = False
    row["targets_source"] = "ufe"
    if config.centre_on_com:
        positions, normals, row["targets_source"] = _choose_targets(state, positions, normals)
        row["centred"] = row["targets_source"] == "centred"
    row["time_position_opt_s"] = time.perf_counter() - start
    eps_f, eps_tau = unit_residuals(positions, normals)
    row["force_residual_optimized"] = eps_f
    row["moment_residual_optimized"] = eps_tau
    row.update(contacts_columns("optimized", positions, normals))
    row.update(quality_columns(state.grasp(positions, normals), "optimized"))
    state.targets = positions
    state.extra["optimized_normals"] = normals


def _choose_targets(state: GraspState, positions, normals):
    """The regrasp targets: of the UFE grasp, the UFE grasp slid onto the centre of mass
    (:func:`centre_on_com`, normals allowed to turn within the friction cone, atan mu) and the
    initial contacts (projected onto the shape), the one whose optimal normal force (the
    combined stage's soft-finger model on the shape's normals) is lowest; ties go to the
    centred grasp, then the UFE one. On a scanned surface exact UFE points are isolated and
    may lie far from the centre of mass (the cracker box: 8 cm, 8 x m g / (2 mu) through the
    pads' limited torsion), while a centred pair a few degrees off antipodal needs about the
    two-finger bound
    (docs/pipeline.md, "Choosing the regrasp targets")."""
    obj, shape = state.grasp_object, state.grasp_object.shape
    candidates = [("ufe", positions, normals)]
    if len(positions) == 2:
        cone_deg = float(np.degrees(np.arctan(obj.friction)))
        moved, moved_normals, ok = centre_on_com(
            shape, positions, normals, center_of_mass=obj.center_of_mass, angle_tol_deg=cone_deg
        )
        if ok:
            candidates.insert(0, ("centred", moved, moved_normals))
    initial = np.asarray(shape.project(state.initial.positions), dtype=float)
    candidates.append(("initial", initial, np.asarray(shape.normal(initial), dtype=float)))
    best, best_force = candidates[0], np.inf
    for candidate in candidates:
        try:
            solution = state.optimizer(len(candidate[1])).solve(
                state.grasp(candidate[1], candidate[2]), state.wrench
            )
        except InfeasibleGraspError:
            continue
        force = float(np.max(solution.normal_forces))
        state.row[f"normal_force_target_{candidate[0]}"] = force
        if force < best_force * (1.0 - 1e-9):
            best, best_force = candidate, force
    return best[1], best[2], best[0]


def regrasp(state: GraspState) -> None:
    pose = state.job.pose
    squeeze = float(pose.squeeze_force) if pose is not None else 100.0
    if state.simulation is not None:
        result = state.trial(
            "regrasp",
            state.config.regrasp_options,
            contact_targets=state.targets.tolist(),
            squeeze_force=squeeze,
        )
        state.row["held_regrasp"] = bool(result.held)
        _check(result, "regrasp")
        regrasped = initial_grasp_from_trial(result, state.job.grasp_id)
    else:
        normals = state.extra["optimized_normals"]
        regrasped = InitialGrasp(
            state.job.grasp_id, state.targets, normals, np.full(len(state.targets), squeeze)
        )
    state.row.update(contacts_columns("regrasp", regrasped.positions, regrasped.normals))
    state.extra["regrasped"] = regrasped


def force_combined(state: GraspState) -> None:
    regrasped = state.extra["regrasped"]
    grasp = state.grasp(regrasped.positions, regrasped.normals)
    state.combined = state.optimizer(grasp.num_contacts).solve(grasp, state.wrench)
    state.row.update(per_finger("normal_force_combined", state.combined.normal_forces))
    points = getattr(regrasped, "points", None)
    if points is not None:
        try:
            pad = optimize_pad_forces(points, state.wrench, state.grasp_object.friction)
            state.row.update(per_finger("normal_force_combined_pad", pad))
            state.extra["combined_pad"] = pad
        except InfeasibleGraspError as exc:
            state.row["combined_pad_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]


def _force_only_squeeze(state: GraspState) -> float | None:
    """The optimum that drives the force-only trial (``config.force_only_model``; the soft
    finger when no per-point contacts are known); None when that model is infeasible."""
    model = state.config.force_only_model if state.points is not None else "soft_finger"
    state.row["force_only_model"] = model
    forces = {
        "points": state.force_only_points,
        "pad": state.force_only_pad,
        "soft_finger": None if state.force_only is None else state.force_only.normal_forces,
    }[model]
    return None if forces is None else float(np.max(forces))


def validation_force_only(state: GraspState) -> None:
    margin = 1.0 + float(state.config.safety_margin)
    squeeze = _force_only_squeeze(state)
    if squeeze is not None:
        state.row["squeeze_force_only"] = squeeze * margin
    if state.simulation is None or state.job.pose is None or squeeze is None:
        return
    result = state.trial(
        "force_only",
        initial_gripper_pose=[float(v) for v in state.job.pose.pose],
        squeeze_force=state.row["squeeze_force_only"],
    )
    state.row["held_force_only"] = bool(result.held)
    state.row["slip_force_only"] = float(result.slip)
    _check(result, "force-only")


def validation_combined(state: GraspState) -> None:
    row = state.row
    forces = state.combined.normal_forces
    row["combined_model"] = "soft_finger"
    if state.config.combined_model == "pad" and "combined_pad" in state.extra:
        # what the pads can transmit: the per-pad optimum on the regrasp's measured points
        # (the larger of it and the soft-finger optimum)
        forces = np.maximum(np.max(state.extra["combined_pad"]), np.max(forces))
        row["combined_model"] = "pad"
    row["squeeze_combined"] = float(np.max(forces)) * (1.0 + float(state.config.safety_margin))
    if state.simulation is None:
        row["applied_force_combined"] = row["squeeze_combined"]
        return
    result = state.trial(
        "combined",
        contact_targets=state.targets.tolist(),
        squeeze_force=row["squeeze_combined"],
        replay_path=state.replay("combined"),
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
    if config.simulate:
        state.simulation, why_not = _simulation_module()
    else:
        why_not = "simulation disabled"
    state.row["simulation_status"] = "ok" if state.simulation is not None else why_not
    stage = "setup"
    try:
        state.grasp_object = config.grasp_object()
        state.wrench = state.grasp_object.weight_wrench()
        state.row["object"] = state.grasp_object.name
        for name, run in STAGES:
            stage = name
            run(state)
    except Exception as exc:  # a failing grasp becomes a row; the batch goes on
        message = str(exc).splitlines()[0] if str(exc) else ""
        state.row["status"] = f"{stage} failed: {type(exc).__name__}: {message}"[:300]
        state.row["traceback"] = traceback.format_exc(limit=4)[-2000:]
    state.row["time_total_s"] = time.perf_counter() - start
    state.row["cpu_time_s"] = time.process_time() - cpu_start
    return state.row


__all__ = ["STAGES", "GraspState", "process_grasp"]
