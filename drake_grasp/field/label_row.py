"""One label grasp: its simulation and its row (:func:`label_one`; the module docstring of
:mod:`drake_grasp.field.label` says what a row holds)."""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.field.label_task import (
    LabelTask,
    ProtocolSpec,
    object_and_hand,
    simulate,
    task_preset,
    trial_for,
)
from drake_grasp.field.protocols import LABEL_TRIAL
from drake_grasp.field.tables import POSE_COLUMNS
from drake_grasp.sim.graded import GRADED_COLUMNS
from drake_grasp.sim.trial_types import COLLISION_AT_START

#: The TrialResult fields a row needs (label_one reads them strictly).
RESULT_FIELDS = ("outcome", "penetration_initial", *GRADED_COLUMNS)


def _measured_grasp(result, grasp_object, model):
    """The closing's contacts as a Grasp (RuntimeError when a finger is not in contact)."""
    from drake_grasp.initial.standin import initial_grasp_from_trial
    from drake_grasp.mechanics.grasp import Grasp

    measured = initial_grasp_from_trial(result, None)
    return Grasp.from_arrays(
        measured.positions,
        measured.normals,
        grasp_object.friction,
        grasp_object.torsional_friction,
        model=model,
        center_of_mass=grasp_object.center_of_mass,
    )


def contact_quality(result, grasp_object, model=None) -> dict:
    """``q_msv``, ``epsilon`` and ``force_closure`` of the closing's contacts under the hand's
    contact ``model`` (default: soft finger), each None when a finger is not in contact."""
    from drake_grasp.mechanics import quality
    from drake_grasp.mechanics.contact import ContactModel

    try:
        grasp = _measured_grasp(result, grasp_object, model or ContactModel.SOFT_FINGER)
    except RuntimeError:
        return {"q_msv": None, "epsilon": None, "force_closure": None}
    return {
        "q_msv": float(quality.minimum_singular_value(grasp)),
        "epsilon": float(quality.epsilon_metric(grasp)),
        "force_closure": bool(quality.is_force_closure(grasp)),
    }


def row_from_result(
    task: LabelTask,
    spec: ProtocolSpec,
    result,
    grasp_object,
    squeeze,
    model=None,
    success: str = "all_fingers",
) -> dict:
    """A results row from a trial's result (module docstring for the fields read);
    ``model`` is the hand's contact model for the quality metrics; ``success`` the preset's
    rule (``any_contact``: held when no threshold failed and any finger presses on the
    object at the end, :attr:`drake_grasp.field.presets.Preset.success`)."""
    missing = [name for name in RESULT_FIELDS if not hasattr(result, name)]
    if missing:
        raise AttributeError(f"TrialResult lacks {missing} (drake_grasp.field.label)")
    ok = result.status == "ok"
    held = bool(result.held) if ok else None
    displacement = float(result.outcome.displacement)
    rotation = float(result.outcome.rotation)
    if ok and success == "any_contact":
        held = held or _any_contact(result)
    over = ok and spec.failed(displacement, rotation)
    if over:
        held = False
    row = {
        "grasp_index": task.grasp_index,
        "grasp_id": task.grasp_id,
        "source_label": task.source_label,
        spec.column: held,
        "status": str(result.status),
        "failure": failure(held, result.outcome.failed_at, over),
        "squeeze_force": float(squeeze),
        "object_displacement": displacement,
        "object_rotation": rotation,
        "penetration_start": float(result.penetration_initial),
        **{name: float(getattr(result, name)) for name in GRADED_COLUMNS},
        **contact_quality(result, grasp_object, model),
    }
    if task.note:
        row["note"] = task.note
    return row


def failure(held, failed_at, over_threshold: bool = False) -> str | None:
    """Why a grasp with a verdict was not held (None when held or without a verdict):
    ``"collision at start"`` (its open hand intersects the object at the grasp pose:
    :data:`~drake_grasp.sim.trial_types.COLLISION_AT_START`), ``"dropped in <phase>"``, ``"over
    the protocol's threshold"`` (it moved more than the preset allows) or ``"not held at the
    end"`` (a finger below the held force, or the object short of the lift)."""
    if held is None or held:
        return None
    if failed_at == COLLISION_AT_START:
        return COLLISION_AT_START
    if failed_at is not None:
        return f"dropped in {failed_at}"
    return "over the protocol's threshold" if over_threshold else "not held at the end"


def _any_contact(result) -> bool:
    """No protocol failure and some finger's mean normal force at the end above the trial's
    ``HELD_FORCE`` (DexGraspNet's rule: any hand-object contact after the steps)."""
    from drake_grasp.sim.trial_runner import HELD_FORCE

    forces = np.asarray(getattr(result, "normal_forces", []), dtype=float)
    failed = getattr(result.outcome, "failed_at", None) is not None
    return bool(not failed and forces.size and np.any(forces > HELD_FORCE))


def refused_row(task: LabelTask, spec: ProtocolSpec, status: str) -> dict:
    """The row of a grasp refused before simulation (no verdict; its identity kept)."""
    nan = float("nan")
    return {
        "grasp_index": task.grasp_index,
        "grasp_id": task.grasp_id,
        "source_label": task.source_label,
        spec.column: None,
        "status": status,
        "squeeze_force": float(task.squeeze),
        **dict.fromkeys(GRADED_COLUMNS, nan),
    }


#: How far [m] a refined grasp may back off along its approach until the open hand clears the
#: object: optimised contacts may lie deep on a large face (the centre of a cracker box's side,
#: 3.6 cm past the Panda's palm); backed off, the pads close on the same faces nearer the edge.
REFINE_BACK_OFF = 0.06


def refine(task: LabelTask, spec: ProtocolSpec) -> dict:
    """The thesis' pipeline on one proposal (:func:`drake_grasp.pipeline.stages.process_grasp`
    with the proposal as a 6-DoF job): its closing, contact-position optimisation, force
    optimisation against the protocol's loads, the regrasp from the proposal's direction, and
    the validation under the same protocol at the label trial's settings. Returns the
    pipeline's row."""
    from drake_grasp.pipeline.config import (
        GraspJob,
        HandPose,
        PipelineConfig,
        RunSection,
        SourceSection,
        TrialOptions,
        TrialSection,
    )
    from drake_grasp.pipeline.stages import process_grasp

    preset = task_preset(task)
    timing = {k: LABEL_TRIAL[k] for k in ("approach_height", "approach_duration", "close_duration")}
    trial = TrialSection(
        # The preset's step and lift: the validation simulates what the label does.
        time_step=preset.time_step,
        lift_duration=preset.lift_duration,
        hold_duration=preset.hold_duration,
        log_period=LABEL_TRIAL["log_period"],
        options=TrialOptions(protocol=preset.protocol, max_back_off=REFINE_BACK_OFF, **timing),
    )
    config = PipelineConfig(
        run=RunSection(**object_and_hand(task), out=None, workers=1),
        source=SourceSection(policy="standin"),
        trial=trial,
    )
    pose = HandPose(np.asarray(task.X_OH, dtype=float), float(task.squeeze), task.pose_convention)
    return process_grasp(GraspJob(task.grasp_id, hand_pose=pose), config)


def label_one(task: LabelTask) -> dict:
    """Simulate ``task``'s protocol and return its row (a failure is a row, not a raise)."""
    from drake_grasp.hands import load_hand
    from drake_grasp.trials import rest_opening

    preset = task_preset(task)
    spec = preset.spec()
    hand, opening = load_hand(task.hand), rest_opening()  # once for the task's trials
    trial = trial_for(task, preset, task.squeeze)
    grasp_object = trial.grasp_object(hand, opening)
    try:
        result = simulate(trial, spec, hand, opening)
    except GraspInputError as exc:  # this grasp cannot be simulated: a row that says why
        row = refused_row(task, spec, f"refused: {exc}")
    else:
        model = hand.contact_model
        row = row_from_result(task, spec, result, grasp_object, task.squeeze, model, preset.success)
    row.update({c: float(v) for c, v in zip(POSE_COLUMNS, np.asarray(task.X_OH).reshape(-1))})
    if task.refine:
        refined = refine(task, spec)
        ok = refined.get("status") == "ok"
        row[f"{spec.column}_refined"] = bool(refined.get("held_combined")) if ok else None
        row["squeeze_force_refined"] = refined.get("squeeze_combined")
        row["status_refined"] = refined.get("status")
    return row


def label_work(task, _options, _replay_dir) -> dict:
    """The executors' ``work(job, config, replay_dir)``: the task is the job."""
    return label_one(task)
