"""A hand as data: a two-finger gripper defined only by a description file in the tests.

The gripper (tests/hand_files.py, ``wide_jaw``) has fingers that are not alike (one turned
180 degrees, travelling over [-0.055, 0]; the other over [0, 0.055] along -1 0 0; efforts 80
and 100 N), pointing along +H_y. Every number the description's reader derives is compared
with the one written down by hand in hand_files.py; the errors name the field. The slow test
is the conformance test: the 2 kg cube's two-finger bound f* = m g / (2 mu) = 29.73 N (mu =
0.33, the cube's) brackets the squeeze that holds it, top down.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import DescribedHand, load_hand, resolve_hand_spec
from tests.hand_files import WIDE_JAW_YAML, write_wide_jaw

F_STAR = 2.0 * 9.81 / (2 * 0.33)


@pytest.fixture()
def wide_jaw(tmp_path) -> str:
    return write_wide_jaw(tmp_path)


def test_the_description_reads_travel_effort_axes_and_grasp_frame(wide_jaw):
    hand = load_hand(wide_jaw)
    assert isinstance(hand, DescribedHand) and hand.name == "wide_jaw"
    assert hand.finger_joints == ("left_finger_sliding_joint", "right_finger_sliding_joint")
    assert hand.finger_bodies == ("left_finger", "right_finger")
    assert hand.finger_travel == pytest.approx(0.055)
    assert hand.max_force == 80.0  # min(80, 100)
    assert hand.signs().tolist() == [-1.0, 1.0]  # the left opens as q falls
    np.testing.assert_allclose(hand.opening_axes, [(1, 0, 0), (-1, 0, 0)], atol=1e-9)
    X_HG = np.eye(4)
    X_HG[:3, :3] = np.column_stack([(1, 0, 0), (0, 0, -1), (0, 1, 0)])
    X_HG[:3, 3] = (0.0, 0.1, 0.0)
    np.testing.assert_allclose(hand.X_HG, X_HG, atol=1e-9)
    np.testing.assert_allclose(hand.grasp_centre_H(), (0.0, 0.1, 0.0), atol=1e-9)
    np.testing.assert_allclose(hand.approach_direction_H(), (0, 1, 0), atol=1e-9)
    assert hand.pad_face_offset == pytest.approx(0.0, abs=1e-9)
    assert hand.standin_squeeze_range == pytest.approx((80 / 7, 160 / 7))
    # Top down: the fingers point down (H_y = -W_z), the left finger towards +W_y.
    R = hand.top_down_rotation()
    np.testing.assert_allclose(R @ (0, 1, 0), (0, 0, -1), atol=1e-9)
    np.testing.assert_allclose(R @ (1, 0, 0), (0, 1, 0), atol=1e-9)
    # The spec a worker gets: the absolute path, which resolves to the same hand.
    assert resolve_hand_spec(wide_jaw) == str(Path(wide_jaw).resolve())


def test_a_given_X_HG_is_checked_against_the_pads(tmp_path):
    good = "X_HG: [[1, 0, 0, 0], [0, 0, 1, 0.1], [0, -1, 0, 0], [0, 0, 0, 1]]\n"
    hand = load_hand(write_wide_jaw(tmp_path, WIDE_JAW_YAML + good))
    np.testing.assert_allclose(hand.X_HG[:3, 3], (0, 0.1, 0))
    moved = "X_HG: [[1, 0, 0, 0], [0, 0, 1, 0.09], [0, -1, 0, 0], [0, 0, 0, 1]]\n"
    with pytest.raises(GraspInputError, match=r"X_HG: its origin is 10.00 mm"):
        load_hand(write_wide_jaw(tmp_path / "..", WIDE_JAW_YAML + moved))


def test_hand_pose_for_targets_is_a_rigid_transform_through_G(wide_jaw):
    hand = load_hand(wide_jaw)
    targets = np.array([[0.03, 0.01, 0.0], [-0.03, -0.01, 0.02]])
    reference = np.eye(4)
    X_OH = hand.hand_pose_for_targets(targets, reference)
    R = X_OH[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    X_OG = X_OH @ hand.X_HG
    np.testing.assert_allclose(X_OG[:3, 3], targets.mean(axis=0), atol=1e-12)
    closing = (targets[0] - targets[1]) / np.linalg.norm(targets[0] - targets[1])
    np.testing.assert_allclose(X_OG[:3, 0], closing, atol=1e-12)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("left_finger_sliding_joint", "no_such_joint"), r"fingers\[0\]\.joint: .*no joint"),
        (('pads: "pad_.*"\n    label: right', 'pads: "tip_.*"'), r"fingers\[1\]\.pads: no coll"),
        (("base_body: body", "base_body: palm"), r"base_body: .*no link 'palm'"),
        (("family: prismatic", "family: cam"), r"family: unknown closing family .cam."),
        (("model: wide_jaw.sdf", "model: missing.sdf"), r"model file not found"),
        (("label: left", "label: left\n    body: right_finger"), r"fingers\[0\]\.body: "),
        (("base_body: body", "base_body: left_finger"), r"base_body: 'left_finger' is not free"),
    ],
)
def test_errors_name_the_field(tmp_path, edit, message):
    with pytest.raises(GraspInputError, match=message):
        load_hand(write_wide_jaw(tmp_path, WIDE_JAW_YAML.replace(*edit)))


def test_fingers_that_open_the_same_way_are_refused(tmp_path):
    text = WIDE_JAW_YAML.replace("right_finger_sliding_joint", "left_finger_sliding_joint")
    with pytest.raises(GraspInputError, match=r"fingers\[1\]\.joint: .* not opposite"):
        load_hand(write_wide_jaw(tmp_path, text))


def test_an_ill_typed_field_is_named(tmp_path):
    text = WIDE_JAW_YAML.replace("joint: left_finger_sliding_joint", "joint: [1]")
    with pytest.raises(GraspInputError, match=r"fingers\[0\]\.joint must be a string"):
        load_hand(write_wide_jaw(tmp_path, text))


@pytest.mark.parametrize(
    ("file", "name"), [("parallel_jaw.yaml", "parallel_jaw"), ("panda.yaml", "panda")]
)
def test_a_shipped_description_matches_its_class(file, name):
    from drake_grasp.model_io.packages import models_directory

    described = load_hand(str(models_directory() / file))
    shipped = load_hand(name)
    assert described.finger_joints == shipped.finger_joints
    assert described.finger_travel == shipped.finger_travel
    assert described.max_force == shipped.max_force
    np.testing.assert_allclose(described.grasp_centre_H(), shipped.grasp_centre_H(), atol=1e-9)
    np.testing.assert_allclose(
        described.approach_direction_H(), shipped.approach_direction_H(), atol=1e-9
    )
    np.testing.assert_allclose(
        described.top_down_rotation(), shipped.top_down_rotation(), atol=1e-12
    )  # from the pad spheres' mean: round-off
    np.testing.assert_allclose(described.opening_axes, shipped.opening_axes, atol=1e-9)
    np.testing.assert_array_equal(described.signs(), shipped.signs())
    assert described.standin_squeeze_range == tuple(shipped.standin_squeeze_range)
    assert described.contact_model == shipped.contact_model
    assert sorted(described.pose_conventions) == sorted(shipped.pose_conventions)
    for name, X_HA in shipped.pose_conventions.items():
        np.testing.assert_array_equal(described.pose_conventions[name], X_HA)


@pytest.mark.slow
def test_conformance_holds_at_1_08_f_star_and_drops_at_0_90(wide_jaw):
    from drake_grasp import GraspTrial, run_grasp_trial

    short = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0}
    held = run_grasp_trial(GraspTrial(hand=wide_jaw, squeeze_force=1.08 * F_STAR, **short))
    dropped = run_grasp_trial(GraspTrial(hand=wide_jaw, squeeze_force=0.9 * F_STAR, **short))
    assert held.status == "ok" and held.held, held.summary()
    np.testing.assert_allclose(held.normal_forces, 1.08 * F_STAR, rtol=0.02)
    assert dropped.status == "ok" and not dropped.held, dropped.summary()


def _page_example(folder: Path) -> str:
    """docs/hands.md's worked example written as the page says: its ``xml`` block as
    my_jaw.sdf, its ``yaml`` block as my_jaw.yaml; the description's path."""
    import re

    page = (Path(__file__).resolve().parents[1] / "docs" / "hands.md").read_text()
    section = page.split("### A worked example", 1)[1].split("\n### ", 1)[0]
    (sdf,) = re.findall(r"```xml\n(.*?)```", section, re.S)
    (yaml_text,) = re.findall(r"```yaml\n(.*?)```", section, re.S)
    (folder / "my_jaw.sdf").write_text(sdf)
    (folder / "my_jaw.yaml").write_text(yaml_text)
    return str(folder / "my_jaw.yaml")


def test_the_docs_worked_example_reads_as_the_page_says(tmp_path):
    hand = load_hand(_page_example(tmp_path))
    assert (hand.finger_travel, hand.max_force) == (0.04, 60.0)
    assert hand.signs().tolist() == [1.0, -1.0]
    X_HG = np.eye(4)
    X_HG[2, 3] = 0.12  # x = H_x, y = H_y, z = H_z
    np.testing.assert_allclose(hand.X_HG, X_HG, atol=1e-9)


@pytest.mark.slow
def test_the_docs_worked_example_holds_at_1_08_f_star_and_drops_at_0_90(tmp_path):
    from drake_grasp import GraspTrial, run_grasp_trial

    path = _page_example(tmp_path)
    short = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0}
    held = run_grasp_trial(GraspTrial(hand=path, squeeze_force=1.08 * F_STAR, **short))
    dropped = run_grasp_trial(GraspTrial(hand=path, squeeze_force=0.9 * F_STAR, **short))
    assert held.status == "ok" and held.held, held.summary()
    assert dropped.status == "ok" and not dropped.held, dropped.summary()


def test_setup_failure_is_every_row_failing_before_simulating():
    from drake_grasp.pipeline.run import setup_failure

    unknown = "setup failed: GraspInputError: unknown hand 'x'"
    assert setup_failure([unknown, unknown]) == f"every grasp (2/2) failed at setup: {unknown}"
    worker = "worker error: GraspInputError: unknown hand 'x'"
    assert setup_failure([worker]).startswith("every grasp (1/1) failed at setup: worker")
    assert setup_failure([unknown, "ok"]) is None
    assert setup_failure([unknown, "validation (combined) failed: x"]) is None
    assert setup_failure([]) is None


def test_a_spec_that_names_no_hand_is_refused_before_any_worker(tmp_path):
    with pytest.raises(GraspInputError, match=r"unknown hand 'no_such'.*\*\.yaml"):
        resolve_hand_spec("no_such")
    with pytest.raises(GraspInputError, match="hand description not found"):
        resolve_hand_spec(str(tmp_path / "missing.yaml"))
    assert resolve_hand_spec("panda") == "panda"
