"""Label the field's grasps in physics: one simulated protocol per grasp, one row per grasp.

:func:`label_grasps` is the one entry point (``drake-grasp label`` calls it): it turns a
:class:`~drake_grasp.field.grasp_set.GraspSet` into :class:`LabelTask` s, runs them through
the batch machinery of ``drake-grasp run`` (:func:`drake_grasp.pipeline.run.run_jobs`: worker
processes or Ray actors, a dead worker costs one grasp, Ctrl-C stops cleanly), keeps every row
in the output folder's journal the moment it exists (``--resume`` re-runs only the grasps
without a row or whose worker died or was interrupted) and writes the outputs
(:mod:`drake_grasp.field.outputs`).

The per-grasp work is :func:`label_one`. Its simulation is the trial on the free 6-DoF palm
(docs/hands.md):

* ``GraspTrial(object=..., scale=..., mass=..., friction=..., hand=..., scene="free",
  hand_pose=X_OH (4 x 4 list), pose_convention=the set's convention ("acronym"), or X_OG and
  "grasp_centre" for a grasp set relabelled from ``--source-hand``, squeeze_force=F, protocol=...,
  reuse_scene=True, start_collision="fail", **LABEL_TRIAL)`` run by
  :func:`drake_grasp.sim.trial.run_grasp_trial`;
* the result: ``TrialResult`` with ``held``, ``status``, ``contacts`` (the closing's
  FingerContacts, in O), ``outcome`` (the object's displacement [m] and rotation [rad]
  relative to the hand from the release to the end of the protocol or the failure) and
  ``penetration_initial`` [m] (the deepest hand-object penetration at the grasp pose; a grasp
  deeper than 5 mm is not simulated: a failure, ``failure`` "collision at start", as the field
  counts a gripper that intersects the object; docs/labelling.md).


Frames: a GraspSet's poses are in the frame of the object's model file (ACRONYM: the scaled
mesh). A bare mesh's object frame O is the mesh frame shifted to its centre of mass
(:mod:`drake_grasp.objects`), so :func:`object_frame_offset` gives X_OM and the tasks carry
X_OH = X_OM X_MH; for an SDF/URDF model O is the body frame and X_OM = I.

``--source-hand S`` (:func:`task_poses`): the file's grasps were recorded for the two-finger
hand S, in S's convention A (``GraspSet.convention``); each becomes the grasp frame
X_OG = X_OA inv(X_HA) X_HG of S, which the trial of ``--hand`` takes directly
(``pose_convention="grasp_centre"``): the pads' centre, the approach and the closing axis
stay where S's were.

``--refine`` (:func:`refine`): the thesis' pipeline on the proposal, validated with the same
protocol: contact-position optimisation, force optimisation against the protocol's loads
(:func:`drake_grasp.sim.protocols.protocol_loads`) with the 8 % safety margin, the regrasp
from the proposal's direction (the closing axis through the optimised contacts, the approach
the proposal's projected orthogonal to it).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.field.grasp_set import GraspSet
from drake_grasp.field.label_row import (
    contact_quality,
    label_one,
    label_work,
    refine,
    refused_row,
    row_from_result,
)
from drake_grasp.field.label_task import LabelOptions, LabelTask, task_preset
from drake_grasp.field.presets import Preset, load_preset

# ----------------------------------------------------------------------------- the batch


def object_frame_offset(source: str, scale: float = 1.0) -> np.ndarray:
    """X_OM: the simulation's object frame O in the frame M of the model file ``source``. A
    bare mesh's O is M shifted to the centre of mass of the scaled mesh (X_OM = translation
    by -p_M,com); a model file's O is its body frame (identity)."""
    from drake_grasp.objects.description import MESH_SUFFIXES

    X = np.eye(4)
    if Path(str(source)).suffix.lower() in MESH_SUFFIXES:
        from drake_grasp.geometry.mesh import MeshShape

        X[:3, 3] = -MeshShape.from_file(source, scale=scale).center_of_mass
    return X


def object_source(grasp_set: GraspSet, options: LabelOptions) -> tuple[str, float]:
    """The model to simulate and its scale: ``--object`` / ``--scale``, else the file's."""
    reference = grasp_set.object
    source = options.object
    if source is None and reference is not None and reference.mesh_path is not None:
        source = str(reference.mesh_path)
    if source is None:
        raise GraspInputError(
            f"{str(grasp_set.source_path)!r} names no object: give --object MESH|SDF|URL"
        )
    scale = options.scale
    if scale is None:
        from_file = options.object is None and reference is not None
        scale = reference.scale if from_file else 1.0
    return source, float(scale)


def options_preset(options: LabelOptions) -> Preset:
    """The preset a label run uses: ``options.preset``, else ``options.protocol`` (a name or
    a PATH.yaml); GraspInputError naming what is wrong."""
    return load_preset(options.preset if options.preset is not None else options.protocol)


def check_takes_gripper_poses(hand) -> None:
    """GraspInputError for a hand that no gripper pose places (``Hand.takes_gripper_poses``
    False: jointed fingers driven by fingertip forces). Every grasp a file gives is a gripper
    pose closed with one squeeze; such a hand has neither (its effort limit is per joint, no
    squeeze limit exists), so labelling with it is refused up front, naming the hands that
    can label."""
    if hand.takes_gripper_poses:
        return
    from drake_grasp.hands import HANDS, load_hand

    def takes(name: str) -> bool:
        try:
            return bool(load_hand(name).takes_gripper_poses)
        except GraspInputError:
            return False

    able = [name for name in sorted(HANDS) if takes(name)]
    raise GraspInputError(
        f"--hand {hand.name} cannot label: the labeller closes the hand at each grasp's "
        f"gripper pose with one squeeze, and the {hand.name} hand takes no gripper pose "
        f"(jointed fingers driven by fingertip forces); use a hand that does: {', '.join(able)}"
    )


def task_poses(grasp_set: GraspSet, X_OM, source_hand=None) -> tuple[np.ndarray, str]:
    """The trials' poses (N, 4, 4) in O and their convention: the set's own (X_OM X_MA), or
    with ``source_hand`` each grasp's frame X_OG (module docstring)."""
    from drake_grasp.hands import load_hand
    from drake_grasp.hands.base import GRASP_CENTRE

    poses = np.asarray(X_OM, dtype=float) @ grasp_set.poses
    if source_hand is None:
        return poses, grasp_set.convention
    source = load_hand(source_hand)
    return np.array([source.grasp_frame_of(X, grasp_set.convention) for X in poses]), GRASP_CENTRE


#: Formats whose grasp ids are their positions in the file.
INDEXED_FORMATS = ("acronym", "graspgen", "graspnet")


def build_tasks(grasp_set: GraspSet, options: LabelOptions) -> list[LabelTask]:
    """One :class:`LabelTask` per grasp (module docstring for the frames); checks the object,
    the hand and the squeeze (GraspInputError)."""
    from drake_grasp.hands import load_hand, resolve_hand_spec, rest_pose_hand
    from drake_grasp.objects.load import load_object

    preset = options_preset(options)
    if options.refine and not preset.simulates_defaults():
        raise GraspInputError(
            f"--refine validates with the {preset.protocol!r} mechanism at its own numbers; "
            f"preset {preset.name!r} changes them: label it without --refine"
        )
    hand = load_hand(options.hand)
    check_takes_gripper_poses(hand)
    # What each worker resolves (load_hand): a name, or a description file's absolute path.
    spec = resolve_hand_spec(options.hand) if isinstance(options.hand, str) else hand.name
    source, scale = object_source(grasp_set, options)
    reference = grasp_set.object
    mass = options.mass if options.mass is not None else getattr(reference, "mass", None)
    friction = options.friction if options.friction is not None else preset.friction
    if friction is None:
        friction = getattr(reference, "friction", None)
    load_object(source, hand=rest_pose_hand(), mass=mass, friction=friction, scale=scale)
    squeeze = options.squeeze if options.squeeze is not None else preset.squeeze
    squeeze = hand.max_force if squeeze is None else float(squeeze)
    hand.check_squeeze(squeeze)
    X_OM = object_frame_offset(source, scale)
    poses, convention = task_poses(grasp_set, X_OM, options.source_hand)
    if options.source_hand is not None:
        hand.grasp_frame_of(np.eye(4), convention)  # a hand without a grasp frame: refused
    labels = grasp_set.source_labels
    tasks = []
    for i in range(len(grasp_set)):
        grasp_id = grasp_set.grasp_ids[i]
        grasp_id = grasp_id.item() if hasattr(grasp_id, "item") else grasp_id
        index = int(grasp_id) if grasp_set.source_format in INDEXED_FORMATS else i
        tasks.append(
            LabelTask(
                grasp_id=grasp_id,
                grasp_index=index,
                X_OH=poses[i].tolist(),
                source_label=None if labels is None else int(labels[i]),
                object=source,
                scale=scale,
                mass=mass,
                friction=friction,
                hand=spec,
                protocol=preset.name,
                squeeze=squeeze,
                refine=options.refine,
                note=grasp_set.notes[i],
                preset=preset,
                pose_convention=convention,
                motion_point=[float(v) for v in X_OM[:3, 3]],
            )
        )
    return tasks


def _digest(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _protocol_identity(preset: Preset):
    """A shipped preset's name, or the whole of any other preset (a user's file: an edited
    copy is another protocol for ``--resume``)."""
    from drake_grasp.field.presets import PRESET_NAMES

    if preset.name in PRESET_NAMES and preset == load_preset(preset.name):
        return preset.name
    return dataclasses.asdict(preset)


def label_identity(grasp_set: GraspSet, tasks: list[LabelTask], options: LabelOptions) -> dict:
    """The settings that decide a label run's rows (a ``--resume`` must agree on them)."""
    first = tasks[0] if tasks else None
    identity = {
        "command": "label",
        "source": str(Path(grasp_set.source_path).resolve()),
        "source_sha256": _digest(grasp_set.source_path),
        "protocol": _protocol_identity(options_preset(options)),
        "hand": None if first is None else first.hand,
        "object": None if first is None else first.object,
        "scale": None if first is None else first.scale,
        "mass": None if first is None else first.mass,
        "friction": None if first is None else first.friction,
        "squeeze": None if first is None else first.squeeze,
        "refine": options.refine,
    }
    if options.source_hand is not None:
        identity["source_hand"] = options.source_hand
    return json.loads(json.dumps(identity, default=str))


def label_grasps(grasp_set: GraspSet, options: LabelOptions, *, work=None) -> list[dict]:
    """Label every grasp of ``grasp_set`` (already the sample to label) and return the rows
    in grasp order; with ``options.out`` keep them in its journal and write the outputs
    (module docstring). Raises GraspInputError before anything runs when the input, the
    folder is not right, and
    :class:`~drake_grasp.pipeline.executors.BatchInterrupted` after Ctrl-C (the outputs
    written). ``work`` replaces the per-grasp function (a module-level
    ``work(task, options, replay_dir) -> row``; tests of the batch machinery)."""
    from drake_grasp import safe_io
    from drake_grasp.field.resume import rows_to_resume
    from drake_grasp.pipeline.executors import BatchInterrupted
    from drake_grasp.pipeline.journal import (
        JOURNAL_ENTRIES,
        ResultsExistError,
        ResultsJournal,
        grasp_key,
        is_infrastructure_failure,
    )
    from drake_grasp.pipeline.run import run_jobs

    if options.resume and options.overwrite:
        raise GraspInputError("resume and overwrite exclude each other: choose one")
    tasks = build_tasks(grasp_set, options)
    run = {"backend": options.backend, "address": options.address, "work": work or label_work}
    if options.out is None:
        return run_jobs(tasks, options, options.workers, options.progress, **run)
    out = Path(options.out)
    identity = label_identity(grasp_set, tasks, options)
    writes = label_writes(grasp_set)
    entries = (*JOURNAL_ENTRIES, *writes)
    safe_io.refuse_input_inside(out, grasp_set.source_path, entries, "grasp file")
    with ResultsJournal(out, writes) as journal:
        if journal.holds_results():
            if options.overwrite:
                journal.clear()
            elif not options.resume:
                raise ResultsExistError(
                    f"{out} already holds results: --resume to continue them, --overwrite to "
                    "replace them, or another --out"
                )
        previous = rows_to_resume(journal, identity, tasks, options) if options.resume else []
        keep = {
            grasp_key(r["grasp_id"]) for r in previous if not is_infrastructure_failure(r["status"])
        }
        todo = [t for t in tasks if grasp_key(t.grasp_id) not in keep]
        journal.write_manifest_data({"identity": identity, "backend": options.backend})
        interrupted = None
        try:
            run_jobs(todo, options, options.workers, options.progress, on_row=journal.append, **run)
        except BatchInterrupted as exc:
            interrupted = exc
        rows = journal.rows()
        preset = options_preset(options)
        write_label_outputs(
            rows, out, grasp_set, preset.name, interrupted is None, journal.record, preset
        )
    if interrupted is not None:
        raise BatchInterrupted(
            f"{interrupted.message}; their rows are in {out}", rows, interrupted.immediate
        )
    order = {grasp_key(t.grasp_id): i for i, t in enumerate(tasks)}
    return sorted(rows, key=lambda r: order.get(grasp_key(r["grasp_id"]), len(order)))


def label_writes(grasp_set: GraspSet) -> tuple[str, ...]:
    """The entries of the output folder a label run writes besides the journal's own."""
    from drake_grasp.field.outputs import labelled_copy_name

    return (CONFUSION_FIGURE, labelled_copy_name(grasp_set))


#: The confusion matrix's figure, relative to the output folder.
CONFUSION_FIGURE = "figures/confusion.png"


def write_label_outputs(
    rows, out, grasp_set: GraspSet, protocol: str, figures=True, record=None, preset=None
) -> None:
    """results.parquet / .csv, summary.md, figures/confusion.png (with source labels) and,
    for ACRONYM input, ``<name>.drake.h5``: a copy with ``grasps/qualities/drake/<protocol>``
    (GraspGen input: ``<name>.drake.json`` with ``grasps/drake/<protocol>``).
    Each file is written by rename, never through a link (:mod:`drake_grasp.safe_io`), after
    ``record(path)`` (the journal's list of the files it wrote)."""
    from drake_grasp import safe_io
    from drake_grasp.field import outputs

    out = Path(out)

    def note(path: Path) -> Path:
        if record is not None:
            record(path)
        return path

    frame = outputs.results_frame(list(rows), protocol)
    outputs.write_results(frame, out, record)
    figure = None
    result = outputs.frame_agreement(frame, protocol)
    if figures and result is not None:
        outputs.confusion_figure(result, out / CONFUSION_FIGURE, protocol, record)
        figure = CONFUSION_FIGURE
    title = f"drake-grasp label {Path(grasp_set.source_path).name}"
    from drake_grasp.field.report import preset_note

    about = preset_note(preset) if preset is not None else None
    summary = outputs.summary_markdown(frame, protocol, title, figure, about)
    safe_io.write_text(note(out / "summary.md"), summary)
    if grasp_set.source_format in outputs.LABELLED_COPIES:
        path = note(out / outputs.labelled_copy_name(grasp_set))
        outputs.write_labelled_copy(rows, path, grasp_set, protocol)


__all__ = [
    "LabelOptions",
    "LabelTask",
    "build_tasks",
    "contact_quality",
    "label_grasps",
    "label_one",
    "label_writes",
    "object_frame_offset",
    "options_preset",
    "refine",
    "refused_row",
    "row_from_result",
    "task_preset",
    "write_label_outputs",
]
