"""The pipeline: rough initial grasps -> position optimisation -> force optimisation ->
simulated validation (thesis chapter 5), one results row per grasp.

Per grasp (:func:`process_grasp`):

1. **Initial grasp.** The gripper closes at the initial pose with the initial squeeze (75-160 N
   per finger from the stand-in sampler, :mod:`drake_grasp.initial.standin`), lifts and holds
   the object in the Drake simulation; the contacts (positions, outward normals, normal forces)
   are read from the contact results (``held_initial``, ``normal_force_initial``). Grasps from a
   contacts file skip this trial (their forces are the file's).
2. **Residuals before:** the unit frictionless force residual eps_f = 0.5 |sum n_i|^2 (3.1,
   3.2) and moment residual eps_tau = 0.5 |sum r_i x n_i|^2 (3.3, 3.4), r_i about the contact
   centroid.
3. **Position optimisation** (:func:`drake_grasp.position.controllers.optimize_contact_positions`,
   the switching controller by default, thesis 3.4) from the measured contacts, then (an
   extension, on by default, ``centre_on_com``) the UFE grasp is slid across its faces so its
   axis passes through the centre of mass (:func:`centre_on_com` says why).
4. **Regrasp** at the optimised contacts (the gripper commanded to the optimised targets with
   the initial squeeze): the contacts the fingers really make there.
5. **Force optimisation** (chapter 4, exact soft-finger cones by default, the thesis objective
   4.14/4.15): minimal normal forces that hold the object's weight, for the initial contacts
   ("force only") and for the regrasped contacts ("combined"). An infeasible force-only
   problem (the measured contacts admit no forces under the soft-finger model) is a result,
   ``force_only_status = "infeasible: ..."``, not a failure of the grasp. These are the
   ``normal_force_force_only`` / ``normal_force_combined`` columns (mean per finger, before any
   safety margin). The weight is taken with the object upright (gravity along -z of O), as
   it is at rest; the grasp is slow, so inertial forces are left to the safety margin.
   **Per-point model (an extension):** the thesis' summary of each finger as ONE soft-finger
   contact (force-weighted mean point, gamma = 0.2 m) is not what the simulated pads do
   (2 x 2 small spheres, point contact): a yawed pad touches with one column, an off-centre
   grasp needs the moment the spread of points gives. So the force-only stage also solves,
   on the contact points measured at the end of the initial trial's hold (the pads settle
   onto all their spheres under the load; the closing contacts otherwise), two per-point
   problems: :func:`optimize_point_forces`, one point contact with friction per point,
   free distribution (``normal_force_force_only_points``, a LOWER BOUND on the squeeze that
   holds), and :func:`optimize_pad_forces`, the same with each pad's measured force shares
   fixed (``normal_force_force_only_pad``, what a compliant pad can deliver). Both are the
   finger's TOTAL normal force (the simulated finger takes one force command), mean per
   finger, with ``force_only_points_status`` / ``force_only_pad_status``.
6. **Validation trials:** "force only" (initial pose, squeeze = max optimal finger normal
   force x (1 + safety margin), the optimum of the per-pad model by default,
   ``force_only_model`` records which; no trial when that model is infeasible) and
   "combined" (optimised contacts, soft-finger optimum, the same rule): ``held_*``,
   ``slip_*`` and ``applied_force_combined`` (the mean normal force measured while holding).

A physics or optimisation failure does not stop a batch: that grasp's row gets a ``status``
naming the failure and keeps the columns computed before it. Without the simulation
(``simulate=False``, or when :mod:`drake_grasp.sim.trial` cannot be imported) the closing is
kinematic (:func:`drake_grasp.initial.standin.closing_contacts`: the fingertips meet the surface
along the closing axis, with the commanded squeeze as normal force), the held/slip columns are
NaN and ``simulation_status`` says why.

Batches (:func:`run_pipeline`) run in worker processes from a ``spawn`` context; each worker
builds its own force optimiser (and the simulation its own diagram) and returns plain numbers.
"""

from __future__ import annotations

import math
import os
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from drake_grasp._validation import choose
from drake_grasp.errors import GraspInputError, InfeasibleGraspError
from drake_grasp.initial.standin import (
    CUBE_EDGE,
    CUBE_MASS,
    FRICTION,
    TORSIONAL_FRICTION,
    InitialGrasp,
    InitialPose,
    closing_contacts,
    initial_grasp_from_trial,
    load_contacts,
    load_gripper_poses,
    sample_initial_poses,
)
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.pipeline.report import (
    DEFAULT_EDGES,
    force_against_edges,
    gravity_wrench,
    markdown_table,
    write_report,
)

OBJECTS = ("cube", "hexagonal_prism")

#: The columns issue 5 section 2 requires, in order (more follow them in a results table).
RESULT_COLUMNS = (
    "grasp_id",
    "status",
    "force_residual_initial",
    "force_residual_optimized",
    "moment_residual_initial",
    "moment_residual_optimized",
    "normal_force_initial",
    "normal_force_force_only",
    "normal_force_combined",
    "applied_force_combined",
    "held_initial",
    "held_force_only",
    "held_combined",
    "slip_combined",
    "q_msv_initial",
    "q_msv_optimized",
    "q_vew_initial",
    "q_vew_optimized",
    "q_gii_initial",
    "q_gii_optimized",
    "epsilon_initial",
    "epsilon_optimized",
    "centroid_distance_initial",
    "centroid_distance_optimized",
    "position_iterations",
    "time_position_opt_s",
    "time_force_opt_s",
    "time_total_s",
)


@dataclass
class PipelineConfig:
    """Settings of a pipeline run (the ``drake-grasp run`` flags plus the thesis constants).

    ``friction`` and ``torsional_friction`` are the thesis' (chapter 5: mu = 0.33, gamma =
    0.2); ``mass`` overrides the simulated object's (None: 2.0 kg cube, 1.0 kg prism);
    ``cone``/``edges`` select the force optimiser's friction model for the force columns (exact
    cones by default; ``edge_sweep`` adds the Table 4.1 columns ``normal_force_pyramid_s<k>``
    and ``normal_force_exact`` for the initial contacts). ``force_only_model`` picks the
    optimum that sets the force-only trial's squeeze: ``"pad"`` (the default,
    :func:`optimize_pad_forces`), ``"points"`` (:func:`optimize_point_forces`, a lower
    bound) or ``"soft_finger"`` (the thesis' one contact per finger; also used whenever no
    per-point contacts are known, e.g. contacts files). ``trial_options`` are extra
    :class:`~drake_grasp.sim.trial.GraspTrial` fields for every trial; ``regrasp_options``
    those of the regrasp, which only needs the contacts after the closing (no lift, no hold by
    default).
    """

    grasps: int = 20
    seed: int = 0
    object: str = "cube"
    out: str | None = "drake_grasp_results"
    workers: int | None = None
    resume: bool = False
    meshcat: bool = False
    contacts_file: str | None = None
    poses_file: str | None = None
    simulate: bool = True
    friction: float = FRICTION
    torsional_friction: float = TORSIONAL_FRICTION
    mass: float | None = None
    safety_margin: float = 0.08
    cone: str = "lorentz"
    edges: int = 32
    objective: str = "seed"
    edge_sweep: tuple[int, ...] = DEFAULT_EDGES
    position_controller: str = "switching"
    force_only_model: str = "pad"
    centre_on_com: bool = True
    position_options: dict = field(default_factory=dict)
    trial_options: dict = field(default_factory=dict)
    regrasp_options: dict = field(
        default_factory=lambda: {"lift_height": 0.0, "lift_duration": 0.01, "hold_duration": 0.0}
    )

    def __post_init__(self):
        choose(self.object, "object", OBJECTS)
        choose(self.cone, "cone", ("lorentz", "pyramid"))
        choose(self.force_only_model, "force_only_model", ("points", "pad", "soft_finger"))
        if self.contacts_file and self.poses_file:
            raise GraspInputError("give either contacts_file or poses_file, not both")


@dataclass
class GraspJob:
    """One unit of work: an initial pose (simulated or kinematic closing) or given contacts."""

    grasp_id: int | str
    pose: InitialPose | None = None
    contacts: InitialGrasp | None = None


# ----------------------------------------------------------------------------- objects


def make_shape(name: str):
    """The object's geometry for position optimisation (object frame O at its centre)."""
    from drake_grasp.geometry import shapes

    choose(name, "object", OBJECTS)
    if name == "cube":
        return shapes.Box(CUBE_EDGE)
    return shapes.ConvexPolyhedron.hexagonal_prism()


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = R_z(yaw) R_y(pitch) R_x(roll), Drake's RollPitchYaw convention."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def object_model(name: str) -> tuple[object, float, np.ndarray, float]:
    """(shape, mass [kg], R_WO at rest) of a simulated object: the geometry for position
    optimisation and the weight w_ext = [R_OW (0, 0, -m g); 0] for force optimisation. The
    mass and rest pose are the simulation's (:data:`drake_grasp.sim.trial.OBJECT_MASS`,
    :data:`drake_grasp.sim.scene.DEFAULT_OBJECT_POSES`): the hexagonal prism stands on its end
    (roll 90 degrees), so its weight is along -y of O. The last element is the object's
    default grasp yaw (:data:`drake_grasp.sim.trial.DEFAULT_GRASP_YAW`)."""
    from drake_grasp.sim.scene import DEFAULT_OBJECT_POSES
    from drake_grasp.sim.trial import DEFAULT_GRASP_YAW, OBJECT_MASS

    pose = DEFAULT_OBJECT_POSES[name]
    return (
        make_shape(name),
        float(OBJECT_MASS[name]),
        rotation_from_rpy(*pose[3:]),
        float(DEFAULT_GRASP_YAW[name]),
    )


# ----------------------------------------------------------------------------- per grasp


def _simulation_module():
    """``drake_grasp.sim.trial`` or the reason it is unavailable."""
    try:
        from drake_grasp.sim import trial as simulation
    except Exception as exc:  # any import failure: the run records it and goes on
        return None, f"simulation unavailable: {type(exc).__name__}: {exc}"
    return simulation, None


_OPTIMIZERS: dict = {}


def _force_optimizer(
    config: PipelineConfig,
    num_contacts: int,
    model: ContactModel = ContactModel.SOFT_FINGER,
    objective: str | None = None,
):
    """One :class:`GraspForceOptimizer` per (process, structure), built once, reused."""
    from drake_grasp.force.optimizer import GraspForceOptimizer

    objective = config.objective if objective is None else objective
    key = (num_contacts, model, config.cone, config.edges, objective)
    if key not in _OPTIMIZERS:
        _OPTIMIZERS[key] = GraspForceOptimizer(
            num_contacts, model=model, cone=config.cone, edges=config.edges, objective=objective
        )
    return _OPTIMIZERS[key]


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
        forces = np.asarray(finger.normal_forces, dtype=float)
        keep = forces > min_force
        if not np.any(keep):
            raise GraspInputError(
                f"finger {i} has no contact point with normal force > {min_force} N"
            )
        start = len(contacts)
        for p, n in zip(
            np.asarray(finger.positions, dtype=float)[keep],
            np.asarray(finger.normals, dtype=float)[keep],
        ):
            contacts.append(Contact(p, n / np.linalg.norm(n), ContactModel.POINT_WITH_FRICTION))
        slices.append(slice(start, len(contacts)))
    return Grasp(contacts, friction), slices


def optimize_pad_forces(
    points, external_wrench, config: PipelineConfig, edges: int = 32
) -> np.ndarray:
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
    from scipy.optimize import linprog

    from drake_grasp.mechanics.cones import pyramid_edges

    grasp, slices = point_contact_grasp(points, config.friction)
    num_points, num_fingers = grasp.num_contacts, len(slices)
    measured = np.concatenate(
        [
            np.asarray(f.normal_forces, dtype=float)[
                np.asarray(f.normal_forces) > POINT_FORCE_THRESHOLD
            ]
            for f in points
        ]
    )
    block = pyramid_edges(config.friction, edges)  # (3, s), normal first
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
    wrench = np.asarray(external_wrench, dtype=float)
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
    points, external_wrench, config: PipelineConfig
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
    grasp, slices = point_contact_grasp(points, config.friction)
    optimizer = _force_optimizer(
        config, grasp.num_contacts, ContactModel.POINT_WITH_FRICTION, "normal_sum"
    )
    solution = optimizer.solve(grasp, external_wrench)
    forces = np.asarray(solution.normal_forces, dtype=float)
    totals = np.array([forces[sl].sum() for sl in slices])
    return totals, solution, slices


def _grasp(positions, normals, config: PipelineConfig) -> Grasp:
    return Grasp.from_arrays(positions, normals, config.friction, config.torsional_friction)


def unit_residuals(positions, normals) -> tuple[float, float]:
    """(eps_f, eps_tau) of (3.1)-(3.4) for the given (measured) contacts, from
    :mod:`drake_grasp.mechanics.residuals`: eps_f = 0.5 |sum_i n_i|^2 and
    eps_tau = 0.5 |sum_i (p_i - c) x n_i|^2, c the contacts' centroid (the thesis' "contact
    centroid reference frame"). Measured normals are renormalised first."""
    from drake_grasp.mechanics import residuals

    n = np.asarray(normals, dtype=float)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return float(residuals.force_residual(n)), float(residuals.moment_residual(positions, n))


def centre_on_com(
    shape, positions, normals, tol: float = 1e-12, center_of_mass=(0.0, 0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Slide a two-finger UFE grasp across its faces so its axis passes through the COM.

    An EXTENSION of the thesis, not in it. The moment residual (3.3)-(3.4) is taken about the
    contacts' centroid, so unit frictionless equilibrium says nothing about where the grasp
    axis passes relative to the centre of mass: a UFE grasp 8 mm off the COM is as good as a
    centred one for the thesis' controllers and for the force optimiser, whose soft-finger
    model (4.22) lets each finger resist the weight's moment about the axis by torsion up to
    gamma f_n = 0.2 m x f_n. Real pads cannot (the simulated 2x2-sphere pad's torsional
    capacity is about mu x 11 mm, and it shares its friction between torsion and the
    tangential force), so such grasps slip at the optimiser's force. The step: with
    a = (p_0 - p_1)/|p_0 - p_1| and d = (p_0 + p_1)/2 - p_com, move both contacts by
    -(d - (d.a) a) and project them on the surface. Accepted only when both contacts keep
    their normals (same faces) and the unit residuals stay <= ``tol``; otherwise the grasp is
    returned unchanged. Returns (positions, normals, accepted).
    """
    p = np.asarray(positions, dtype=float)
    n = np.asarray(normals, dtype=float)
    if p.shape != (2, 3):
        return p, n, False
    axis = p[0] - p[1]
    length = float(np.linalg.norm(axis))
    if length < 1e-12:
        return p, n, False
    axis /= length
    d = 0.5 * (p[0] + p[1]) - np.asarray(center_of_mass, dtype=float)
    shift = d - float(d @ axis) * axis
    moved = np.asarray(shape.project(p - shift), dtype=float)
    moved_normals = np.asarray(shape.normal(moved), dtype=float)
    same_faces = np.allclose(moved_normals, n, atol=1e-9)
    eps_f, eps_tau = unit_residuals(moved, moved_normals)
    if same_faces and eps_f <= tol and eps_tau <= tol:
        return moved, moved_normals, True
    return p, n, False


def quality_columns(grasp: Grasp, suffix: str) -> dict:
    """Q_MSV, Q_VEW, Q_GII, epsilon (L1, 8 edges), centroid distance and force closure."""
    from drake_grasp.mechanics import quality

    return {
        f"q_msv_{suffix}": quality.minimum_singular_value(grasp),
        f"q_vew_{suffix}": quality.ellipsoid_volume(grasp),
        f"q_gii_{suffix}": quality.isotropy_index(grasp),
        f"epsilon_{suffix}": quality.epsilon_metric(grasp),
        f"centroid_distance_{suffix}": quality.centroid_distance(grasp),
        f"force_closure_{suffix}": bool(quality.is_force_closure(grasp)),
    }


def _contacts_columns(prefix: str, positions, normals) -> dict:
    row = {}
    for i, (p, n) in enumerate(zip(np.asarray(positions), np.asarray(normals))):
        for axis, value in zip("xyz", p):
            row[f"{prefix}_p{i}_{axis}"] = float(value)
        for axis, value in zip("xyz", n):
            row[f"{prefix}_n{i}_{axis}"] = float(value)
    return row


def _per_finger(prefix: str, forces) -> dict:
    forces = np.asarray(forces, dtype=float)
    row = {prefix: float(np.mean(forces)) if forces.size else math.nan}
    row.update({f"{prefix}_finger{i}": float(f) for i, f in enumerate(forces)})
    return row


def _trial(simulation, config: PipelineConfig, overrides: dict, **kwargs):
    options = {"object": config.object, **config.trial_options, **overrides, **kwargs}
    return simulation.run_grasp_trial(simulation.GraspTrial(**options))


def _trial_ok(result) -> bool:
    return getattr(result, "status", "ok") == "ok"


def process_grasp(job: GraspJob, config: PipelineConfig, replay_dir: str | None = None) -> dict:
    """Run the whole pipeline for one grasp and return its results row (plain numbers).

    Never raises for a physics or optimisation failure: the row's ``status`` names it."""
    start = time.perf_counter()
    cpu_start = time.process_time()
    row: dict = {"grasp_id": job.grasp_id, "status": "ok"}
    simulation, why_not = (None, "simulation disabled") if not config.simulate else (None, None)
    if config.simulate:
        simulation, why_not = _simulation_module()
    row["simulation_status"] = "ok" if simulation is not None else why_not
    stage = "initial grasp"
    try:
        shape, mass, R_WO, base_yaw = object_model(config.object)
        if config.mass is not None:
            mass = float(config.mass)
        wrench = gravity_wrench(mass, R_WO=R_WO)
        row["object"] = config.object
        # 1. initial grasp ---------------------------------------------------------------
        pose = job.pose
        if job.contacts is not None:
            initial = job.contacts
        elif simulation is not None:
            t0 = time.perf_counter()
            result = _trial(
                simulation,
                config,
                {},
                initial_gripper_pose=tuple(float(v) for v in pose.pose),
                squeeze_force=pose.squeeze_force,
                replay_path=None if replay_dir is None else str(Path(replay_dir) / "initial.html"),
            )
            row["time_trial_initial_s"] = time.perf_counter() - t0
            row["held_initial"] = bool(result.held)
            row["slip_initial"] = float(result.slip)
            row["real_time_rate_initial"] = float(getattr(result, "real_time_rate", math.nan))
            if not _trial_ok(result):
                raise RuntimeError(f"initial trial: {result.status}")
            initial = initial_grasp_from_trial(result, job.grasp_id, pose.pose)
        else:
            initial = closing_contacts(shape, pose, R_WO=R_WO, base_yaw=base_yaw)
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
        row["initial_source"] = initial.source
        row.update(_per_finger("normal_force_initial", initial.normal_forces))
        row.update(_contacts_columns("initial", initial.positions, initial.normals))
        initial_grasp = _grasp(initial.positions, initial.normals, config)

        # 2. residuals and quality before ------------------------------------------------
        stage = "residuals"
        eps_f, eps_tau = unit_residuals(initial.positions, initial.normals)
        row["force_residual_initial"] = eps_f
        row["moment_residual_initial"] = eps_tau
        stage = "quality (initial)"
        row.update(quality_columns(initial_grasp, "initial"))

        # 5a. force only: optimal forces on the initial contacts ----------------------------
        stage = "force optimisation (force only)"
        t0 = time.perf_counter()
        optimizer = _force_optimizer(config, initial_grasp.num_contacts)
        force_only = None
        try:
            force_only = optimizer.solve(initial_grasp, wrench)
            row["force_only_status"] = "ok"
            row.update(_per_finger("normal_force_force_only", force_only.normal_forces))
        except InfeasibleGraspError as exc:
            # A result, not a failure: no admissible forces on these contacts under the
            # contact model (the grasp may still be improved by moving the contacts).
            row["force_only_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
        row["time_force_opt_s"] = time.perf_counter() - t0
        # 5a'. force only under the per-point model (the forces the pads can deliver) ------
        stage = "force optimisation (force only, per point)"
        force_only_points = force_only_pad = None
        points = initial.hold_points if initial.hold_points is not None else initial.points
        if points is None:
            row["force_only_points_status"] = "no per-point contacts"
            row["force_only_pad_status"] = "no per-point contacts"
        else:
            row["points_source"] = "hold" if initial.hold_points is not None else "closing"
            for i, finger in enumerate(points):
                row[f"num_points_initial_finger{i}"] = int(
                    np.sum(np.asarray(finger.normal_forces) > POINT_FORCE_THRESHOLD)
                )
            t0 = time.perf_counter()
            try:
                force_only_points, _, _ = optimize_point_forces(points, wrench, config)
                row["force_only_points_status"] = "ok"
                row.update(_per_finger("normal_force_force_only_points", force_only_points))
            except InfeasibleGraspError as exc:
                row["force_only_points_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
            row["time_force_opt_points_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            try:
                force_only_pad = optimize_pad_forces(points, wrench, config)
                row["force_only_pad_status"] = "ok"
                row.update(_per_finger("normal_force_force_only_pad", force_only_pad))
            except InfeasibleGraspError as exc:
                row["force_only_pad_status"] = f"infeasible: {str(exc).splitlines()[0]}"[:200]
            row["time_force_opt_pad_s"] = time.perf_counter() - t0
        stage = "edge sweep"
        sweep = force_against_edges(
            initial_grasp, wrench, config.edge_sweep, objective=config.objective
        )
        for _, entry in sweep.iterrows():
            name = "exact" if entry["cone"] == "exact" else f"pyramid_s{int(entry['edges'])}"
            row[f"normal_force_{name}"] = float(entry["mean"])

        # 3. position optimisation --------------------------------------------------------
        stage = "position optimisation"
        from drake_grasp.position.controllers import optimize_contact_positions

        t0 = time.perf_counter()
        solution = optimize_contact_positions(
            shape,
            initial.positions,
            controller=config.position_controller,
            **config.position_options,
        )
        row["position_iterations"] = int(solution.iterations)
        row["position_converged"] = bool(solution.converged)
        positions, normals = np.asarray(solution.positions), np.asarray(solution.normals)
        row.update(_contacts_columns("ufe", positions, normals))
        row["centred"] = False
        if config.centre_on_com:
            positions, normals, row["centred"] = centre_on_com(
                shape, positions, normals, tol=max(1e-12, 10 * float(solution.moment_residual))
            )
        row["time_position_opt_s"] = time.perf_counter() - t0
        eps_f, eps_tau = unit_residuals(positions, normals)
        row["force_residual_optimized"] = eps_f
        row["moment_residual_optimized"] = eps_tau
        row.update(_contacts_columns("optimized", positions, normals))
        optimized_grasp = _grasp(positions, normals, config)
        stage = "quality (optimized)"
        row.update(quality_columns(optimized_grasp, "optimized"))

        # 4. regrasp at the optimised contacts --------------------------------------------
        stage = "regrasp"
        targets = np.asarray(positions, dtype=float)
        squeeze = float(pose.squeeze_force) if pose is not None else 100.0
        if simulation is not None:
            t0 = time.perf_counter()
            regrasp = _trial(
                simulation,
                config,
                config.regrasp_options,
                contact_targets=targets,
                squeeze_force=squeeze,
            )
            row["time_trial_regrasp_s"] = time.perf_counter() - t0
            row["held_regrasp"] = bool(regrasp.held)
            if not _trial_ok(regrasp):
                raise RuntimeError(f"regrasp trial: {regrasp.status}")
            regrasped = initial_grasp_from_trial(regrasp, job.grasp_id)
        else:
            regrasped = InitialGrasp(
                job.grasp_id, targets, np.asarray(normals), np.full(len(targets), squeeze)
            )
        row.update(_contacts_columns("regrasp", regrasped.positions, regrasped.normals))
        combined_grasp = _grasp(regrasped.positions, regrasped.normals, config)

        # 5b. combined: optimal forces on the regrasped contacts --------------------------
        stage = "force optimisation (combined)"
        combined = optimizer.solve(combined_grasp, wrench)
        row.update(_per_finger("normal_force_combined", combined.normal_forces))

        # 6. validation trials ------------------------------------------------------------
        margin = 1.0 + float(config.safety_margin)
        # the force-only trial is driven by the per-point optimum when the per-point contacts
        # are known (config.force_only_model = "points"), else by the soft-finger one
        force_only_squeeze = None
        if config.force_only_model == "points" and points is not None:
            row["force_only_model"] = "points"
            if force_only_points is not None:
                force_only_squeeze = float(np.max(force_only_points))
        elif config.force_only_model == "pad" and points is not None:
            row["force_only_model"] = "pad"
            if force_only_pad is not None:
                force_only_squeeze = float(np.max(force_only_pad))
        else:
            row["force_only_model"] = "soft_finger"
            if force_only is not None:
                force_only_squeeze = float(np.max(force_only.normal_forces))
        if force_only_squeeze is not None:
            row["squeeze_force_only"] = force_only_squeeze * margin
        row["squeeze_combined"] = float(np.max(combined.normal_forces)) * margin
        if simulation is not None:
            stage = "validation (force only)"
            if pose is not None and force_only_squeeze is not None:
                t0 = time.perf_counter()
                result = _trial(
                    simulation,
                    config,
                    {},
                    initial_gripper_pose=tuple(float(v) for v in pose.pose),
                    squeeze_force=row["squeeze_force_only"],
                )
                row["time_trial_force_only_s"] = time.perf_counter() - t0
                row["held_force_only"] = bool(result.held)
                row["slip_force_only"] = float(result.slip)
                if not _trial_ok(result):
                    raise RuntimeError(f"force-only trial: {result.status}")
            stage = "validation (combined)"
            t0 = time.perf_counter()
            result = _trial(
                simulation,
                config,
                {},
                contact_targets=targets,
                squeeze_force=row["squeeze_combined"],
                replay_path=None if replay_dir is None else str(Path(replay_dir) / "combined.html"),
            )
            row["time_trial_combined_s"] = time.perf_counter() - t0
            row["held_combined"] = bool(result.held)
            row["slip_combined"] = float(result.slip)
            row["real_time_rate_combined"] = float(getattr(result, "real_time_rate", math.nan))
            measured = getattr(result, "normal_forces", None)
            if measured is not None and len(np.atleast_1d(measured)):
                row["applied_force_combined"] = float(np.mean(measured))
            if not _trial_ok(result):
                raise RuntimeError(f"combined trial: {result.status}")
        else:
            row["applied_force_combined"] = row["squeeze_combined"]
    except Exception as exc:  # a failing grasp becomes a row; the batch goes on
        message = str(exc).splitlines()[0] if str(exc) else ""
        row["status"] = f"{stage} failed: {type(exc).__name__}: {message}"[:300]
        row["traceback"] = traceback.format_exc(limit=4)[-2000:]
    row["time_total_s"] = time.perf_counter() - start
    row["cpu_time_s"] = time.process_time() - cpu_start
    return row


def _worker(args) -> dict:
    job, config, replay_dir = args
    return process_grasp(job, config, replay_dir)


# ----------------------------------------------------------------------------- batch


def build_jobs(config: PipelineConfig) -> list[GraspJob]:
    """The grasps of a run: from ``contacts_file``, ``poses_file`` or the stand-in sampler."""
    if config.contacts_file:
        return [GraspJob(g.grasp_id, contacts=g) for g in load_contacts(config.contacts_file)]
    if config.poses_file:
        return [GraspJob(p.grasp_id, pose=p) for p in load_gripper_poses(config.poses_file)]
    _, _, R_WO, base_yaw = object_model(config.object)
    return [
        GraspJob(p.grasp_id, pose=sampled_pose_in_object_frame(p, R_WO, base_yaw))
        for p in sample_initial_poses(config.grasps, config.seed)
    ]


def sampled_pose_in_object_frame(pose: InitialPose, R_WO, base_yaw: float) -> InitialPose:
    """Map a stand-in pose, whose offsets are drawn in the grasp's frame (x along the face,
    horizontal and across the closing axis; z the height), into the object frame O at rest:
    p_O = R_OW R_z(yaw_O + base_yaw) [dx, 0, dz]. For the upright cube this is the identity;
    for the prism standing on its end the height error becomes O's y."""
    R = np.asarray(R_WO, dtype=float)
    yaw = float(base_yaw) + math.atan2(R[1, 0], R[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    offset_W = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.asarray(pose.pose[:3])
    offset_O = R.T @ offset_W
    return InitialPose(pose.grasp_id, np.append(offset_O, pose.pose[3]), pose.squeeze_force)


def results_frame(rows: list[dict]) -> pd.DataFrame:
    """Rows -> DataFrame with :data:`RESULT_COLUMNS` first (missing ones as NaN)."""
    frame = pd.DataFrame(rows)
    for column in RESULT_COLUMNS:
        if column not in frame.columns:
            frame[column] = np.nan
    extra = [c for c in frame.columns if c not in RESULT_COLUMNS]
    return frame[list(RESULT_COLUMNS) + extra]


def _default_workers() -> int:
    return max(1, min(4, os.cpu_count() or 1))


def run_jobs(
    jobs: list[GraspJob],
    config: PipelineConfig,
    workers: int | None = None,
    progress: bool = False,
    replay_dir: str | None = None,
) -> list[dict]:
    """Process ``jobs`` (in worker processes from a spawn context when ``workers > 1``) and
    return the rows in job order. ``replay_dir`` records the first job's trials."""
    workers = _default_workers() if workers is None else int(workers)
    tasks = [(job, config, replay_dir if i == 0 else None) for i, job in enumerate(jobs)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc="grasps", unit="grasp")
    rows: list[dict | None] = [None] * len(tasks)
    try:
        if workers <= 1 or len(tasks) <= 1:
            for i, task in enumerate(tasks):
                rows[i] = _worker(task)
                if bar is not None:
                    bar.update(1)
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
                futures = {pool.submit(_worker, task): i for i, task in enumerate(tasks)}
                for future in as_completed(futures):
                    i = futures[future]
                    try:
                        rows[i] = future.result()
                    except Exception as exc:  # a dead worker: record it, go on
                        rows[i] = {
                            "grasp_id": tasks[i][0].grasp_id,
                            "status": f"worker failed: {type(exc).__name__}: {exc}"[:300],
                        }
                    if bar is not None:
                        bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return [row for row in rows if row is not None]


def _write_replay_index(out: Path, replay_dir: Path) -> Path | None:
    recordings = [
        p for p in (replay_dir / "initial.html", replay_dir / "combined.html") if p.exists()
    ]
    if not recordings:
        return None
    frames = "\n".join(
        f'<div><h2>{p.stem}</h2><iframe src="{p.relative_to(out).as_posix()}" width="100%" '
        f'height="600"></iframe></div>'
        for p in recordings
    )
    index = out / "replay.html"
    index.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>drake-grasp replay</title>"
        "</head><body><h1>One grasp before (initial) and after (combined) optimisation"
        f"</h1>{frames}</body></html>\n"
    )
    return index


def run_pipeline(config: PipelineConfig, progress: bool = False) -> pd.DataFrame:
    """Run a batch and (if ``config.out``) write ``results.parquet``, ``results.csv``,
    ``summary.md``, ``figures/`` and ``replay.html`` there. With ``config.resume`` the grasps
    whose ``grasp_id`` is already in ``out/results.parquet`` are skipped and the table grows.
    """
    jobs = build_jobs(config)
    out = Path(config.out) if config.out else None
    previous = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        table = out / "results.parquet"
        if config.resume and table.exists():
            previous = pd.read_parquet(table)
            done = set(previous["grasp_id"].tolist())
            jobs = [job for job in jobs if job.grasp_id not in done]
    replay_dir = None
    if out is not None and config.simulate and (previous is None or not len(previous)):
        replay_dir = out / "replay"
        replay_dir.mkdir(exist_ok=True)
    rows = run_jobs(
        jobs, config, config.workers, progress, None if replay_dir is None else str(replay_dir)
    )
    frame = results_frame(rows)
    if previous is not None:
        frame = (
            results_frame(previous.to_dict("records") + frame.to_dict("records"))
            if len(frame)
            else previous
        )
    if out is not None:
        frame.to_parquet(out / "results.parquet", index=False)
        frame.to_csv(out / "results.csv", index=False)
        table41 = None
        ok = frame[frame["status"] == "ok"]
        if len(ok):
            table41 = table41_from_row(ok.iloc[0], config)
        write_report(frame, out, table41, title=f"drake-grasp run ({config.object})")
        if replay_dir is not None:
            _write_replay_index(out, replay_dir)
        (out / "config.txt").write_text(
            "\n".join(f"{k} = {v!r}" for k, v in asdict(config).items()) + "\n"
        )
    return frame


def table41_from_row(row, config: PipelineConfig) -> pd.DataFrame:
    """Table 4.1 for one results row: normal force against s on its initial contacts."""
    n = sum(1 for key in row.index if key.startswith("initial_p") and key.endswith("_x"))
    positions = [[row[f"initial_p{i}_{a}"] for a in "xyz"] for i in range(n)]
    normals = [[row[f"initial_n{i}_{a}"] for a in "xyz"] for i in range(n)]
    grasp = _grasp(positions, normals, config)
    _, mass, R_WO, _ = object_model(config.object)
    mass = mass if config.mass is None else float(config.mass)
    return force_against_edges(
        grasp, gravity_wrench(mass, R_WO=R_WO), config.edge_sweep, objective=config.objective
    )


# ----------------------------------------------------------------------------- demo


def demo_grasps() -> dict[str, Grasp]:
    """The demo's two thesis-cube grasps (edge 0.05 m, mu = 0.33, gamma = 0.2, soft fingers).

    * ``centred``: the fingertips at the centres of the +-y faces;
    * ``offset``: a closing 8 mm off-centre along x, 5 mm high and yawed by 10 degrees (the
      kinematic closing of :func:`drake_grasp.initial.standin.closing_contacts`), so the two
      contacts are not opposite each other and friction must also resist the normal forces'
      moment about z.
    """
    from drake_grasp.geometry.shapes import Box

    half = CUBE_EDGE / 2
    centred = _grasp([[0, half, 0], [0, -half, 0]], [[0, 1, 0], [0, -1, 0]], PipelineConfig())
    pose = InitialPose("offset", np.array([0.008, 0.0, 0.005, math.radians(10.0)]), 100.0)
    offset = closing_contacts(Box(CUBE_EDGE), pose)
    return {
        "centred": centred,
        "offset": _grasp(offset.positions, offset.normals, PipelineConfig()),
    }


def demo_tables(objective: str = "seed") -> str:
    """The text ``drake-grasp demo`` prints: optimal forces for the centred and the offset
    cube grasp under the cube's weight (2.0 kg), the closed-form m g / (2 mu) for the centred
    one, and the Table 4.1 analogue (normal force against s, plus the exact cone) for both."""
    from drake_grasp.force.optimizer import optimize_grasp_forces

    wrench = gravity_wrench(CUBE_MASS)
    lines = [
        "drake-grasp demo: the thesis cube (edge 0.05 m, 2.0 kg, mu = 0.33, gamma = 0.2),",
        f"two soft fingers, exact friction cones, objective {objective!r}.",
        "",
    ]
    grasps = demo_grasps()
    for name, grasp in grasps.items():
        solution = optimize_grasp_forces(grasp, wrench, objective=objective)
        lines.append(f"{name} grasp:")
        for i, (p, f) in enumerate(zip(grasp.positions, solution.forces)):
            components = ", ".join(f"{v:8.3f}" for v in f)
            lines.append(
                f"  finger {i} at p_OC = ({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}) m: "
                f"[f_n, f_t1, f_t2, tau_n] = [{components}]"
            )
        lines.append(f"  solve time {solution.solve_time_s * 1e3:.2f} ms ({solution.solver_name})")
        if name == "centred":
            bound = CUBE_MASS * 9.81 / (2 * FRICTION)
            lines.append(f"  closed form m g / (2 mu) = {bound:.3f} N per finger")
        lines.append("")
    for name, grasp in grasps.items():
        table = force_against_edges(grasp, wrench, objective=objective)
        table = table.rename(columns={"cone": "s"}).drop(columns=["edges"])
        lines += [f"Table 4.1 analogue, {name} grasp: normal force [N] against s", ""]
        lines += [markdown_table(table), ""]
    return "\n".join(lines)
