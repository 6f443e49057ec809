"""Allegro grasp trials: IK pre-grasp, close onto the contacts, apply the fingertip forces,
lift, hold (docs/allegro.md).

:func:`run_allegro_trial` takes an :class:`AllegroTrial` (the object, the contact fingers,
the contact targets p_OC_i in the object frame O, and either given per-finger forces or the
force optimiser's) and returns an :class:`AllegroTrialResult` whose fields mean what
:class:`drake_grasp.sim.trial.TrialResult`'s of the same name mean.

Phases (times in seconds of simulated time):

1. ``settle``: the hand stands in its pre-grasp configuration (fingertip spheres
   ``pregrasp_clearance`` outside the contacts along the normals, collision-free by at least
   1 mm: IK with a minimum-distance constraint) while the object settles on the table.
2. ``close``: the posture target moves (cubic, in 70 % of ``close_duration``) to the contact
   configuration (finger-only IK, palm fixed: every sphere touching its contact point) while
   a ``touch_force`` along -n ramps up, so that every fingertip meets the surface; at the end
   of the closing the forces are re-optimised with the measured contacts if every finger
   touches (``replan``).
3. ``squeeze``: the fingertip forces ramp from 0 to the command f_i (in W, the forces the
   fingers apply to the object at rest).
4. ``lift``: the palm rises ``lift_height`` (cubic, ``lift_duration``); ``hold``: it stays.

Forces. ``force_mode="optimized"``: the force optimiser (point contact with friction, exact
Lorentz cones, objective "l2") for the object's weight wrench ``G f = -w``, planned with the
friction reduced to mu / (1 + margin) so the command lies strictly inside the true cones (the
optimum with mu itself lies on their boundary). ``force_mode="squeeze"``: the initial grasp,
normal forces only, in the internal-force pattern closest to equal forces (the projection of
(1, ..., 1) on the null space of the normal forces' grasp matrix) scaled so that the largest
is ``squeeze_force``; the weight is then carried by friction the fingertip impedance calls
up. ``force_scale`` multiplies either command (the bracket: too little force drops).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from pydrake.trajectories import PiecewisePolynomial

from drake_grasp._validation import as_finite_array, as_nonnegative_float, as_positive_float, choose
from drake_grasp.errors import GraspInputError
from drake_grasp.hands.allegro import DEFAULT_FINGERS, AllegroHand
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.sim.allegro_scene import build_allegro_scene
from drake_grasp.sim.fingertip_ik import (
    contact_sphere_targets,
    nominal_hand_posture,
    palm_transform,
    solve_fingertip_ik,
    top_grasp_palm_guess,
)
from drake_grasp.sim.object_spec import ObjectSpec

#: Collision margin of the pre-grasp IK [m]: every unfiltered pair at least this far apart.
PREGRASP_MIN_DISTANCE = 0.001


@dataclass
class AllegroTrial(ObjectSpec):
    """One Allegro trial (the object, its overrides and the hand: the
    :class:`~drake_grasp.sim.object_spec.ObjectSpec` fields; ``hand`` a fingertip hand).
    ``contact_positions`` p_OC_i (n x 3, in O, one per finger of ``fingers``, thumb first by
    default); ``contact_normals`` the object's outward normals
    there (default: the object shape's normals). ``contact_forces`` optional per-finger
    components [f_n, f_t1, f_t2] in each contact's frame (drake_grasp.Contact) to apply as
    they are; None computes them (``force_mode``)."""

    hand: str = AllegroHand.name
    fingers: tuple = DEFAULT_FINGERS
    contact_positions: list | None = None
    contact_normals: list | None = None
    contact_forces: list | None = None
    force_mode: str = "optimized"
    #: m: forces planned with mu / (1 + m) (the hand's ``friction_margin`` in the pipeline).
    margin: float = 0.15
    #: The force optimiser's objective for ``force_mode="optimized"`` ("l2": least squares).
    objective: str = "l2"
    squeeze_force: float = 8.0
    force_scale: float = 1.0
    #: Force along -n during the closing [N], so that every fingertip touches.
    touch_force: float = 0.5
    #: Re-optimise the forces with the contacts measured at the end of the closing.
    replan: bool = True
    pregrasp_clearance: float = 0.01
    ik_tolerance: float = 1e-3
    settle_duration: float = 0.1
    close_duration: float = 0.4
    squeeze_duration: float = 0.4
    lift_height: float = 0.10
    lift_duration: float = 1.5
    hold_duration: float = 1.0
    held_tolerance: float = 0.02
    time_step: float = 1e-3
    log_period: float = 0.02
    controller_options: dict = field(default_factory=dict)

    def validated(self) -> AllegroTrial:
        """Return self after checking every field (GraspInputError names the bad value)."""
        from drake_grasp.hands import load_hand

        if load_hand(self.hand).drive != "fingertips":
            raise GraspInputError(f"an AllegroTrial needs a fingertip hand, not {self.hand!r}")
        choose(self.force_mode, "force_mode", {"optimized", "squeeze"})
        if self.contact_positions is None:
            raise GraspInputError("contact_positions is required (n x 3 in the object frame)")
        if len(self.contact_positions) != len(self.fingers):
            raise GraspInputError(
                f"{len(self.contact_positions)} contact positions for {len(self.fingers)} "
                f"fingers {tuple(self.fingers)}"
            )
        for name in ("margin", "force_scale", "pregrasp_clearance", "touch_force",
                     "settle_duration", "hold_duration", "held_tolerance"):  # fmt: skip
            as_nonnegative_float(getattr(self, name), name)
        for name in ("squeeze_force", "ik_tolerance", "close_duration", "squeeze_duration",
                     "lift_height", "lift_duration", "time_step", "log_period"):  # fmt: skip
            as_positive_float(getattr(self, name), name)
        return self


@dataclass
class AllegroTrialResult:
    """Outcome of :func:`run_allegro_trial` (names as in sim.trial.TrialResult).

    ``normal_forces`` per finger (mean over the last 0.2 s, FingerContactSensor),
    ``commanded_forces`` the commanded normal components, ``commanded_wrench_forces`` the
    commanded f_i in W (n x 3); ``torque_limit_binding`` whether any joint torque was clipped
    at its limit after the squeeze started, ``binding_joints`` which; ``ik_errors`` the
    fingertip-centre errors [m] of the pre-grasp and contact IK."""

    held: bool
    slip: float
    contacts: list
    normal_forces: np.ndarray
    commanded_forces: np.ndarray
    commanded_wrench_forces: np.ndarray
    torque_limit_binding: bool
    binding_joints: list
    real_time_rate: float
    cpu_real_time_rate: float
    wall_time_s: float
    simulated_time_s: float
    lift: float
    status: str
    logs: pd.DataFrame
    ik_errors: dict = field(default_factory=dict)
    replanned: bool = False


def allegro_contacts(grasp_object, positions, normals=None) -> list[Contact]:
    """Point-with-friction contacts at ``positions`` (n x 3 in O), normals from the shape if
    not given."""
    p = as_finite_array(positions, "contact_positions")
    if p.ndim != 2 or p.shape[1] != 3:
        raise GraspInputError(f"contact_positions must be n x 3, got shape {p.shape}")
    n = grasp_object.shape.normal(p) if normals is None else normals
    n = as_finite_array(n, "contact_normals", p.shape)
    return [Contact(pi, ni, ContactModel.POINT_WITH_FRICTION) for pi, ni in zip(p, n)]


def pinch_contact_positions(
    grasp_object, spread: float = 0.012, angles: int = 12, offset_O=(0.0, 0.0, 0.0), yaw=0.0
) -> np.ndarray:
    """A stand-in three-contact pinch (3 x 3 in O, thumb first): the horizontal direction d
    (in W at rest) across which the object is thinnest through its centre of mass (``angles``
    candidates over 180 degrees, the first of equals from d = -y_W), turned by ``yaw`` [rad]
    about W's z; the pinch centre c = the centre of mass + ``offset_O``; the thumb where the
    ray from c along d leaves the object, the two fingers where the rays from c +- ``spread``
    along the horizontal a = z_W x d leave along -d (the virtual finger's split,
    :func:`~drake_grasp.position.virtual_finger.split_virtual_finger`)."""
    from drake_grasp.geometry.rays import exit_distance
    from drake_grasp.geometry.transforms import rotation_z
    from drake_grasp.position.virtual_finger import split_virtual_finger

    shape, com = grasp_object.shape, np.asarray(grasp_object.center_of_mass, dtype=float)
    R_OW = grasp_object.rest_rotation.T
    best = None
    for k in range(angles):
        phi = -0.5 * np.pi + np.pi * k / angles
        d_W = rotation_z(phi)[:, 0]
        width = exit_distance(shape, com, R_OW @ d_W) + exit_distance(shape, com, -R_OW @ d_W)
        if best is None or width < best[0] - 1e-9:
            best = (width, phi)
    phi = best[1] + float(yaw)
    d = R_OW @ rotation_z(phi)[:, 0]
    centre = com + as_finite_array(offset_O, "offset_O", (3,))
    thumb = centre + exit_distance(shape, centre, d) * d
    virtual = centre + exit_distance(shape, centre, -d) * -d
    spread = as_positive_float(spread, "spread")
    fingers = split_virtual_finger(shape, thumb, virtual, R_OW[:, 2], spread)
    return np.array([thumb, *fingers])


def optimized_forces(
    grasp_object, contacts, margin: float = 0.15, objective: str = "l2"
) -> np.ndarray:
    """Per-contact components [f_n, f_t1, f_t2] (n x 3) for the weight wrench, planned with
    mu / (1 + margin) (module docstring), minimising ``objective`` (the force optimiser's).
    Raises InfeasibleGraspError if none exist."""
    from drake_grasp.force.optimizer import optimize_grasp_forces

    mu = grasp_object.friction / (1.0 + as_nonnegative_float(margin, "margin"))
    grasp = Grasp(contacts, mu, center_of_mass=grasp_object.center_of_mass)
    solution = optimize_grasp_forces(grasp, grasp_object.weight_wrench(), objective=objective)
    return np.array([np.asarray(f, dtype=float) for f in solution.forces])


def squeeze_forces(grasp_object, contacts, squeeze_force: float) -> np.ndarray:
    """Normal-only components (n x 3) of the initial squeeze, for a thumb (contact 0) opposed
    by the other fingers: equal finger forces lambda_f, the thumb's lambda_t balancing them
    along the grip axis u (thumb contact to the fingers' centroid),
    lambda_t |n_0 . u| = lambda_f sum_i |n_i . u| (for a thumb against two fingers on parallel
    faces the exact internal force (1, 1/2, 1/2)); scaled so that the largest force is
    ``squeeze_force``. GraspInputError unless every normal has a component along u."""
    del grasp_object  # the pattern depends on the contacts only
    p = np.array([c.position for c in contacts])
    normals = np.array([c.normal for c in contacts])
    u = p[1:].mean(axis=0) - p[0]
    u /= max(np.linalg.norm(u), 1e-300)
    along = np.abs(normals @ u)
    if len(contacts) < 2 or np.any(along < 0.1):
        raise GraspInputError(f"the contact normals do not oppose along the grip axis: {along}")
    pattern = np.ones(len(contacts))
    pattern[0] = along[1:].sum() / along[0]
    f_n = as_positive_float(squeeze_force, "squeeze_force") * pattern / pattern.max()
    return np.column_stack([f_n, np.zeros((len(contacts), 2))])


def _set_forces(scene, touch, command, times) -> None:
    """Forces: 0 until t_close, ramp to ``touch`` (W) by t_squeeze, ramp to ``command`` over
    half the squeeze, then held."""
    t_close, t_squeeze, squeeze_duration, t_end = times
    zero = np.zeros_like(command)
    scene.force_source.UpdateTrajectory(
        PiecewisePolynomial.FirstOrderHold(
            [0.0, t_close, t_squeeze, t_squeeze + 0.5 * squeeze_duration, t_end],
            np.column_stack([zero, zero, touch, command, command]),
        )
    )


def _cubic(times, values):
    return PiecewisePolynomial.CubicShapePreserving(
        np.asarray(times, float), np.column_stack(values), zero_end_point_derivatives=True
    )


def run_allegro_trial(trial: AllegroTrial) -> AllegroTrialResult:
    """Run one trial (module docstring); physics failures end it with a failure ``status``."""
    wall_start = time.perf_counter()
    grasp_object = trial.validated().grasp_object()
    contacts = allegro_contacts(grasp_object, trial.contact_positions, trial.contact_normals)
    if trial.contact_forces is not None:
        components = as_finite_array(trial.contact_forces, "contact_forces", (len(contacts), 3))
    elif trial.force_mode == "optimized":
        components = optimized_forces(grasp_object, contacts, trial.margin, trial.objective)
    else:
        components = squeeze_forces(grasp_object, contacts, trial.squeeze_force)
    components = components * trial.force_scale

    scene = build_allegro_scene(
        grasp_object,
        fingers=trial.fingers,
        time_step=trial.time_step,
        controller_options=trial.controller_options,
    )
    plant = scene.plant
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(scene.diagram)
    root = simulator.get_mutable_context()
    scene.apply_parameters(root)
    pctx = plant.GetMyMutableContextFromRoot(root)
    X_WO = plant.EvalBodyPoseInWorld(pctx, scene.object_body)
    R_WO = X_WO.rotation().matrix()
    p_W = np.array([X_WO @ c.position for c in contacts])
    n_W = np.array([R_WO @ c.normal for c in contacts])
    f_W = np.array([R_WO @ (c.rotation @ f) for c, f in zip(contacts, components)])
    radius = scene.fingers[0].tip_radius

    thumb_first = p_W[0] if scene.fingers[0].name == "thumb" else p_W.mean(0)
    axis = p_W[1:].mean(0) - thumb_first if len(p_W) > 1 else -n_W[0]
    q = plant.GetPositions(pctx)
    q[:6] = top_grasp_palm_guess(X_WO.translation(), axis)
    q[scene.hand_q_indices] = nominal_hand_posture(scene.hand)
    pre_targets = contact_sphere_targets(p_W, n_W, radius, trial.pregrasp_clearance)
    # Two stages: reach the targets, then from there add the collision constraint (SNOPT
    # fails more often with the non-smooth distance constraint from the heuristic guess).
    reach = solve_fingertip_ik(scene, root, pre_targets, q_guess=q, tolerance=trial.ik_tolerance)
    pre = solve_fingertip_ik(
        scene,
        root,
        pre_targets,
        q_guess=reach.q,
        tolerance=trial.ik_tolerance,
        min_distance=PREGRASP_MIN_DISTANCE,
    )
    contact_targets = contact_sphere_targets(p_W, n_W, radius)
    grasp = solve_fingertip_ik(
        scene,
        root,
        contact_targets,
        q_guess=pre.q,
        palm_positions=pre.q_palm,
        tolerance=trial.ik_tolerance,
    )
    if pre.success and not grasp.success:
        # The fingers cannot close from that palm pose (a thumb 2 mm short, seen on a cube
        # pinch yawed 12 degrees): choose the palm for the contacts, then back off from it.
        grasp = solve_fingertip_ik(
            scene, root, contact_targets, q_guess=pre.q, tolerance=trial.ik_tolerance
        )
        pre = solve_fingertip_ik(
            scene,
            root,
            pre_targets,
            q_guess=grasp.q,
            palm_positions=grasp.q_palm,
            tolerance=trial.ik_tolerance,
            min_distance=PREGRASP_MIN_DISTANCE,
        )
    ik_errors = {"pregrasp": pre.tip_errors, "contact": grasp.tip_errors}
    if not (pre.success and grasp.success):
        empty = np.full(len(contacts), np.nan)
        return AllegroTrialResult(
            held=False,
            slip=float("nan"),
            contacts=[],
            normal_forces=empty,
            commanded_forces=components[:, 0].copy(),
            commanded_wrench_forces=f_W,
            torque_limit_binding=False,
            binding_joints=[],
            real_time_rate=float("nan"),
            cpu_real_time_rate=float("nan"),
            wall_time_s=time.perf_counter() - wall_start,
            simulated_time_s=0.0,
            lift=float("nan"),
            status=f"ik failed: pregrasp {pre.tip_errors} contact {grasp.tip_errors} m",
            logs=pd.DataFrame(),
            ik_errors=ik_errors,
        )

    # The contact points, fixed in the distal bodies: p_BC = X_WB(q_contact)^-1 p_WC.
    ik_ctx = plant.CreateDefaultContext()
    plant.SetPositions(ik_ctx, grasp.q)
    points_B = [
        plant.EvalBodyPoseInWorld(ik_ctx, plant.GetBodyByName(finger.body)).inverse() @ p
        for finger, p in zip(scene.fingers, p_W)
    ]
    controller_ctx = scene.controller.GetMyMutableContextFromRoot(root)
    scene.controller.set_contact_points(controller_ctx, points_B)

    t_close = trial.settle_duration
    t_squeeze = t_close + trial.close_duration
    t_reach = t_close + 0.7 * trial.close_duration  # then 30 % of the closing to touch
    t_lift = t_squeeze + trial.squeeze_duration
    t_hold = t_lift + trial.lift_duration
    t_end = t_hold + trial.hold_duration
    palm_up = pre.q_palm + np.array([0, 0, trial.lift_height, 0, 0, 0])
    scene.palm_source.UpdateTrajectory(
        _cubic([0.0, t_lift, t_hold, t_end], [pre.q_palm, pre.q_palm, palm_up, palm_up])
    )
    scene.posture_source.UpdateTrajectory(
        _cubic([0.0, t_close, t_reach, t_end], [pre.q_hand, pre.q_hand, grasp.q_hand, grasp.q_hand])
    )
    touch = (-trial.touch_force * n_W).reshape(-1)
    _set_forces(scene, touch, f_W.reshape(-1), (t_close, t_squeeze, trial.squeeze_duration, t_end))
    plant.SetPositions(pctx, pre.q)

    replan = None
    if trial.force_mode == "optimized" and trial.contact_forces is None and trial.replan:

        def replan(readings, f_old, components_old):
            """Re-optimise with the measured contacts (positions, normals in O) once every
            finger touches; keep the planned forces otherwise."""
            if not all(r.in_contact for r in readings):
                return f_old, components_old, False
            measured = [r.to_contact(ContactModel.POINT_WITH_FRICTION) for r in readings]
            new = optimized_forces(grasp_object, measured, trial.margin, trial.objective)
            new = new * trial.force_scale
            X = plant.EvalBodyPoseInWorld(pctx, scene.object_body).rotation().matrix()
            f_new = np.array([X @ (c.rotation @ f) for c, f in zip(measured, new)])
            _set_forces(scene, touch, f_new.reshape(-1),
                        (t_close, t_squeeze, trial.squeeze_duration, t_end))  # fmt: skip
            return f_new, new, True

    return _simulate(trial, scene, simulator, root, contacts, f_W, components, ik_errors,
                     (t_close, t_squeeze, t_lift, t_hold, t_end), wall_start, replan)  # fmt: skip


def _simulate(
    trial, scene, simulator, root, contacts, f_W, components, ik_errors, times, wall_start, replan
):
    plant, hand = scene.plant, scene.hand
    pctx = plant.GetMyMutableContextFromRoot(root)
    sensor_ctx = scene.sensor.GetMyContextFromRoot(root)
    controller_ctx = scene.controller.GetMyContextFromRoot(root)
    forces_port = scene.sensor.GetOutputPort("finger_normal_forces")
    binding_port = scene.controller.GetOutputPort("torque_limit_binding")
    t_close, t_squeeze, t_lift, t_hold, t_end = times
    z0 = float(plant.EvalBodyPoseInWorld(pctx, scene.object_body).translation()[2])
    rows, binding = [], np.zeros(len(hand.joint_names), dtype=bool)
    status, sim_wall, sim_cpu, hold_start, hold_end, contacts_out = "ok", 0.0, 0.0, None, None, []
    replanned = False

    def p_MO():
        q_palm = plant.GetPositions(pctx)[:6]
        X_WO = plant.EvalBodyPoseInWorld(pctx, scene.object_body)
        return palm_transform(q_palm).inverse() @ X_WO.translation()

    simulator.Initialize()
    t = 0.0
    try:
        while t < t_end - 1e-9:
            t_next = min(t + trial.log_period, t_end)
            wall, cpu = time.perf_counter(), time.process_time()
            simulator.AdvanceTo(t_next)
            sim_wall += time.perf_counter() - wall
            sim_cpu += time.process_time() - cpu
            t = t_next
            state = plant.GetPositionsAndVelocities(pctx)
            if not np.all(np.isfinite(state)):
                raise RuntimeError(f"diverged: non-finite state at t={t:.3f} s")
            forces = np.asarray(forces_port.Eval(sensor_ctx), dtype=float)
            if t > t_squeeze:
                binding |= np.asarray(binding_port.Eval(controller_ctx)) > 0.5
            phase = ("settle", "close", "squeeze", "lift", "hold")[
                int(np.searchsorted([t_close, t_squeeze, t_lift, t_hold], t - 1e-9))
            ]
            z = float(plant.EvalBodyPoseInWorld(pctx, scene.object_body).translation()[2])
            rows.append({"time": t, "phase": phase, "object_z": z,
                         **{f"normal_force_{i}": f for i, f in enumerate(forces)}})  # fmt: skip
            if abs(t - t_squeeze) < 1e-9 and replan is not None:
                f_W, components, replanned = replan(
                    scene.sensor.GetOutputPort("finger_contacts").Eval(sensor_ctx), f_W, components
                )
            if abs(t - t_lift) < 1e-9:
                contacts_out = list(scene.sensor.GetOutputPort("finger_contacts").Eval(sensor_ctx))
            if abs(t - t_hold) < 1e-9:
                hold_start = p_MO()
    except RuntimeError as exc:
        status = f"simulator error at t={t:.3f} s: {exc}"
    hold_end = p_MO() if status == "ok" else None
    logs = pd.DataFrame(rows)
    n = len(contacts)
    cols = [f"normal_force_{i}" for i in range(n)]
    normal = (logs[logs["time"] >= t - 0.2 + 1e-9][cols].mean().to_numpy() if len(logs)
              else np.full(n, np.nan))  # fmt: skip
    lift = float(logs["object_z"].iloc[-1] - z0) if len(logs) else float("nan")
    held = bool(
        status == "ok" and np.all(normal > 0.1) and lift >= trial.lift_height - trial.held_tolerance
    )
    slip = (float(np.linalg.norm(hold_end - hold_start))
            if held and hold_start is not None else float("inf"))  # fmt: skip
    return AllegroTrialResult(
        held=held,
        slip=slip,
        contacts=contacts_out,
        normal_forces=normal,
        commanded_forces=components[:, 0].copy(),
        commanded_wrench_forces=f_W,
        torque_limit_binding=bool(binding.any()),
        binding_joints=[name for name, b in zip(hand.joint_names, binding) if b],
        real_time_rate=t / sim_wall if sim_wall > 0 else float("nan"),
        cpu_real_time_rate=t / sim_cpu if sim_cpu > 0 else float("nan"),
        wall_time_s=time.perf_counter() - wall_start,
        simulated_time_s=t,
        lift=lift,
        status=status,
        logs=logs,
        ik_errors=ik_errors,
        replanned=replanned,
    )
