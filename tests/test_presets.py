"""Protocol presets (drake_grasp.field.presets): each against its source's numbers, typed
loading, round trips, and the label command's use of them. No simulation here: the loads
the simulation applies are measured in tests/test_preset_loads.py."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_grasp.cli import main
from drake_grasp.errors import GraspInputError
from drake_grasp.field.label import LabelOptions, options_preset, row_from_result
from drake_grasp.field.label_task import LabelTask, trial_for
from drake_grasp.field.presets import (
    PRESET_NAMES,
    Preset,
    load_preset,
    preset_path,
    with_params,
)
from drake_grasp.field.protocols import LABEL_TRIAL, PROTOCOLS
from drake_grasp.sim.graded import GRADED_COLUMNS
from drake_grasp.sim.protocols import Disturb6, ProtocolOutcome, Shake


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_every_shipped_preset_loads_and_round_trips(name, tmp_path):
    preset = load_preset(name)
    assert preset.name == name and preset.column == f"held_{name}"
    assert preset.source, f"{name} names no source"
    assert preset_path(name).is_file()
    copy = tmp_path / f"{name}.yaml"
    copy.write_text(preset.to_yaml(), encoding="utf-8")
    assert load_preset(copy) == preset  # every field, nulls included
    if not preset.fitted:
        assert preset.fit == "", f"{name} is not a fit but says how it was fitted"


def _flat(value, prefix=""):
    """A preset's fields as {dotted name: value} (nested settings flattened)."""
    out = {}
    for key, item in value.items():
        if isinstance(item, dict):
            out.update(_flat(item, f"{prefix}{key}."))
        else:
            out[prefix + key] = item
    return out


#: The fields a fit of ``acronym`` may change from ``shake`` (docs/labelling.md, "The
#: `acronym` preset is a fit"), and the ones that only describe it.
ACRONYM_FREE = ("friction", "gravity", "object_during_closing", "shake.translation_stroke")
DESCRIPTIVE = ("name", "description", "source", "fitted", "fit")


def test_the_shipped_acronym_changes_only_its_free_parameters_and_only_when_fitted():
    """Everything but acronym's free parameters is shake's physics. Fitted, its ``fit`` names
    the data and every free parameter at the value the file holds (an edit of one without the
    other fails here); not fitted (its fit did not transfer, docs/labelling.md), it changes
    none of them and claims no fit."""
    acronym, shake = load_preset("acronym"), load_preset("shake")
    fitted, base = _flat(dataclasses.asdict(acronym)), _flat(dataclasses.asdict(shake))
    changed = {k for k in fitted if fitted[k] != base[k]} - set(DESCRIPTIVE)
    assert changed <= set(ACRONYM_FREE), f"acronym changed non-free fields {changed}"
    if acronym.fitted:
        assert "acronym_fit.py" in acronym.fit
        assert "Table_99cf659ae2fe4b87b72437fd995483b" in acronym.fit  # the calibration table
        for key in ACRONYM_FREE:
            shown = "null" if fitted[key] is None else fitted[key]
            assert f"{key} = {shown}" in acronym.fit, f"fit does not state {key} = {shown}"
    else:
        assert not changed, f"an unfitted acronym changed {changed} from shake"
        assert acronym.fit == "" and "not fitted" in acronym.description
    task = LabelTask(1, 1, np.eye(4).tolist(), 1, "cube", 1.0, None, None, "panda", "x", 20.0)
    trial = trial_for(task, acronym, 20.0)
    assert trial.shake.translation_stroke == acronym.shake.translation_stroke
    assert trial.object_during_closing == acronym.object_during_closing


def test_the_old_protocols_are_their_presets():
    """lift, shake and disturb6 as presets describe what ProtocolSpec always described."""
    for name in ("lift", "shake", "disturb6"):
        spec, old = load_preset(name).spec(), PROTOCOLS[name]
        for attribute in ("gravity", "lift_height", "acceleration", "force_duration", "shake"):
            assert getattr(spec, attribute) == getattr(old, attribute), (name, attribute)
        np.testing.assert_allclose(spec.force_directions or [0], old.force_directions or [0])
        assert spec.max_displacement == old.max_displacement
        assert spec.max_rotation == pytest.approx(old.max_rotation) or old.max_rotation is None
    bench, disturb6 = load_preset("dexgraspbench"), load_preset("disturb6")
    assert dataclasses.replace(bench, name="disturb6", description="", source="") == (
        dataclasses.replace(disturb6, description="", source="")
    )


def test_graspgen_is_graspdatagens_defaults():
    """NVlabs/GraspDataGen grasp_sim.py: default_fps 250, default_force_magnitude 1.0 (G),
    default_initial_grasp_duration 1.0 s, default_tug_sequences five [0.5 s, dir, 1.0];
    gravity off; success = both fingers in contact, no motion threshold."""
    preset = load_preset("graspgen")
    assert preset.protocol == "disturb6" and not preset.spec().gravity
    assert preset.time_step == pytest.approx(1 / 250)
    push = preset.pushes.to_sim()
    assert push.acceleration == pytest.approx(1.0 * 9.81) and push.duration == 0.5
    assert push.frame == "hand" and preset.success == "all_fingers"
    assert push.max_translation is None and push.max_rotation_deg is None
    s5 = math.sqrt(5.0)
    expected = [[0, 0, 1], [0, 2 / s5, 1 / s5], [0, -2 / s5, 1 / s5], [2 / s5, 0, 1 / s5]]
    expected.append([-2 / s5, 0, 1 / s5])
    np.testing.assert_allclose([d for _, d in push.unit_directions()], expected)
    # initial_grasp_duration: the pulls begin 1 s after the fingers start closing (measured in
    # tests/test_preset_loads.py)
    assert push.start_after_close == 1.0 and push.settle == 0.0
    forces = push.forces(0.2)  # m |g| along each: 0.2 x 9.81 = 1.962 N
    np.testing.assert_allclose([np.linalg.norm(f) for _, f in forces], 1.962)


def test_dexgraspnet_is_isaac_validators_settings():
    """PKU-EPIC/DexGraspNet isaac_validator.py: gravity (0, -9.8, 0) in a world the hand and
    object are turned in by six test rotations (Isaac quaternions x, y, z, w); in the object's
    frame gravity is R^T (0, -9.8, 0). sim_step 100 at dt 1/60; friction 3 on both."""
    preset = load_preset("dexgraspnet")
    push = preset.pushes.to_sim()
    source_rotations = [
        Rotation.identity(),
        Rotation.from_rotvec([0, 0, math.pi]),
        Rotation.from_rotvec([0, 0, 0.5 * math.pi]),
        Rotation.from_rotvec([0, 0, -0.5 * math.pi]),
        Rotation.from_rotvec([0.5 * math.pi, 0, 0]),
        Rotation.from_rotvec([-0.5 * math.pi, 0, 0]),
    ]
    gravity_O = [r.inv().apply([0.0, -9.8, 0.0]) for r in source_rotations]
    forces = push.forces(1.0)  # in the object frame (R_WF = I)
    assert push.frame == "object"
    np.testing.assert_allclose([f for _, f in forces], gravity_O, atol=1e-12)
    assert push.duration == pytest.approx(100 / 60)
    assert preset.friction == 3.0 and preset.success == "any_contact"
    assert push.max_translation is None and push.max_rotation_deg is None


def test_disturb6_frames_turn_the_pushes():
    """A direction in a frame F becomes R_WF d in W (here F turned 90 degrees about z)."""
    push = Disturb6(directions=[[1, 0, 0], [0, 0, 2]], frame="hand")
    R = Rotation.from_rotvec([0, 0, math.pi / 2]).as_matrix()
    (_, a), (_, b) = push.forces(2.0, R)
    np.testing.assert_allclose(a, [0.0, 20.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(b, [0.0, 0.0, 20.0], atol=1e-12)
    default = Disturb6().forces(1.0)  # today's disturb6 unchanged
    assert [label for label, _ in default] == ["+x", "-x", "+y", "-y", "+z", "-z"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name: x\nbogus: 1\n", "unknown fields \\['bogus'\\]"),
        ("name: x\npushes:\n  duration: fast\n", "pushes.duration must be a number"),
        ("name: x\nshake:\n  cycles: 1.5\n", "shake.cycles must be an integer"),
        ("name: x\nprotocol: wiggle\n", "protocol must be one of"),
        ("name: x\npushes:\n  frame: elbow\n", "frame must be one of"),
        ("name: x\npushes:\n  directions: [[0, 0, 0]]\n", "directions\\[0\\] must be finite"),
        ("name: x\nprotocol: shake\nsuccess: any_contact\n", "needs protocol 'disturb6'"),
        ("name: x\nfriction: -1\n", "friction must be > 0"),
        ("name: x\ngravity: -9.81\n", "gravity must be >= 0"),
        ("name: 'a b'\n", "preset name must be"),
        ("name: x\nfitted: true\n", "fitted is true but fit is empty"),
        ("name: x\nfitted: true\nfit: '  '\n", "fitted is true but fit is empty"),
    ],
)
def test_a_bad_preset_file_is_a_typed_error_naming_it(tmp_path, text, message):
    path = tmp_path / "mine.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(GraspInputError, match=message):
        load_preset(path)


def test_unknown_preset_name():
    with pytest.raises(GraspInputError, match="unknown protocol 'wiggle'"):
        load_preset("wiggle")


def test_with_params_sets_nested_fields_typed():
    preset = with_params(
        load_preset("acronym"),
        {"friction": 0.6, "shake.translation_stroke": 0.02, "object_during_closing": "held"},
    )
    assert preset.friction == 0.6 and preset.shake.translation_stroke == 0.02
    assert preset.shake.to_sim().legs()[0].stroke == 0.02
    with pytest.raises(GraspInputError, match=r"unknown preset parameter 'shake\.nope'"):
        with_params(preset, {"shake.nope": 1})
    with pytest.raises(GraspInputError, match="must be a number"):
        with_params(preset, {"friction": "slippery"})


def test_preset_defaults_are_the_simulations_defaults():
    """One home per number: a preset that leaves a field out gets the simulation's value."""
    bare = Preset(name="bare")
    assert bare.shake.to_sim() == Shake() and bare.pushes.to_sim() == Disturb6()
    assert bare.time_step == LABEL_TRIAL["time_step"]


def test_print_protocol_and_a_users_copy_on_the_command_line(tmp_path, capsys):
    assert main(["label", "--print-protocol", "graspgen"]) == 0
    text = capsys.readouterr().out
    mine = tmp_path / "mine.yaml"
    mine.write_text(text.replace("name: graspgen", "name: mine"), encoding="utf-8")
    preset = options_preset(LabelOptions(protocol=str(mine)))
    assert preset.name == "mine" and preset.column == "held_mine"
    assert dataclasses.replace(preset, name="graspgen") == load_preset("graspgen")
    mine.write_text("name: mine\nbogus: 2\n", encoding="utf-8")
    assert main(["label", "--print-protocol", str(mine)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bogus" in err[0]
    assert main(["label", "x.h5", "--protocol", str(mine)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown fields ['bogus']" in err[0]


def test_label_tasks_take_the_presets_friction_and_column(tmp_path):
    """dexgraspnet's mu = 3 reaches the tasks; --friction wins over it; the tasks carry the
    preset (a user's file is read once, in the parent)."""
    import pandas as pd

    from drake_grasp.field import read_grasps
    from drake_grasp.field.label import build_tasks

    poses = np.tile(np.eye(4), (2, 1, 1))
    poses[:, 2, 3] = -0.15
    path = tmp_path / "g.csv"
    frame = pd.DataFrame(
        poses.reshape(2, 16), columns=[f"m{i}{j}" for i in range(4) for j in range(4)]
    )
    frame.insert(0, "grasp_id", [0, 1])
    frame.to_csv(path, index=False)
    grasps = read_grasps(str(path))
    base = {"object": "cube", "hand": "panda"}
    tasks = build_tasks(grasps, LabelOptions(protocol="dexgraspnet", **base))
    assert {t.friction for t in tasks} == {3.0} and {t.protocol for t in tasks} == {"dexgraspnet"}
    assert tasks[0].preset == load_preset("dexgraspnet")
    tasks = build_tasks(grasps, LabelOptions(protocol="dexgraspnet", friction=0.4, **base))
    assert {t.friction for t in tasks} == {0.4}


def _result(forces, failed_at=None, held=False):
    from types import SimpleNamespace

    return SimpleNamespace(
        held=held,
        status="ok",
        contacts=[],
        normal_forces=np.asarray(forces, dtype=float),
        outcome=ProtocolOutcome(displacement=0.01, rotation=0.01, failed_at=failed_at),
        penetration_initial=0.0,
        **dict.fromkeys(GRADED_COLUMNS, 0.0),
    )


def test_any_contact_rule_holds_with_one_finger_touching():
    """DexGraspNet's rule: any hand-object contact at the end; GraspGen's (and ours): every
    finger. 0.5 N is the trial's HELD_FORCE."""
    from drake_grasp.field.label import LabelTask
    from drake_grasp.objects.load import load_object

    cube = load_object("cube")
    preset = load_preset("dexgraspnet")
    task = LabelTask(1, 1, np.eye(4).tolist(), 0, "cube", 1.0, None, 3.0, "panda", "x", 20.0)
    one = _result([2.0, 0.0])
    row = row_from_result(task, preset.spec(), one, cube, 20.0, None, "any_contact")
    assert row["held_dexgraspnet"] is True
    row = row_from_result(task, preset.spec(), one, cube, 20.0, None, "all_fingers")
    assert row["held_dexgraspnet"] is False
    none = _result([0.4, 0.1])
    row = row_from_result(task, preset.spec(), none, cube, 20.0, None, "any_contact")
    assert row["held_dexgraspnet"] is False
    dropped = _result([2.0, 2.0], failed_at="disturbobject[0,-1,0]")
    row = row_from_result(task, preset.spec(), dropped, cube, 20.0, None, "any_contact")
    assert row["held_dexgraspnet"] is False


def test_refine_refuses_a_preset_whose_numbers_it_cannot_validate(tmp_path):
    """--refine's pipeline validates with the mechanism's default numbers: a preset that
    changes them (graspgen's tugs) is refused; one that changes only the name is not."""
    from drake_grasp.field.label import build_tasks

    assert load_preset("dexgraspbench").simulates_defaults()
    assert load_preset("acronym").simulates_defaults()  # a fit changes the friction at most
    assert not load_preset("graspgen").simulates_defaults()
    assert not load_preset("dexgraspnet").simulates_defaults()
    with pytest.raises(GraspInputError, match="--refine validates"):
        build_tasks(None, LabelOptions(protocol="graspgen", refine=True))


def test_a_users_copy_is_its_whole_content_in_the_runs_identity(tmp_path):
    """--resume compares identities: a shipped preset is its name; a user's file is all of
    its fields, so an edited copy under the same name is another protocol."""
    from drake_grasp.field.label import _protocol_identity

    assert _protocol_identity(load_preset("graspgen")) == "graspgen"
    edited = with_params(load_preset("graspgen"), {"pushes.duration": 0.25})
    identity = _protocol_identity(edited)
    assert identity["name"] == "graspgen" and identity["pushes"]["duration"] == 0.25


def test_the_presets_closing_mode_reaches_the_trial():
    """object_during_closing is one of the acronym fit's free parameters: it must arrive."""
    from drake_grasp.field.label_task import LabelTask, trial_for

    held = with_params(load_preset("acronym"), {"object_during_closing": "held"})
    task = LabelTask(1, 1, np.eye(4).tolist(), 1, "cube", 1.0, None, None, "panda", "x", 20.0)
    trial = trial_for(task, held, 20.0)
    assert trial.object_during_closing == "held" and trial.protocol == "shake"
    assert trial_for(task, load_preset("acronym"), 20.0).object_during_closing == "free"


def test_the_presets_gravity_reaches_the_trial_and_its_scene():
    """gravity is one of the acronym fit's free parameters (FleX's grasp scenes run
    weightless): a preset's value is the trial's and the scene's; null keeps 9.81; disturb6
    runs without gravity whatever the trial says; a negative one is a typed error."""
    from drake_grasp.field.label_task import LabelTask, trial_for
    from drake_grasp.hands import load_hand
    from drake_grasp.sim.trial import scene_config_of
    from drake_grasp.trials import rest_opening

    task = LabelTask(1, 1, np.eye(4).tolist(), 1, "cube", 1.0, None, None, "panda", "x", 20.0)
    weightless = trial_for(task, with_params(load_preset("acronym"), {"gravity": 0.0}), 20.0)
    assert weightless.gravity == 0.0 and scene_config_of(weightless).gravity == 0.0
    default = trial_for(task, load_preset("acronym"), 20.0)
    assert default.gravity == 9.81 and scene_config_of(default).gravity == 9.81
    pushed = trial_for(task, with_params(load_preset("graspgen"), {"gravity": 9.81}), 20.0)
    assert scene_config_of(pushed).gravity == 0.0
    bad = dataclasses.replace(default, gravity=-1.0)
    with pytest.raises(GraspInputError, match="gravity"):
        bad.validated(load_hand("panda"), rest_opening())
