"""Description files of the closing families that need Python (drake_grasp/hands/families.py):
models/robotiq_2f_85.yaml (``linkage``) and models/three_finger.yaml (``radial``) give the
hands ``load_hand("robotiq_2f_85")`` and ``load_hand("three_finger")`` give, number for number;
a bad family or a bad field is a GraspInputError naming it. The slow test holds the cube with
the 2F-85 loaded from its file (the setup of tests/test_robotiq.py's bracket)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.model_io.packages import models_directory, resolve_url


def shipped_file(name: str) -> str:
    return str(models_directory() / name)


def test_the_2f85_file_is_the_named_hand():
    from drake_grasp.hands.robotiq import MODEL_URL, LinkageSpec

    described = load_hand(shipped_file("robotiq_2f_85.yaml"))
    named = load_hand("robotiq_2f_85")
    # The file states LinkageSpec's values for the shipped hand; only the URL's spelling
    # differs (a path relative to the file), and it is the same model file.
    assert dataclasses.replace(described.spec, model_url=MODEL_URL) == LinkageSpec()
    assert resolve_url(described.model_url).resolve() == resolve_url(named.model_url).resolve()
    for key in (
        "name",
        "base_body",
        "finger_joints",
        "finger_bodies",
        "finger_labels",
        "finger_travel",
        "max_force",
        "joint_range",
        "effort",
        "standin_squeeze_range",
        "contact_model",
    ):
        assert getattr(described, key) == getattr(named, key), key
    np.testing.assert_array_equal(described.grasp_centre, named.grasp_centre)
    np.testing.assert_array_equal(described.X_HG, named.X_HG)
    np.testing.assert_array_equal(described.top_down_rotation(), named.top_down_rotation())
    assert described.contact_body_groups() == named.contact_body_groups()
    for q in (0.0, 0.4, 0.8):  # the pads over the stroke
        for mine, theirs in zip(described.sides, named.sides):
            np.testing.assert_array_equal(mine.pad_at(q), theirs.pad_at(q))
        assert described.half_opening(q) == named.half_opening(q)
        assert described.joint_positions(q) == named.joint_positions(q)
    assert sorted(described.pose_conventions) == sorted(named.pose_conventions) == ["graspgen"]
    for name, X_HA in named.pose_conventions.items():
        np.testing.assert_array_equal(described.pose_conventions[name], X_HA)


def test_the_three_finger_file_is_the_named_hand():
    described = load_hand(shipped_file("three_finger.yaml"))
    named = load_hand("three_finger")
    assert type(described) is type(named)
    assert resolve_url(described.model_url).resolve() == resolve_url(named.model_url).resolve()
    # Everything but the URL's spelling is the same hand (the dataclass' fields).
    assert dataclasses.replace(described, model_url=named.model_url) == named
    assert described.finger_travel == 0.08 and described.max_force == 200.0  # the SDF's
    np.testing.assert_array_equal(described.grasp_centre_H(), named.grasp_centre_H())
    np.testing.assert_array_equal(described.top_down_rotation(), named.top_down_rotation())
    assert described.standin_squeeze_range == named.standin_squeeze_range


def write(tmp_path, text: str) -> str:
    """The description ``text`` as tmp_path/hand.yaml, its model path made absolute (the
    shipped model, read where it is)."""
    path = tmp_path / "hand.yaml"
    path.write_text(text.replace("\nmodel: ", f"\nmodel: {models_directory()}/"))
    return str(path)


def shipped_text(name: str) -> str:
    return (models_directory() / name).read_text()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("family: linkage", "family: cam"), r"family: unknown closing family 'cam'"),
        (("family: linkage", "family: [linkage]"), r"family must be a string"),
        (("pad_prefix: pad_", "pad_prefix: pad_\nfingers: []"), r"unknown fields \['fingers'\]"),
        (("driving_joint: finger_joint", "driving_joint: [1]"), r"driving_joint must be a str"),
        (("[20.0, 235.0]", "[235.0, 20.0]"), r"grip_force_range: \[low, high\]"),
        (
            ("  - [finger_joint, left_inner_knuckle, left_inner_finger]", "  - [finger_joint]"),
            r"sides\[1\]: ",
        ),
        (("finger_labels: [right, left]", "finger_labels: [right]"), r"finger_labels: one entry"),
        (("  finger_joint: 1.0\n", ""), r"joint_multipliers: no entry for the driving joint"),
        (("name: robotiq_2f_85", "name: ''"), r"name: the description names no hand"),
        (("robotiq_2f_85/robotiq_2f_85.sdf\n", "missing.sdf\n"), r"model file not found"),
    ],
)
def test_a_bad_linkage_file_names_the_field(tmp_path, edit, message):
    text = shipped_text("robotiq_2f_85.yaml")
    assert text.count(edit[0]) == 1
    with pytest.raises(GraspInputError, match=message):
        load_hand(write(tmp_path, text.replace(*edit)))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("name: three_finger", "name: three_finger\nsides: []"), r"unknown fields \['sides'\]"),
        (("family: radial", "family: prismatic"), r"fingers: the prismatic family has two"),
        (("name: three_finger", "name: 3"), r"name must be a string"),
    ],
)
def test_a_bad_radial_file_names_the_field(tmp_path, edit, message):
    text = shipped_text("three_finger.yaml")
    assert text.count(edit[0]) == 1
    with pytest.raises(GraspInputError, match=message):
        load_hand(write(tmp_path, text.replace(*edit)))


def test_describe_builds_the_prismatic_family_only():
    from drake_grasp.hands.description import HandDescription, describe

    with pytest.raises(GraspInputError, match=r"family: describe\(\) builds the prismatic"):
        describe(HandDescription(name="x", family="linkage"))


@pytest.mark.slow
def test_the_2f85_from_its_file_holds_the_cube():
    """One grasp of tests/test_robotiq.py's bracket (+x, 1.08 f*), the hand given by its file:
    held, the pads' normal forces the squeeze, every pad sphere touching, centred."""
    from drake_grasp import GraspTrial, run_grasp_trial
    from tests.test_robotiq import F_STAR, MASS, MU, SHORT, SIDE_APPROACHES, centred_pose

    path = shipped_file("robotiq_2f_85.yaml")
    pose = centred_pose(load_hand(path), *SIDE_APPROACHES["+x"])
    held = run_grasp_trial(
        GraspTrial(
            hand=path,
            scene="free",
            mass=MASS,
            friction=MU,
            hand_pose=pose,
            squeeze_force=1.08 * F_STAR,
            **SHORT,
        )
    )
    assert held.status == "ok" and held.held, held.summary()
    assert held.slip < 2e-4 and held.slip_angle < math.radians(0.5), held.summary()
    np.testing.assert_allclose(held.normal_forces, 1.08 * F_STAR, rtol=0.02)
    points = np.vstack([c.points.positions for c in held.hold_contacts])
    assert len(points) == 24
    np.testing.assert_allclose(points.mean(axis=0), 0.0, atol=5e-4)


def test_the_pages_linkage_file_is_the_shipped_one():
    """docs/hands.md "The closing families" shows models/robotiq_2f_85.yaml: the same data."""
    import re
    from pathlib import Path

    import yaml

    page = (Path(__file__).resolve().parents[1] / "docs" / "hands.md").read_text()
    section = page.split("**The closing families.**", 1)[1].split("\n### ", 1)[0]
    (block,) = re.findall(r"```yaml\n(.*?)```", section, re.S)
    assert yaml.safe_load(block) == yaml.safe_load(shipped_text("robotiq_2f_85.yaml"))
