"""Every registered hand, and one defined only by a description file in the tests, gives
the hand-agnostic trial a closing and a driver that satisfy :mod:`drake_grasp.sim.contracts`.

Nothing is simulated: the closing is built for a default trial of the hand (it checks the
grasp, computes the grasp pose), the driver comes out of the hand's built scene. The check
is structural (``isinstance`` with the runtime-checkable Protocols: every member present)
and by signature (each method accepts the Protocol's arguments).
"""

from __future__ import annotations

import inspect
from types import SimpleNamespace

import pytest

from drake_grasp.hands import HANDS, load_hand
from drake_grasp.sim.contracts import Closing, Driver, Hand
from drake_grasp.trials import rest_opening, validated
from tests.hand_files import write_wide_jaw


def _protocol_methods(protocol) -> dict[str, inspect.Signature]:
    return {
        name: inspect.signature(member)
        for name, member in vars(protocol).items()
        if callable(member) and not name.startswith("_")
    }


def _check(obj, protocol) -> None:
    assert isinstance(obj, protocol), (
        f"{type(obj).__name__} lacks "
        f"{[m for m in protocol.__protocol_attrs__ if not hasattr(obj, m)]}"
        if hasattr(protocol, "__protocol_attrs__")
        else type(obj).__name__
    )
    for name, sig in _protocol_methods(protocol).items():
        params = [p for p in sig.parameters.values() if p.name != "self"]
        args = [object()] * sum(p.default is inspect.Parameter.empty for p in params)
        try:
            inspect.signature(getattr(obj, name)).bind(*args)
        except TypeError as err:
            raise AssertionError(f"{type(obj).__name__}.{name} does not take {sig}: {err}") from err


def test_the_protocols_name_what_the_trial_calls():
    # The members the hand-agnostic code relies on (sim/trial.py, trial_runner.py,
    # protocols.py); a misspelt or dropped member here would let a closing pass unchecked.
    assert set(_protocol_methods(Closing)) == {
        "force_controller_factory",
        "residual_controller_factory",
        "place",
        "close",
        "after_close",
    }
    assert set(Closing.__annotations__) == {
        "R_WH",
        "target_residual",
        "penetration",
        "back_off",
        "report",
    }
    assert set(_protocol_methods(Driver)) == {
        "palm_reference",
        "set_palm_segment",
        "set_palm_samples",
        "observe",
        "commanded_forces",
    }


#: The hand-agnostic modules of sim/, which take the resolved hand as a sim.contracts.Hand.
HAND_AGNOSTIC = ("trial", "trial_types", "scene", "object_spec", "trial_runner", "protocols")


def _hand_members_used(module: str) -> set[str]:
    """The attributes ``module`` reads of a ``hand`` (``hand.x``, ``self.hand.x``,
    ``scene.hand.x``), from its source."""
    import ast
    import pathlib

    import drake_grasp.sim

    path = pathlib.Path(drake_grasp.sim.__file__).parent / f"{module}.py"
    used = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute):
            owner = node.value
            named_hand = isinstance(owner, ast.Name) and owner.id == "hand"
            if named_hand or (isinstance(owner, ast.Attribute) and owner.attr == "hand"):
                used.add(node.attr)
    return used


def test_the_hand_protocol_names_what_the_hand_agnostic_code_reads():
    used = set().union(*(_hand_members_used(m) for m in HAND_AGNOSTIC))
    assert {"closing", "add_driver", "num_fingers", "stable_rest"} <= used  # the scan sees
    assert used == set(_protocol_methods(Hand)) | set(Hand.__annotations__)


def test_a_class_missing_a_member_or_taking_other_arguments_fails():
    class NoClose:
        R_WH = target_residual = penetration = back_off = 0.0
        report = None

        def force_controller_factory(self):
            return None

        def residual_controller_factory(self):
            return None

        def place(self, runner):
            return None

        def after_close(self, runner, contacts):
            return None

    with pytest.raises(AssertionError):
        _check(NoClose(), Closing)

    class CloseTakesNothing(NoClose):
        def close(self):
            return None

    with pytest.raises(AssertionError, match="close"):
        _check(CloseTakesNothing(), Closing)

    class Complete(NoClose):
        def close(self, runner):
            return None

    _check(Complete(), Closing)


@pytest.fixture(scope="module")
def described_hand(tmp_path_factory) -> str:
    return write_wide_jaw(tmp_path_factory.mktemp("wide_jaw"))


HAND_IDS = [*sorted(HANDS), "wide_jaw.yaml"]


@pytest.fixture(params=HAND_IDS)
def hand_name(request, described_hand) -> str:
    if request.param == "allegro":  # Drake's model package: skipped without a local copy
        request.getfixturevalue("drake_models_path")
    return described_hand if request.param == "wide_jaw.yaml" else request.param


def test_every_registered_hand_and_the_description_file_are_covered(described_hand):
    # The parametrisation is the registry plus the test's own description file.
    assert set(HAND_IDS[:-1]) == set(HANDS)
    assert load_hand(described_hand).name == "wide_jaw"


def test_hand_conforms(hand_name):
    # What sim/ asks of the resolved hand it is given (sim.contracts.Hand).
    _check(load_hand(hand_name), Hand)


def test_closing_conforms(hand_name):
    from drake_grasp.sim.scene import SceneConfig, object_pose_transform
    from drake_grasp.sim.trial_types import GraspTrial

    hand, opening = load_hand(hand_name), rest_opening()
    # The hand's own stand-in grasp at the cube's centre (a top-down pose, or the fingertip
    # hand's pinch targets): a trial every hand takes.
    centre = SimpleNamespace(pose=[0.0, 0.0, 0.0, 0.0])
    fields = hand.standin_grasp(GraspTrial(hand=hand_name).grasp_object(hand, opening), centre)
    trial = GraspTrial(hand=hand_name, **fields).validated(hand, opening)
    X_WO = object_pose_transform(SceneConfig(hand=hand_name).rest_pose(hand, opening))
    _check(hand.closing(trial, trial.grasp_object(hand, opening), X_WO), Closing)


def test_driver_conforms(hand_name):
    from drake_grasp.sim.scene import SceneConfig, build_scene

    hand = load_hand(hand_name)
    scene = build_scene(SceneConfig(hand=hand_name), hand=hand, rest_opening=rest_opening())
    _check(scene.driver, Driver)


def test_a_resolved_hand_is_not_looked_up_again(monkeypatch):
    # sim/ takes the hand its caller resolved: validating the trial, building its scene and
    # its closing call the registry's factory no more (load_hand("panda") builds a new
    # PandaHand from its model each time it is called).
    from drake_grasp.hands import HANDS
    from drake_grasp.sim.scene import SceneConfig, build_scene, object_pose_transform
    from drake_grasp.sim.trial_types import GraspTrial

    calls = []
    factory = HANDS["panda"]
    monkeypatch.setitem(HANDS, "panda", lambda: calls.append(1) or factory())
    hand, opening = load_hand("panda"), rest_opening()
    assert len(calls) == 1
    trial = GraspTrial(hand="panda").validated(hand, opening)
    config = SceneConfig(hand="panda")
    scene = build_scene(config, hand=hand, rest_opening=opening)
    X_WO = object_pose_transform(config.rest_pose(hand, opening))
    hand.closing(trial, trial.grasp_object(hand, opening), X_WO)
    assert len(calls) == 1
    assert scene.hand is hand
    # A caller with the spec only resolves it above sim/ (drake_grasp.trials), once.
    validated(GraspTrial(hand="panda"))
    assert len(calls) == 2
