"""The optimiser and the simulator agree on a YCB scan (issue 24 item 7): the parallel jaw
through the pipeline on Drake's potted meat can holds at the combined optimum it applies and
drops well below it; the hand's reach lets the open pads pass outside a scan's relief."""

from __future__ import annotations

import numpy as np
import pytest

POTTED_MEAT = "package://drake_models/ycb/010_potted_meat_can.sdf"


@pytest.fixture()
def can(drake_models_path):
    from drake_grasp.hands import rest_pose_hand
    from drake_grasp.objects.load import load_object

    return load_object(POTTED_MEAT, hand=rest_pose_hand())


@pytest.mark.slow
def test_the_open_pads_pass_outside_a_scans_relief(can):
    # The can's faces at z = +-0.025 m through the centre of mass: on the scan a column from a
    # hair (1e-3 L) outside the wall crosses a triangle of its relief, from where the open
    # pads pass (the trial's 1 cm opening clearance) it is free; under the can it never is.
    from drake_grasp.position.faceted import columns_free

    up = can.rest_rotation.T @ np.array([0.0, 0.0, 1.0])
    shape = can.shape
    points = np.asarray(shape.project([[0.0, 0.0, 0.03], [0.0, 0.0, -0.03]]), dtype=float)
    normals = np.asarray(shape.normal(points), dtype=float)
    assert not columns_free(shape, points, normals, up).all()
    assert columns_free(shape, points, normals, up, offset=0.01).all()
    below = np.asarray(shape.project([-0.05 * up]), dtype=float)
    assert not columns_free(shape, below, -up[None], up, offset=0.01).any()


@pytest.mark.slow
def test_the_potted_meat_can_holds_at_the_applied_optimum_and_drops_below_it(can):
    from drake_grasp import GraspTrial, run_grasp_trial
    from drake_grasp.pipeline.config import PipelineConfig, RunSection
    from drake_grasp.pipeline.run import build_jobs
    from drake_grasp.pipeline.stages import process_grasp

    config = PipelineConfig(
        run=RunSection(object=POTTED_MEAT, grasps=3, seed=4, out=None),
    )
    job = build_jobs(config)[0]  # drake-grasp run --grasps 3 --seed 4: the first grasp
    row = process_grasp(job, config)
    assert row["status"] == "ok", row["status"]
    assert row["position_remedy"] != "none"  # an equilibrium within the hand's reach
    # the can's weight over two pads: m g / (2 mu) is the least any two-finger grasp needs
    bound = can.mass * 9.81 / (2.0 * can.friction)
    assert row["normal_force_combined"] >= bound * (1.0 - 1e-6)
    assert row["held_combined"]
    assert row["applied_force_combined"] == pytest.approx(row["squeeze_combined"], rel=0.02)
    targets = [[row[f"optimized_p{i}_{a}"] for a in "xyz"] for i in range(2)]
    below = run_grasp_trial(
        GraspTrial(
            **config.trial_fields(),
            contact_targets=targets,
            squeeze_force=0.8 * row["squeeze_combined"],
        )
    )
    assert below.status == "ok"
    assert not below.held
