"""The configuration of a pipeline run and its unit of work."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

import numpy as np

from drake_grasp._validation import (
    as_friction,
    as_mass,
    as_nonnegative_float,
    as_positive_float,
    choose,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.force.edge_sweep import DEFAULT_EDGES
from drake_grasp.hands import DEFAULT_HAND, load_hand, rest_pose_hand
from drake_grasp.initial.standin import InitialGrasp, InitialPose
from drake_grasp.objects.load import load_object

#: The columns every results table starts with, in order (README "Result columns"; more follow).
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


#: ``PipelineConfig.policy`` values: the default (the shipped learned policy) and the stand-in.
DEFAULT_POLICY = "learned"
STANDIN = "standin"


@dataclass
class PipelineConfig:
    """Settings of a pipeline run (the ``drake-grasp run`` flags plus the thesis constants).

    ``object`` and ``hand`` name the object and hand descriptions (:func:`drake_grasp.load_object`,
    :func:`drake_grasp.hands.load_hand`); ``mass``, ``friction`` and ``torsional_friction``
    override the object's (None: its own; the shipped cube's are the thesis' 2.0 kg, mu = 0.33,
    gamma = 0.2) for the optimiser and the simulation alike (:meth:`grasp_object`);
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
    #: The source of the initial grasps when no contacts/poses file gives them (docs/learning.md):
    #: "learned" (the shipped policy, what None resolves to), "standin" (the uniform stand-in
    #: sampler) or a path to an ONNX policy.
    policy: str | None = None
    simulate: bool = True
    hand: str = DEFAULT_HAND
    #: The simulated scene of every trial: "table" or "free" (drake_grasp.sim.scene).
    scene: str = "table"
    #: Mesh units to metres for a mesh-file object.
    scale: float = 1.0
    friction: float | None = None
    torsional_friction: float | None = None
    mass: float | None = None
    safety_margin: float = 0.08
    cone: str = "lorentz"
    edges: int = 32
    objective: str = "seed"
    edge_sweep: tuple[int, ...] = DEFAULT_EDGES
    position_controller: str = "switching"
    force_only_model: str = "pad"
    #: The optimum that sets the combined trial's squeeze: "pad" (the per-pad model on the
    #: regrasp's measured pad points, when they are known; docs/pipeline.md, "The combined
    #: squeeze") or "soft_finger" (the thesis' one contact per finger, always).
    combined_model: str = "pad"
    centre_on_com: bool = True
    position_options: dict = field(default_factory=dict)
    #: The batch's simulated trials (the time-step convergence study, benchmarks/RESULTS.md
    #: "batch: time step and phase durations"): a 3 ms step, a 1 s lift and a 1 s hold give
    #: the 0.5 ms reference's verdicts and squeeze at about a quarter of a default trial's CPU
    #: per trial; logs (the drop check, the last 0.2 s force mean) every 0.1 s.
    #: ``trial_options`` override them.
    trial_time_step: float = 3e-3
    trial_lift_duration: float = 1.0
    trial_hold_duration: float = 1.0
    trial_log_period: float = 0.1
    trial_options: dict = field(default_factory=dict)
    regrasp_options: dict = field(
        default_factory=lambda: {"lift_height": 0.0, "lift_duration": 0.01, "hold_duration": 0.0}
    )

    def __post_init__(self):
        _validate_fields(self)
        self.grasp_object()
        load_hand(self.hand)
        choose(self.cone, "cone", ("lorentz", "pyramid"))
        choose(self.scene, "scene", ("table", "free"))
        choose(self.force_only_model, "force_only_model", ("points", "pad", "soft_finger"))
        choose(self.combined_model, "combined_model", ("pad", "soft_finger"))
        for name in ("trial_time_step", "trial_lift_duration", "trial_log_period"):
            as_positive_float(getattr(self, name), name)
        as_nonnegative_float(self.trial_hold_duration, "trial_hold_duration")
        if self.contacts_file and self.poses_file:
            raise GraspInputError("give either contacts_file or poses_file, not both")
        if self.policy and (self.contacts_file or self.poses_file):
            raise GraspInputError("give a policy or a contacts/poses file, not both")
        if load_hand(self.hand).drive != "radial" and (self.contacts_file or self.poses_file):
            raise GraspInputError(
                f"contacts and poses files describe parallel-jaw grasps; the {self.hand} hand "
                "starts from the stand-in's pinches"
            )
        if self.policy is None and not (self.contacts_file or self.poses_file):
            # The shipped policy for the hand it was trained with, the stand-in otherwise.
            from drake_grasp.learning.policy import shipped_policy_hand

            trained = load_hand(self.hand).name == shipped_policy_hand()
            self.policy = DEFAULT_POLICY if trained else STANDIN

    @property
    def initial_policy(self) -> str | None:
        """The policy the initial grasps come from; None for a file or the stand-in sampler."""
        return None if self.policy in (None, STANDIN) else self.policy

    def grasp_object(self):
        """The object description with this run's overrides: the one source of the mass,
        friction and shape every stage uses; at the rest pose the run's hand asks for
        (:meth:`GraspObject.resting`)."""
        return load_object(
            self.object,
            hand=rest_pose_hand(),
            mass=self.mass,
            friction=self.friction,
            torsional_friction=self.torsional_friction,
            scale=self.scale,
        ).resting(load_hand(self.hand).stable_rest)

    def trial_fields(self) -> dict:
        """The GraspTrial fields every trial of this run shares (object, hand, overrides)."""
        return {
            "object": self.object,
            "hand": self.hand,
            "scene": self.scene,
            "scale": self.scale,
            "mass": self.mass,
            "friction": self.friction,
            "time_step": self.trial_time_step,
            "lift_duration": self.trial_lift_duration,
            "hold_duration": self.trial_hold_duration,
            "log_period": self.trial_log_period,
            "reuse_scene": True,
            "max_back_off": 0.02,
            **self.trial_options,
        }


#: Most grasps in one run: the job list is built up front (1e12 grasps took 1.4 GB before any
#: work); at about 0.8 s CPU per simulated grasp 1e6 grasps are already ~9 CPU-days.
MAX_GRASPS = 1_000_000


def _validate_fields(config: PipelineConfig) -> None:
    """Check every field before a run starts (before: mass -2 and safety_margin -1 passed,
    friction -1 or objective "bogus" failed every row instead of stopping at once)."""
    from drake_grasp.force.program import CONES, OBJECTIVES
    from drake_grasp.mechanics.cones import check_edges
    from drake_grasp.position.controller import CONTROLLERS

    def integer(name, value, low, high=None):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise GraspInputError(f"{name} must be an integer, got {value!r}")
        if value < low or (high is not None and value > high):
            bound = f">= {low}" if high is None else f"between {low} and {high:,}"
            raise GraspInputError(f"{name} must be {bound}, got {value!r}")

    integer("grasps", config.grasps, 0, MAX_GRASPS)
    integer("seed", config.seed, 0)
    if config.workers is not None:
        integer("workers", config.workers, 1)
    for name in ("resume", "meshcat", "simulate", "centre_on_com"):
        if not isinstance(getattr(config, name), bool):
            raise GraspInputError(f"{name} must be True or False, got {getattr(config, name)!r}")
    for name in ("out", "contacts_file", "poses_file", "policy"):
        value = getattr(config, name)
        if value is not None and (not isinstance(value, str | os.PathLike) or not str(value)):
            raise GraspInputError(f"{name} must be a path or None, got {value!r}")
    if config.friction is not None:
        as_friction(config.friction)
    if config.mass is not None:
        as_mass(config.mass)
    if config.torsional_friction is not None:
        as_nonnegative_float(config.torsional_friction, "torsional_friction")
    as_positive_float(config.scale, "scale")
    as_nonnegative_float(config.safety_margin, "safety_margin")
    choose(config.objective, "objective", OBJECTIVES)
    choose(config.cone, "cone", CONES)
    choose(config.position_controller, "position_controller", CONTROLLERS)
    check_edges(config.edges)
    if not isinstance(config.edge_sweep, tuple | list):
        raise GraspInputError(
            f"edge_sweep must be a tuple of edge counts, got {config.edge_sweep!r}"
        )
    for edges in config.edge_sweep:
        check_edges(edges)
    for name in ("position_options", "trial_options", "regrasp_options"):
        value = getattr(config, name)
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise GraspInputError(f"{name} must be a dict with str keys, got {value!r}")
    from drake_grasp.sim.trial import GraspTrial

    known = {f.name for f in dataclasses.fields(GraspTrial)}
    for name in ("trial_options", "regrasp_options"):
        unknown = sorted(set(getattr(config, name)) - known)
        if unknown:
            raise GraspInputError(f"{name} has unknown GraspTrial fields {unknown}")
    # Every trial of the run within its step budget (GraspTrial.max_steps), before any runs.
    from drake_grasp.typed_config import check_fields

    for name, extra in (("trial_options", {}), ("regrasp_options", config.regrasp_options)):
        trial = GraspTrial(**{**config.trial_fields(), **extra})
        check_fields(trial, GraspTrial, name)
        trial.check_step_budget()


@dataclass
class HandPose:
    """A 6-DoF initial grasp: X_OH (4 x 4, the hand frame in the object frame at rest, in
    ``convention``: "hand" or one the hand knows, e.g. "acronym") and the squeeze per finger."""

    X_OH: np.ndarray
    squeeze_force: float
    convention: str = "hand"


@dataclass
class GraspJob:
    """One unit of work: an initial pose (simulated or kinematic closing), a 6-DoF hand pose
    (simulated closing from any direction) or given contacts."""

    grasp_id: int | str
    pose: InitialPose | None = None
    contacts: InitialGrasp | None = None
    hand_pose: HandPose | None = None
