"""The nested, typed pipeline config: its YAML round trip, the unknown-key and type errors,
the CLI's flags in their sections, and the options against the fields they pass on."""

import dataclasses
import inspect
import json
import typing

import pytest
import yaml

from drake_grasp.errors import GraspInputError
from drake_grasp.pipeline.config import (
    PipelineConfig,
    PositionOptions,
    TrialOptions,
)

NESTED = """
run:
  object: hexagonal_prism
  hand: parallel_jaw
  grasps: 3
  seed: 7
  out: null
  simulate: false
  mass: 1.5
source:
  policy: standin
position:
  controller: null_space
  centre_on_com: false
  options: {max_escapes: 0, normals: smooth}
force:
  cone: pyramid
  edges: 16
  edge_sweep: [4, 8]
  safety_margin: 0.1
trial:
  time_step: 2e-3
  options: {protocol: shake, max_back_off: 0.01}
  regrasp: {lift_height: 0.0, hold_duration: 0.0}
"""


def _write(tmp_path, text, name="config.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_nested_yaml_file_sets_every_section(tmp_path):
    config = PipelineConfig.from_yaml(_write(tmp_path, NESTED))
    assert (config.run.object, config.run.grasps, config.run.seed) == ("hexagonal_prism", 3, 7)
    assert config.run.out is None and config.run.simulate is False
    assert config.grasp_object().mass == 1.5  # the override reaches the description
    assert config.source.policy == "standin" and config.initial_policy is None
    assert (config.position.controller, config.position.centre_on_com) == ("null_space", False)
    assert config.position.options.given() == {"max_escapes": 0, "normals": "smooth"}
    assert (config.force.cone, config.force.edges) == ("pyramid", 16)
    assert config.force.edge_sweep == (4, 8)  # a YAML list read as the tuple field
    assert config.trial.time_step == 2e-3  # "2e-3" is a string to PyYAML, a number here
    assert config.trial.protocol == "shake"
    # The trials get the run's object and the section's settings; the regrasp its own.
    fields = config.trial_fields()
    assert (fields["object"], fields["mass"], fields["time_step"]) == ("hexagonal_prism", 1.5, 2e-3)
    assert (fields["protocol"], fields["max_back_off"]) == ("shake", 0.01)
    regrasp = config.regrasp_fields()
    assert (regrasp["lift_height"], regrasp["hold_duration"]) == (0.0, 0.0)
    assert regrasp["lift_duration"] == config.trial.lift_duration  # not set: the section's
    # Defaults where the file says nothing.
    assert config.trial.hold_duration == 1.0 and config.force.objective == "seed"


def test_the_yaml_round_trip_gives_the_same_config(tmp_path):
    config = PipelineConfig.from_yaml(_write(tmp_path, NESTED))
    settings = json.loads(json.dumps(dataclasses.asdict(config)))
    again = PipelineConfig.from_yaml(_write(tmp_path, yaml.safe_dump(settings), "again.yaml"))
    assert again == config
    # The defaults too: an empty file is the default config.
    assert PipelineConfig.from_yaml(_write(tmp_path, "", "empty.yaml")) == PipelineConfig()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("runs: {grasps: 2}\n", r"PipelineConfig has unknown fields \['runs'\]"),
        ("run: {grasp: 2}\n", r"run has unknown fields \['grasp'\]"),
        ("trial: {options: {bogus: 1}}\n", r"trial\.options has unknown fields \['bogus'\]"),
        ("trial: {regrasp: {lift: 0}}\n", r"trial\.regrasp has unknown fields \['lift'\]"),
        ("position: {options: {gain: 2}}\n", r"position\.options has unknown fields \['gain'\]"),
        ("run: {grasps: many}\n", r"run\.grasps must be an integer, got 'many'"),
        ("force: {edge_sweep: 4}\n", r"force\.edge_sweep must be a list of integers, got 4"),
        ("run: 3\n", r"run must be a mapping of RunSection fields, got 3"),
        ("- run\n", "must be a mapping of PipelineConfig fields"),
    ],
)
def test_an_unknown_key_or_a_wrong_type_is_named(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(GraspInputError, match=message) as error:
        PipelineConfig.from_yaml(path)
    assert str(path) in str(error.value)


def test_a_section_checks_its_values_after_its_types():
    with pytest.raises(GraspInputError, match="objective"):
        PipelineConfig.from_mapping({"force": {"objective": "bogus"}})
    with pytest.raises(GraspInputError, match="run must be a RunSection"):
        PipelineConfig(run={"grasps": 2})  # Python callers pass the section dataclasses


def test_the_cli_flags_map_into_the_sections():
    from drake_grasp.cli import _run_config, build_parser

    flags = ["--grasps", "4", "--seed", "2", "--object", "hexagonal_prism", "--mass", "1.2"]
    flags += ["--no-centre", "--no-simulation", "--meshcat", "--policy", "standin", "--out", "o"]
    args = build_parser().parse_args(["run", *flags])
    config = _run_config(args, PipelineConfig)
    run = config.run
    assert (run.grasps, run.seed, run.object, run.mass, run.out) == (
        4,
        2,
        "hexagonal_prism",
        1.2,
        "o",
    )
    assert run.simulate is False and run.meshcat is True
    assert config.position.centre_on_com is False
    assert config.source.policy == "standin"
    assert config.trial.options.given() == {"meshcat": True}


def test_the_options_are_fields_of_what_they_configure():
    """Every TrialOptions field is a GraspTrial field of the same type (None: not set), every
    PositionOptions field a parameter of optimize_contact_positions or its controller."""
    from drake_grasp.position.controller import ContactPositionController
    from drake_grasp.position.optimize import optimize_contact_positions
    from drake_grasp.sim.trial import GraspTrial

    trial_types = typing.get_type_hints(GraspTrial)
    for name, kind in typing.get_type_hints(TrialOptions).items():
        assert name in trial_types
        assert kind == trial_types[name] | None, name
    parameters = set(inspect.signature(optimize_contact_positions).parameters)
    parameters |= set(inspect.signature(ContactPositionController).parameters)
    assert set(typing.get_type_hints(PositionOptions)) <= parameters


def test_a_results_folder_keeps_the_flat_identity_names(tmp_path):
    """The manifest's identity keeps one name per setting, so a folder written before the
    sections existed resumes without a mismatch."""
    from drake_grasp.pipeline.journal import IDENTITY_FIELDS, run_identity

    config = PipelineConfig.from_yaml(_write(tmp_path, NESTED))
    identity = run_identity(config)
    assert set(identity) == set(IDENTITY_FIELDS)
    assert identity["seed"] == 7 and identity["position_controller"] == "null_space"
    assert identity["trial_time_step"] == 2e-3 and identity["edge_sweep"] == [4, 8]
    assert identity["trial_options"] == {"protocol": "shake", "max_back_off": 0.01}
    assert identity["regrasp_options"] == {"lift_height": 0.0, "hold_duration": 0.0}
    default = run_identity(PipelineConfig())
    assert default["regrasp_options"] == {
        "lift_height": 0.0,
        "lift_duration": 0.01,
        "hold_duration": 0.0,
    }
    assert default["position_options"] == {} and default["trial_options"] == {}
