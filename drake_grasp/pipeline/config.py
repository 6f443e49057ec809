"""The configuration of a pipeline run (nested, typed sections) and its unit of work.

:class:`PipelineConfig` holds five sections, each a dataclass: ``run`` (the object and hand,
:class:`~drake_grasp.sim.object_spec.ObjectSpec`, and how many grasps, the seed, the output
folder, the workers, the scene), ``source`` (where the initial grasps come from),
``position`` (the contact-position controller), ``force`` (the force optimiser and the
squeeze models) and ``trial`` (the simulated trials). A YAML file of the same nesting is read
by :meth:`PipelineConfig.from_yaml` (docs/pipeline.md, "Configuration file")::

    run: {object: cube, hand: parallel_jaw, grasps: 20, seed: 0}
    source: {policy: standin}
    position: {controller: switching, options: {max_escapes: 0}}
    force: {cone: lorentz, safety_margin: 0.08}
    trial: {time_step: 0.003, options: {protocol: lift}}

An unknown key anywhere is a GraspInputError naming it; every value is checked against its
annotation (:mod:`drake_grasp.typed_config`) and then by the section's own checks.
"""

# No ``from __future__ import annotations``: the sections' field types stay types, as
# pydrake's yaml_load_typed reads them from ``dataclasses.fields``.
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
from drake_grasp.hands import load_hand, resolve_hand_spec
from drake_grasp.initial.standin import InitialGrasp, InitialPose
from drake_grasp.sim.object_spec import ObjectSpec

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


#: ``SourceSection.policy`` values: the default (the shipped learned policy) and the stand-in.
DEFAULT_POLICY = "learned"
STANDIN = "standin"

#: Most grasps in one run: the job list is built up front (what a larger one costs:
#: docs/pipeline.md, "Bring your own grasps"); at about 0.8 s CPU per simulated grasp 1e6 grasps
#: are already ~9 CPU-days.
MAX_GRASPS = 1_000_000


def _given(options) -> dict:
    """The fields of an options dataclass that are set (not None), by name."""
    return {
        f.name: getattr(options, f.name)
        for f in dataclasses.fields(options)
        if getattr(options, f.name) is not None
    }


@dataclass
class RunSection(ObjectSpec):
    """What a run grasps and how much of it: the object and hand (the
    :class:`~drake_grasp.sim.object_spec.ObjectSpec` fields), ``grasps`` from ``seed``, the
    output folder ``out`` (None: no files), ``workers`` (None: the machine's cores),
    ``resume`` the results in ``out``, ``meshcat`` (every trial live), ``simulate`` (False:
    kinematic closing, no trials) and the ``scene`` of every trial ("table" or "free",
    :mod:`drake_grasp.sim.scene`)."""

    grasps: int = 20
    seed: int = 0
    out: str | None = "drake_grasp_results"
    workers: int | None = None
    resume: bool = False
    meshcat: bool = False
    simulate: bool = True
    scene: str = "table"


@dataclass
class SourceSection:
    """Where the initial grasps come from: a ``contacts_file``, a ``poses_file``
    (docs/pipeline.md) or a ``policy`` (docs/learning.md): "learned" (the shipped policy; what
    None resolves to for the hand it was trained with), "standin" (the uniform stand-in
    sampler; None for the other hands) or a path to an ONNX policy."""

    contacts_file: str | None = None
    poses_file: str | None = None
    policy: str | None = None

    @property
    def initial_policy(self) -> str | None:
        """The policy the initial grasps come from; None for a file or the stand-in sampler."""
        return None if self.policy in (None, STANDIN) else self.policy


@dataclass
class PositionOptions:
    """Keyword arguments of :func:`~drake_grasp.position.optimize.optimize_contact_positions`
    (and its controller) for every grasp of a run; None: the function's default."""

    parametrization: str | None = None
    tol: float | None = None
    max_iterations: int | None = None
    lift: str | None = None
    stall_iterations: int | None = None
    max_escapes: int | None = None
    normals: str | None = None
    beta: float | None = None
    max_backtracks: int | None = None
    max_step_size: float | None = None
    moment_jacobian: str | None = None
    sphere_radius: float | None = None
    spherical_step: float | None = None
    force_step: str | None = None
    escape: bool | None = None
    joint_step: bool | None = None

    def given(self) -> dict:
        """The options set, by name (the keyword arguments to pass)."""
        return _given(self)


@dataclass
class PositionSection:
    """The contact-position optimisation: the ``controller`` (thesis 3.4), ``centre_on_com``
    (an extension, on by default: the regrasp targets chosen among the UFE grasp slid onto the
    centre of mass, the UFE grasp and the initial contacts) and the controller's ``options``."""

    controller: str = "switching"
    centre_on_com: bool = True
    options: PositionOptions = field(default_factory=PositionOptions)


@dataclass
class ForceSection:
    """The force optimisation and the squeezes it sets.

    ``cone``/``edges``/``objective``: the optimiser's friction model and objective for the force
    columns (exact cones and the thesis objective 4.14/4.15 by default); ``edge_sweep``: the
    Table 4.1 columns ``normal_force_pyramid_s<k>`` and ``normal_force_exact`` for the initial
    contacts. ``force_only_model`` sets the force-only trial's squeeze: ``"pad"`` (the default,
    :func:`~drake_grasp.force.point_models.optimize_pad_forces`), ``"points"``
    (:func:`~drake_grasp.force.point_models.optimize_point_forces`, a lower bound) or
    ``"soft_finger"`` (the thesis' one contact per finger; also used whenever no per-point
    contacts are known, e.g. contacts files). ``combined_model`` sets the combined trial's:
    ``"pad"`` (the per-pad model on the regrasp's measured pad points, when they are known;
    docs/pipeline.md, "The combined squeeze") or ``"soft_finger"``. Each trial squeezes with
    its optimum times (1 + ``safety_margin``)."""

    safety_margin: float = 0.08
    cone: str = "lorentz"
    edges: int = 32
    objective: str = "seed"
    edge_sweep: tuple[int, ...] = DEFAULT_EDGES
    force_only_model: str = "pad"
    combined_model: str = "pad"


@dataclass
class TrialOptions:
    """:class:`~drake_grasp.sim.trial.GraspTrial` fields for a run's trials; None: the trial
    section's value (``time_step``, the durations, ``log_period``) or GraspTrial's default.
    The object, the hand, the scene, the grasp and the squeeze are the run's, not options."""

    time_step: float | None = None
    lift_height: float | None = None
    lift_duration: float | None = None
    hold_duration: float | None = None
    log_period: float | None = None
    protocol: str | None = None
    object_pose: list[float] | None = None
    max_initial_penetration: float | None = None
    max_back_off: float | None = None
    use_residual_controller: bool | None = None
    use_force_controller: bool | None = None
    meshcat: bool | None = None
    approach_height: float | None = None
    approach_duration: float | None = None
    close_duration: float | None = None
    opening_clearance: float | None = None
    regrasp_timeout: float | None = None
    force_settle_duration: float | None = None
    max_object_speed: float | None = None
    held_tolerance: float | None = None
    stop_on_drop: bool | None = None
    reuse_scene: bool | None = None
    max_steps: int | None = None

    def given(self) -> dict:
        """The options set, by name (the GraspTrial fields to pass)."""
        return _given(self)


def _regrasp_options() -> TrialOptions:
    return TrialOptions(lift_height=0.0, lift_duration=0.01, hold_duration=0.0)


@dataclass
class TrialSection:
    """The simulated trials of a run. The batch's trials (the time-step convergence study,
    benchmarks/RESULTS.md "batch: time step and phase durations"): a 3 ms step, a 1 s lift and
    a 1 s hold give the 0.5 ms reference's verdicts and squeeze at about a quarter of a default
    trial's CPU per trial; logs (the drop check, the last 0.2 s force mean) every 0.1 s.
    ``options`` are GraspTrial fields for every trial (they override the four above);
    ``regrasp`` those of the regrasp, which only needs the contacts after the closing (no
    lift, no hold by default)."""

    time_step: float = 3e-3
    lift_duration: float = 1.0
    hold_duration: float = 1.0
    log_period: float = 0.1
    options: TrialOptions = field(default_factory=TrialOptions)
    regrasp: TrialOptions = field(default_factory=_regrasp_options)

    @property
    def protocol(self) -> str:
        """The protocol every trial runs (GraspTrial's ``"lift"`` unless an option sets it)."""
        return self.options.protocol or "lift"


@dataclass
class PipelineConfig:
    """Settings of a pipeline run: the ``drake-grasp run`` flags (cli.py maps them into the
    sections) plus the thesis constants, in five typed sections (module docstring)."""

    run: RunSection = field(default_factory=RunSection)
    source: SourceSection = field(default_factory=SourceSection)
    position: PositionSection = field(default_factory=PositionSection)
    force: ForceSection = field(default_factory=ForceSection)
    trial: TrialSection = field(default_factory=TrialSection)

    def __post_init__(self):
        from drake_grasp.typed_config import check_fields

        check_fields(self, PipelineConfig, "PipelineConfig")
        _validate_fields(self)
        run, source = self.run, self.source
        # A description file's path made absolute: a worker (a Ray worker) may start elsewhere.
        run.hand = resolve_hand_spec(run.hand)
        hand = load_hand(run.hand)
        self.grasp_object(hand)
        choose(run.scene, "scene", ("table", "free"))
        if source.contacts_file and source.poses_file:
            raise GraspInputError("give either contacts_file or poses_file, not both")
        if source.policy and (source.contacts_file or source.poses_file):
            raise GraspInputError("give a policy or a contacts/poses file, not both")
        if not hand.takes_gripper_poses and (source.contacts_file or source.poses_file):
            raise GraspInputError(
                f"contacts and poses files describe parallel-jaw grasps; the {run.hand} hand "
                "starts from the stand-in's pinches"
            )
        if source.policy is None and not (source.contacts_file or source.poses_file):
            # The shipped policy for the hand it was trained with, the stand-in otherwise.
            from drake_grasp.learning.policy import shipped_policy_hand

            trained = hand.name == shipped_policy_hand()
            source.policy = DEFAULT_POLICY if trained else STANDIN

    @classmethod
    def from_mapping(cls, data: dict, source: str = "") -> "PipelineConfig":
        """The config of a nested mapping of its sections (module docstring); GraspInputError
        naming an unknown key or an ill-typed value."""
        from drake_grasp.typed_config import from_mapping

        return from_mapping(cls, data, source)

    @classmethod
    def from_yaml(cls, path) -> "PipelineConfig":
        """The config of a YAML file of its sections (module docstring)."""
        from drake_grasp.typed_config import read_yaml_mapping

        data = read_yaml_mapping(path, cls)
        return cls.from_mapping(data, f"cannot read {str(path)!r}")

    @property
    def initial_policy(self) -> str | None:
        """The policy the initial grasps come from; None for a file or the stand-in sampler."""
        return self.source.initial_policy

    def grasp_object(self, hand=None):
        """The run's object description (:meth:`ObjectSpec.grasp_object`): the one source of the
        mass, friction and shape every stage uses, at the rest pose the run's hand asks for
        (``hand``: the resolved run's hand; None: looked up by its spec)."""
        from drake_grasp.trials import grasp_object

        return grasp_object(self.run, hand)

    def trial_fields(self) -> dict:
        """The GraspTrial fields every trial of this run shares (object, hand, overrides)."""
        trial = self.trial
        return {
            **self.run.object_fields(),
            "scene": self.run.scene,
            "time_step": trial.time_step,
            "lift_duration": trial.lift_duration,
            "hold_duration": trial.hold_duration,
            "log_period": trial.log_period,
            "reuse_scene": True,
            "max_back_off": 0.02,
            **trial.options.given(),
        }

    def opening_clearance(self) -> float:
        """How far [m] outside the object the open fingers pass: the trials'
        ``opening_clearance`` (set in ``trial.options`` or GraspTrial's default)."""
        given = self.trial.options.opening_clearance
        if given is not None:
            return float(given)
        from drake_grasp.sim.trial_types import GraspTrial

        return float(GraspTrial.opening_clearance)

    def regrasp_fields(self) -> dict:
        """The GraspTrial fields of the regrasp (:meth:`trial_fields` with ``trial.regrasp``)."""
        return {**self.trial_fields(), **self.trial.regrasp.given()}

    def flat_settings(self) -> dict:
        """Every setting under one name each (``run.seed`` -> ``seed``, ``position.controller``
        -> ``position_controller``, ``trial.time_step`` -> ``trial_time_step``, the options as
        mappings of the options set): the names a results folder's manifest keeps."""
        run, force, trial = self.run, self.force, self.trial
        flat = {f.name: getattr(run, f.name) for f in dataclasses.fields(run)}
        flat.update(dataclasses.asdict(self.source))
        flat.update({f.name: getattr(force, f.name) for f in dataclasses.fields(force)})
        flat["position_controller"] = self.position.controller
        flat["centre_on_com"] = self.position.centre_on_com
        flat["position_options"] = self.position.options.given()
        for name in ("time_step", "lift_duration", "hold_duration", "log_period"):
            flat[f"trial_{name}"] = getattr(trial, name)
        flat["trial_options"] = trial.options.given()
        flat["regrasp_options"] = trial.regrasp.given()
        return flat


def _validate_fields(config: PipelineConfig) -> None:
    """Check every field before a run starts, so that a bad value stops the run at once
    instead of failing every row."""
    from drake_grasp.force.program import CONES, OBJECTIVES
    from drake_grasp.mechanics.cones import check_edges
    from drake_grasp.position.controller import CONTROLLERS

    run, force, trial = config.run, config.force, config.trial

    def integer(name, value, low, high=None):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise GraspInputError(f"{name} must be an integer, got {value!r}")
        if value < low or (high is not None and value > high):
            bound = f">= {low}" if high is None else f"between {low} and {high:,}"
            raise GraspInputError(f"{name} must be {bound}, got {value!r}")

    integer("grasps", run.grasps, 0, MAX_GRASPS)
    integer("seed", run.seed, 0)
    if run.workers is not None:
        integer("workers", run.workers, 1)
    for name in ("out",):
        value = getattr(run, name)
        if value is not None and (not isinstance(value, str | os.PathLike) or not str(value)):
            raise GraspInputError(f"{name} must be a path or None, got {value!r}")
    for name in ("contacts_file", "poses_file", "policy"):
        value = getattr(config.source, name)
        if value is not None and (not isinstance(value, str | os.PathLike) or not str(value)):
            raise GraspInputError(f"{name} must be a path or None, got {value!r}")
    if run.friction is not None:
        as_friction(run.friction)
    if run.mass is not None:
        as_mass(run.mass)
    if run.torsional_friction is not None:
        as_nonnegative_float(run.torsional_friction, "torsional_friction")
    as_positive_float(run.scale, "scale")
    as_nonnegative_float(force.safety_margin, "safety_margin")
    choose(force.objective, "objective", OBJECTIVES)
    choose(force.cone, "cone", CONES)
    choose(force.force_only_model, "force_only_model", ("points", "pad", "soft_finger"))
    choose(force.combined_model, "combined_model", ("pad", "soft_finger"))
    choose(config.position.controller, "position_controller", CONTROLLERS)
    check_edges(force.edges)
    for edges in force.edge_sweep:
        check_edges(edges)
    for name in ("time_step", "lift_duration", "log_period"):
        as_positive_float(getattr(trial, name), f"trial_{name}")
    as_nonnegative_float(trial.hold_duration, "trial_hold_duration")
    # Every trial of the run within its step budget (GraspTrial.max_steps), before any runs.
    from drake_grasp.sim.trial import GraspTrial
    from drake_grasp.typed_config import check_fields

    for name, fields in (
        ("trial.options", config.trial_fields()),
        ("trial.regrasp", config.regrasp_fields()),
    ):
        trial_config = GraspTrial(**fields)
        check_fields(trial_config, GraspTrial, name)
        trial_config.check_step_budget()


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
