"""What ``drake-grasp label`` was asked and what one grasp's work is: :class:`LabelOptions`,
:class:`LabelTask`, the task's preset and its trial (:mod:`drake_grasp.field.label` for the
whole; :mod:`drake_grasp.field.label_row` simulates a task and makes its row)."""

from __future__ import annotations

from dataclasses import dataclass, field

from drake_grasp.field.presets import Preset, load_preset
from drake_grasp.field.protocols import LABEL_TRIAL, ProtocolSpec


@dataclass
class LabelOptions:
    """What ``drake-grasp label`` was asked (the CLI's flags; None: the default).

    ``object``: the model or mesh to simulate (default: the file's ``object/file``);
    ``mass``, ``friction``, ``scale``: overrides (default: the file's, else the object's);
    ``squeeze``: N per finger (default: the preset's, else the hand's effort limit);
    ``protocol``: a preset's name or a PATH.yaml (:mod:`drake_grasp.field.presets`);
    ``preset``: a :class:`~drake_grasp.field.presets.Preset` itself (wins over ``protocol``).
    """

    protocol: str = "lift"
    preset: Preset | None = None
    hand: str = "panda"
    object: str | None = None
    mass: float | None = None
    friction: float | None = None
    scale: float | None = None
    squeeze: float | None = None
    refine: bool = False
    source_hand: str | None = None
    out: str | None = None
    workers: int | None = None
    backend: str = "process"
    address: str | None = None
    resume: bool = False
    overwrite: bool = False
    force: bool = False
    progress: bool = False


@dataclass
class LabelTask:
    """One grasp to label: everything :func:`label_one` needs (picklable, plain values).

    ``X_OH``: the hand pose in the simulation's object frame O (4 x 4 nested list) in
    ``pose_convention`` (the grasp set's, or "grasp_centre" relabelled); ``grasp_index``: the
    grasp's position in the input; ``source_label``: 0/1 or None; ``mass`` / ``friction``:
    None keeps the object's own.
    """

    grasp_id: object
    grasp_index: int
    X_OH: list
    source_label: int | None
    object: str
    scale: float
    mass: float | None
    friction: float | None
    hand: str
    protocol: str
    squeeze: float
    refine: bool = False
    note: str = ""
    extra: dict = field(default_factory=dict)
    #: The protocol preset (None: the shipped preset named ``protocol``).
    preset: Preset | None = None
    pose_convention: str = "acronym"
    #: p_OM: the origin of the grasp file's object frame M in O [m], the point whose
    #: displacement the row's linear motions measure (FleX's in ACRONYM's h5 follow it).
    motion_point: list | None = None

    def row_identity(self) -> dict:
        """What every row of this grasp keeps beside ``grasp_id``, a failure row's too (the
        executors' worker-error, worker-died and interrupted rows)."""
        return {"grasp_index": self.grasp_index, "source_label": self.source_label}


def object_and_hand(task: LabelTask) -> dict:
    """The object, its overrides and the hand: the fields a trial and a pipeline share."""
    return {
        "object": task.object,
        "scale": task.scale,
        "mass": task.mass,
        "friction": task.friction,
        "hand": task.hand,
        "scene": "free",
    }


def task_preset(task: LabelTask) -> Preset:
    """The task's preset (its own, else the shipped one named by ``task.protocol``)."""
    return task.preset if task.preset is not None else load_preset(task.protocol)


def trial_for(task: LabelTask, preset: Preset, squeeze: float):
    from drake_grasp.sim.trial import GraspTrial

    settings = {**LABEL_TRIAL, **preset.trial_fields()}
    return GraspTrial(
        **object_and_hand(task),
        hand_pose=task.X_OH,
        pose_convention=task.pose_convention,
        squeeze_force=float(squeeze),
        motion_point=task.motion_point,
        reuse_scene=True,
        # A grasp whose open hand intersects the object is a failure, as the field counts it
        # (docs/labelling.md, "A collision at the start"), not a row without a verdict.
        start_collision="fail",
        **settings,
    )


def simulate(trial, spec: ProtocolSpec, hand, rest_opening: float):
    """``trial`` simulated with the task's resolved ``hand`` and ``rest_opening``
    (:func:`drake_grasp.sim.trial.run_grasp_trial`)."""
    from drake_grasp.sim.trial import run_grasp_trial

    del spec  # the trial names its protocol
    return run_grasp_trial(trial, hand, rest_opening)
