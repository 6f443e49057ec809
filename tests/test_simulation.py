"""Physical validation of the grasp trials (issue 4, section 5).

The numbers asserted here come from the force optimiser run on the contacts the simulation
measures, or from hand-derived bounds (m g / (2 mu) for the centred cube), never from a previous
run of the simulation itself.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.objects.load import load_object
from drake_grasp.sim.trial import Disturbance, GraspTrial
from drake_grasp.trials import run_grasp_trial, run_trial_and_report, validated

pytestmark = pytest.mark.slow

G = 9.81
CUBE = load_object("cube")
OBJECT_FRICTION, OBJECT_TORSIONAL_FRICTION = CUBE.friction, CUBE.torsional_friction
CUBE_WEIGHT = CUBE.mass * G
#: Hand bound for the centred grasp: 2 mu f_n = m g.
F_BOUND = CUBE_WEIGHT / (2 * OBJECT_FRICTION)


def optimal_force(contacts) -> float:
    """The optimiser's minimal normal force for measured contacts (soft fingers, gravity)."""
    from drake_grasp.force.optimizer import optimize_grasp_forces

    grasp = Grasp(
        [Contact(c.position, c.normal, ContactModel.SOFT_FINGER) for c in contacts],
        OBJECT_FRICTION,
        OBJECT_TORSIONAL_FRICTION,
    )
    wrench = np.array([0.0, 0.0, -CUBE_WEIGHT, 0.0, 0.0, 0.0])  # O is aligned with W at rest
    solution = optimize_grasp_forces(grasp, wrench, objective="l2")
    return float(np.max(solution.normal_forces))


def closing_only(**kwargs) -> GraspTrial:
    """A trial that only approaches and closes (no lift, no hold): measures the contacts."""
    return GraspTrial(lift_height=0.0, lift_duration=0.01, hold_duration=0.0, **kwargs)


@pytest.fixture(scope="module")
def f_star():
    result = run_grasp_trial(closing_only(squeeze_force=35.0))
    assert result.status == "ok"
    assert all(c.in_contact for c in result.contacts)
    return optimal_force(result.contacts)


@pytest.fixture(scope="module")
def above(f_star):
    return run_grasp_trial(GraspTrial(squeeze_force=1.08 * f_star))


@pytest.fixture(scope="module")
def below(f_star):
    return run_grasp_trial(GraspTrial(squeeze_force=0.90 * f_star))


def test_measured_contacts_give_the_hand_bound(f_star):
    # The pads touch the faces y = +-0.025 at the centre: the optimiser's minimum is m g / (2 mu).
    assert f_star == pytest.approx(F_BOUND, rel=5e-3)
    assert F_BOUND == pytest.approx(29.727, abs=1e-3)


def test_centred_grasp_holds_at_1_08_f_star(above, f_star):
    assert above.status == "ok"
    assert above.held
    assert above.lift == pytest.approx(0.10, abs=0.005)
    assert above.slip <= 1e-3
    # The squeeze equals the command in steady state (force-controlled fingers).
    np.testing.assert_allclose(above.normal_forces, 1.08 * f_star, rtol=0.05)
    np.testing.assert_allclose(above.normal_forces, above.commanded_forces, rtol=0.05)
    end = above.logs.groupby("phase", sort=False)["time"].max()
    assert end["hold"] - end["lift"] == pytest.approx(2.0, abs=1e-6)
    assert end["lift"] - end["close"] == pytest.approx(2.0, abs=1e-6)


def test_centred_grasp_drops_at_0_90_f_star(below):
    assert below.status == "ok"
    assert not below.held
    assert below.lift < 0.01  # the cube stayed on the table


def test_contacts_after_closing_are_in_the_object_frame(above):
    left, right = above.contacts
    np.testing.assert_allclose(left.normal, [0, 1, 0], atol=1e-6)
    np.testing.assert_allclose(right.normal, [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(left.position, [0, 0.025, 0], atol=5e-4)
    np.testing.assert_allclose(right.position, [0, -0.025, 0], atol=5e-4)


def test_contacts_carry_the_pad_points(above, below, f_star):
    """Each pad is 2 x 2 spheres: four points per finger on its face, outward normals +-y,
    their normal forces summing to the finger's; the per-point model (one point contact per
    sphere) needs the hand bound m g / (2 mu) per finger on a centred grasp, like the
    soft-finger one."""
    from drake_grasp.force.point_models import optimize_point_forces

    for reading, side in zip(above.contacts, (1.0, -1.0)):
        points = reading.points
        assert len(points) == reading.num_points == 4
        np.testing.assert_allclose(points.normals, [[0.0, side, 0.0]] * 4, atol=1e-6)
        np.testing.assert_allclose(points.positions[:, 1], side * 0.025, atol=5e-4)
        np.testing.assert_allclose(points.normal_forces.sum(), reading.normal_force, rtol=1e-9)
        assert np.all(points.normal_forces > 0.1 * reading.normal_force / 4)
        spread = points.positions[:, [0, 2]]
        assert np.ptp(spread[:, 0]) > 0.01 and np.ptp(spread[:, 1]) > 0.01  # a 2-D patch
    wrench = np.array([0.0, 0.0, -CUBE_WEIGHT, 0.0, 0.0, 0.0])
    totals, _, _ = optimize_point_forces(
        [c.points for c in above.contacts], wrench, OBJECT_FRICTION
    )
    np.testing.assert_allclose(totals, F_BOUND, rtol=5e-3)
    # while holding: the same four points per pad carry the squeeze, and the pad model (their
    # measured shares fixed) also needs the bound on this centred grasp
    from drake_grasp.force.point_models import optimize_pad_forces

    assert [len(c.points) for c in above.hold_contacts] == [4, 4]
    held = np.array([c.points.normal_forces.sum() for c in above.hold_contacts])
    np.testing.assert_allclose(held, 1.08 * f_star, rtol=0.05)
    pad = optimize_pad_forces([c.points for c in above.hold_contacts], wrench, OBJECT_FRICTION)
    np.testing.assert_allclose(pad, F_BOUND, rtol=0.01)
    assert below.hold_contacts == []  # dropped: no hold readings


def test_logs_record_every_phase(above):
    phases = list(dict.fromkeys(above.logs["phase"]))
    assert phases == ["init", "approach", "close", "lift", "hold"]
    assert np.all(np.diff(above.logs["time"]) > 0)
    assert above.real_time_rate > 0 and above.wall_time_s > 0


@pytest.fixture(scope="module")
def regrasp():
    """Yawed 0.6 rad off the cube: the pads land off-centre and non-antipodal."""
    return run_grasp_trial(
        GraspTrial(
            initial_gripper_pose=[0.0, 0.0, 0.0, 0.6],
            squeeze_force=40.0,
            use_residual_controller=True,
            use_force_controller=True,
            lift_duration=1.0,
            hold_duration=1.0,
        )
    )


def test_residual_controller_regrasps_to_an_antipodal_force_closure_grasp(regrasp):
    from drake_grasp.mechanics.quality import is_force_closure

    assert regrasp.status == "ok"
    assert regrasp.regrasp is not None and regrasp.regrasp.converged

    def soft_grasp(points):
        normals = [[0, 1, 0], [0, -1, 0]]  # the cube faces the pads touch (y = +-0.025)
        contacts = [Contact(p, n, ContactModel.SOFT_FINGER) for p, n in zip(points, normals)]
        return Grasp(contacts, OBJECT_FRICTION, OBJECT_TORSIONAL_FRICTION)

    initial = regrasp.regrasp.initial_targets
    assert np.all(np.abs(initial[:, 1]) > 0.02)  # on the faces y = +-0.025
    assert not is_force_closure(soft_grasp(initial))
    final = regrasp.regrasp.final_targets
    # Antipodal: the line between the targets is along the faces' normals.
    d = (final[0] - final[1]) / np.linalg.norm(final[0] - final[1])
    np.testing.assert_allclose(np.abs(d), [0, 1, 0], atol=1e-3)
    assert is_force_closure(soft_grasp(final))
    measured = np.array([c.position for c in regrasp.contacts])
    np.testing.assert_allclose(measured[:, 0], final[:, 0], atol=2e-3)


def test_regrasped_cube_is_held_with_the_force_controllers_minimal_force(regrasp):
    assert regrasp.held
    assert regrasp.slip <= 1e-3
    expected = 1.08 * optimal_force(regrasp.contacts)
    np.testing.assert_allclose(regrasp.commanded_forces, expected, rtol=0.05)
    np.testing.assert_allclose(regrasp.normal_forces, regrasp.commanded_forces, rtol=0.05)
    # Far below the 40 N squeeze it closed with.
    assert np.all(regrasp.commanded_forces < 0.9 * 40.0)


def test_disturbance_within_the_friction_margin_is_rejected():
    # Capacity 2 mu f_n - m g = 0.66 * 40 - 19.62 = 6.78 N downwards.
    short = {"squeeze_force": 40.0, "lift_duration": 1.0, "hold_duration": 0.2}
    small = run_grasp_trial(GraspTrial(disturbance=Disturbance(force=[0, 0, -3.0]), **short))
    assert small.status == "ok" and small.held
    large = run_grasp_trial(GraspTrial(disturbance=Disturbance(force=[0, 0, -14.0]), **short))
    assert large.status == "ok" and not large.held


def test_runaway_object_ends_the_trial_with_a_status_not_an_exception():
    result = run_grasp_trial(
        GraspTrial(squeeze_force=40.0, max_object_speed=0.02, lift_duration=0.5, hold_duration=0.1)
    )
    assert result.status.startswith("diverged: object speed")
    assert not result.held
    assert np.isnan(result.slip)


def test_run_trial_and_report_writes_replay_and_summary(tmp_path):
    trial = closing_only(squeeze_force=35.0)
    result = run_trial_and_report(trial, tmp_path)
    html = (tmp_path / "replay.html").read_text()
    assert len(html) > 10_000 and "meshcat" in html.lower()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == result.status == "ok"
    assert summary["normal_forces_N"] == pytest.approx(list(result.normal_forces))
    assert (tmp_path / "logs.csv").stat().st_size > 0


def test_hexagonal_prism_regrasp_ends_on_its_vertical_faces_with_the_minimal_force():
    # 1.0 kg: bound m g / (2 mu) = 14.86 N per finger for an antipodal pair through the centre.
    result = run_grasp_trial(
        GraspTrial(
            object="hexagonal_prism",
            initial_gripper_pose=[0.0, 0.0, 0.0, 0.3],
            squeeze_force=25.0,
            use_residual_controller=True,
            use_force_controller=True,
            lift_duration=1.0,
            hold_duration=0.5,
        )
    )
    assert result.status == "ok" and result.held and result.slip <= 1e-3
    initial, final = result.regrasp.initial_targets, result.regrasp.final_targets
    assert abs(initial[0, 2] - initial[1, 2]) > 0.01  # skewed: not antipodal
    np.testing.assert_allclose(final, [[-0.0292893, 0, 0], [0.0292893, 0, 0]], atol=1e-5)
    normals = np.array([c.normal for c in result.contacts])
    np.testing.assert_allclose(normals, [[-1, 0, 0], [1, 0, 0]], atol=1e-6)
    bound = load_object("hexagonal_prism").mass * G / (2 * OBJECT_FRICTION)
    np.testing.assert_allclose(result.commanded_forces, 1.08 * bound, rtol=0.01)


@pytest.mark.parametrize(
    ("changes", "word"),
    [
        ({"object": "sphere"}, "sphere"),
        ({"squeeze_force": -1.0}, "squeeze_force"),
        ({"lift_duration": 0.0}, "lift_duration"),
        ({"initial_gripper_pose": [0, 0, 0]}, "initial_gripper_pose"),
        (
            {"initial_gripper_pose": [0, 0, 0, 0], "contact_targets": [[0, 0, 0], [0, 0, 0]]},
            "not several",
        ),
        ({"disturbance": Disturbance(force=[0, np.nan, 0])}, "disturbance.force"),
    ],
)
def test_bad_trials_raise_naming_the_value(changes, word):
    with pytest.raises(GraspInputError, match=word):
        run_grasp_trial(GraspTrial(**changes))


def test_trial_reads_from_yaml():
    from pydrake.common.yaml import yaml_load_typed

    trial = yaml_load_typed(
        schema=GraspTrial,
        data="object: cube\nsqueeze_force: 31.5\ninitial_gripper_pose: [0.01, 0, 0, 0.2]\n"
        "disturbance: {force: [0, 0, -2.0], duration: 0.1}\n",
    )
    assert trial.squeeze_force == 31.5
    assert trial.initial_gripper_pose == [0.01, 0, 0, 0.2]
    assert trial.disturbance.force == [0, 0, -2.0] and trial.disturbance.duration == 0.1
    assert validated(trial) is trial


def test_contact_targets_put_the_pads_on_the_targets():
    targets = [[0.005, 0.025, 0.004], [0.005, -0.025, 0.004]]
    result = run_grasp_trial(closing_only(squeeze_force=35.0, contact_targets=targets))
    assert result.status == "ok"
    measured = np.array([c.position for c in result.contacts])
    np.testing.assert_allclose(measured, targets, atol=3e-4)


def test_off_centre_grasp_needs_more_torsion_than_the_pads_have():
    # Grasp line 1.5 cm off the centre of mass: the optimiser's soft-finger model (gamma = 0.2)
    # needs no extra squeeze for the gravity moment m g 0.015 = 0.29 N m, but four point
    # contacts 11 mm from the pad centre resist only about 2 * mu * f * 0.011 = 0.23 N m at
    # f = 32 N: the cube turns out of the pads (docs/simulation.md, "Caveat").
    result = run_grasp_trial(
        GraspTrial(
            initial_gripper_pose=[0.015, 0.0, 0.0, 0.0],
            squeeze_force=40.0,
            use_force_controller=True,
            lift_duration=1.0,
            hold_duration=0.5,
        )
    )
    assert result.status == "ok"
    np.testing.assert_allclose(result.commanded_forces, 1.08 * F_BOUND, rtol=0.01)
    assert not result.held
    # The per-point model on the pads' measured points (columns 8 mm either side of the pad
    # centre, so the COM, 15 mm off, is outside them) asks for more than the command that
    # dropped: it would not have been fooled.
    from drake_grasp.force.point_models import optimize_point_forces

    wrench = np.array([0.0, 0.0, -CUBE_WEIGHT, 0.0, 0.0, 0.0])
    totals, _, _ = optimize_point_forces(
        [c.points for c in result.contacts], wrench, OBJECT_FRICTION
    )
    assert np.all(totals > 1.08 * F_BOUND)


def test_an_error_inside_the_simulation_becomes_a_status(monkeypatch):
    # Fault injection: a system callback that fails mid-trial (as a solver failure would).
    from drake_grasp.sim import scene

    original = scene.GripperCommand.CalcActuation

    def failing(self, context, output):
        if context.get_time() > 0.1:
            raise RuntimeError("injected failure")
        original(self, context, output)

    monkeypatch.setattr(scene.GripperCommand, "CalcActuation", failing)
    # A scene kept from an earlier trial in this process was built before the patch (its
    # output port holds the original callback): build a fresh one, and drop it afterwards.
    from drake_grasp.sim.trial import clear_scene_cache

    clear_scene_cache()
    try:
        result = run_grasp_trial(closing_only(squeeze_force=35.0))
    finally:
        clear_scene_cache()
    assert result.status.startswith("simulator error at t=0.1")
    assert "injected failure" in result.status
    assert not result.held
    assert result.logs["time"].iloc[-1] <= 0.12


@settings(max_examples=25, deadline=None)
@given(
    st.floats(-0.02, 0.02),
    st.floats(-0.02, 0.02),
    st.floats(-0.02, 0.02),
    st.floats(-0.02, 0.02),
    st.floats(-np.pi, np.pi),
)
def test_contact_targets_map_to_the_systems_gripper_pose(x1, z1, x2, z2, object_yaw):
    """The trial's initial palm pose for ``contact_targets`` is the contract's
    gripper_command_from_targets (no simulation)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from drake_grasp.hands import load_hand
    from drake_grasp.sim.grasp_pose import initial_pad_pose
    from drake_grasp.sim.residual_controller import (
        ParallelJawGeometry,
        gripper_command_from_targets,
    )

    targets = [[x1, 0.025, z1], [x2, -0.025, z2]]
    X_WO = RigidTransform(RollPitchYaw(0, 0, object_yaw), [0.1, 0.0, 0.0255])
    trial = GraspTrial(contact_targets=targets)
    p_WF, yaw = initial_pad_pose(trial, X_WO, CUBE, load_hand(trial.hand))
    pose, _ = gripper_command_from_targets(
        X_WO, targets, ParallelJawGeometry(p_PF=(0, 0, -0.1), reference_yaw=yaw)
    )
    np.testing.assert_allclose(load_hand().palm_pose_for_midpoint(p_WF, yaw)[:4], pose, atol=1e-9)
