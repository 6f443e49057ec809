"""One grasp trial, scene or object by its hand *spec*: the lookup ``sim/`` never does.

``sim/`` receives a resolved hand and never looks one up by name (docs/architecture.md, "The
sim/hands boundary"). This module sits above ``sim/`` and ``hands/``: for a caller that holds
a config naming its hand (a name, a plug-in's name or a ``*.yaml`` path), such as a user's
script or notebook (``drake_grasp.run_grasp_trial(GraspTrial(hand="panda"))``), the CLI's
``trial`` command, the tests and the benchmarks, it resolves the hand
(:func:`~drake_grasp.hands.load_hand`) and the rest-pose opening (:func:`rest_opening`) once
and calls ``sim/`` with both. A job that runs many trials (a pipeline stage, a label worker,
the learning environment) resolves them once for the whole job and calls ``sim/`` itself.
Each function takes an optional resolved ``hand`` (None: the one the config names).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from drake_grasp.hands import Hand, load_hand, rest_pose_hand
from drake_grasp.objects.description import GraspObject
from drake_grasp.objects.rest_pose import hand_opening
from drake_grasp.sim.object_spec import ObjectSpec


def rest_opening() -> float:
    """The opening [m] a file object's rest pose fits across, whichever hand grasps it: the
    opening of :func:`~drake_grasp.hands.rest_pose_hand`
    (:func:`~drake_grasp.objects.rest_pose.hand_opening`), so that an object rests alike for
    every hand."""
    return hand_opening(rest_pose_hand())


def resolve(spec: ObjectSpec, hand: Hand | None = None) -> tuple[Hand, float]:
    """``(hand, rest_opening)`` for ``spec``: ``hand`` or the hand ``spec.hand`` names, and
    :func:`rest_opening`; the two arguments ``sim/`` takes with a config."""
    return load_hand(spec.hand if hand is None else hand), rest_opening()


def grasp_object(spec: ObjectSpec, hand: Hand | None = None) -> GraspObject:
    """``spec``'s object description (:meth:`ObjectSpec.grasp_object`)."""
    return spec.grasp_object(*resolve(spec, hand))


def validated(config, hand: Hand | None = None):
    """``config`` (a :class:`~drake_grasp.sim.trial_types.GraspTrial` or
    :class:`~drake_grasp.sim.scene.SceneConfig`) after its checks (GraspInputError names the
    bad value)."""
    return config.validated(*resolve(config, hand))


def build_scene(config=None, hand: Hand | None = None, **options):
    """The scene of ``config`` (:func:`drake_grasp.sim.scene.build_scene`; ``options``: its
    controller factories and ``meshcat``)."""
    from drake_grasp.sim.scene import SceneConfig
    from drake_grasp.sim.scene import build_scene as build

    config = config or SceneConfig()
    hand, opening = resolve(config, hand)
    return build(config, hand=hand, rest_opening=opening, **options)


def run_grasp_trial(trial, hand: Hand | None = None):
    """Simulate ``trial`` (:func:`drake_grasp.sim.trial.run_grasp_trial`): physics failures
    come back as ``status``, input errors raise GraspInputError before anything is simulated."""
    from drake_grasp.sim.trial import run_grasp_trial as run

    return run(trial, *resolve(trial, hand))


def run_trial_and_report(trial, out_dir, hand: Hand | None = None):
    """Run ``trial`` with a Meshcat recording; write ``replay.html``, ``summary.json``,
    ``summary.txt`` and ``logs.csv`` into ``out_dir``; return the result."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    trial.replay_path = str(out / "replay.html")
    result = run_grasp_trial(trial, hand)
    summary = result.summary()
    summary["trial"] = asdict(trial)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    result.logs.to_csv(out / "logs.csv", index=False)
    lines = [f"{key}: {value}" for key, value in result.summary().items()]
    (out / "summary.txt").write_text("\n".join(lines) + "\n")
    return result


__all__ = [
    "build_scene",
    "grasp_object",
    "resolve",
    "rest_opening",
    "run_grasp_trial",
    "run_trial_and_report",
    "validated",
]
