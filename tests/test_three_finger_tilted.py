"""The three-finger hand's grasp of the standing prism turned with its hand by 15 and 30 degrees
about W_x (the free scene; the same grasp X_OH, gravity turned in O), bracketed by the capacity
bound of an independent formulation (cvxpy, exact cones).

Capacity bound (tests/test_three_finger.py for the upright derivation): each finger pushes
with F along its closing line d_i (d_i . f_i = F), each force inside its friction cone about
the inward normal, the forces balance the weight; no squeeze below the smallest such F holds
(the moment balance is left out: the fingertip spheres and small tilts redistribute the load
as the upright test shows). Upright it is m g / (mu + 2 sqrt(mu^2 cos^2 15 - sin^2 15)) =
13.97 N; turned, the weight leans into the fingers' cones and the bound grows (14.4 N at 15
degrees, 15.9 N at 30, for the measured contacts). At 1.08 x the bound the prism is held with
under 0.5 mm of slip over the hold; at 0.90 x it slides (about 3.5 mm over the hold).
"""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_grasp import GraspTrial, load_object, run_grasp_trial
from drake_grasp.hands import load_hand
from drake_grasp.sim.grasp_pose import grasp_pose
from drake_grasp.sim.scene import object_pose_transform

pytestmark = pytest.mark.slow

SHORT = dict(time_step=3e-3, lift_duration=1.0, hold_duration=1.0, log_period=0.1)


def capacity_bound(positions, normals, closing, weight_O, mu) -> float:
    F = cp.Variable()
    forces = [cp.Variable(3) for _ in positions]
    constraints = [sum(forces) == -weight_O]
    for f, n, d in zip(forces, normals, closing):
        inward = -np.asarray(n) / np.linalg.norm(n)
        f_n = f @ inward
        constraints += [f @ (d / np.linalg.norm(d)) == F, cp.norm(f - f_n * inward) <= mu * f_n]
    cp.Problem(cp.Minimize(F), constraints).solve(solver=cp.CLARABEL)
    return float(F.value)


@pytest.mark.parametrize("tilt_deg", [15.0, 30.0])
def test_turned_prism_grasp_holds_above_the_capacity_bound_and_slides_below(tilt_deg):
    hand, prism = load_hand("three_finger"), load_object("hexagonal_prism")
    X_WO0 = object_pose_transform(prism.rest_pose)
    upright = grasp_pose(
        GraspTrial(hand="three_finger", object="hexagonal_prism"), X_WO0, prism, hand
    )
    X_OH = X_WO0.inverse() @ RigidTransform(RotationMatrix(upright.R_WH), upright.q_palm[:3])
    R_WO = RollPitchYaw(math.radians(tilt_deg), 0.0, 0.0).ToRotationMatrix() @ X_WO0.rotation()
    above = np.asarray(prism.rest_pose[:3], dtype=float) + np.array([0.0, 0.0, 0.05])
    pose = [*above, *RollPitchYaw(R_WO).vector()]

    def trial(squeeze):
        return run_grasp_trial(
            GraspTrial(
                hand="three_finger",
                object="hexagonal_prism",
                scene="free",
                object_pose=pose,
                hand_pose=X_OH.GetAsMatrix4().tolist(),
                squeeze_force=squeeze,
                **SHORT,
            )
        )

    probe = trial(40.0)
    assert probe.held, probe.summary()
    positions = [c.position for c in probe.contacts]
    normals = [c.normal for c in probe.contacts]
    closing = hand.closing_directions(X_OH.rotation().matrix())
    weight_O = R_WO.matrix().T @ [0.0, 0.0, -prism.mass * 9.81]
    bound = capacity_bound(positions, normals, closing, weight_O, prism.friction)
    upright_bound = (
        prism.mass
        * 9.81
        / (
            0.33
            + 2
            * math.sqrt(0.33**2 * math.cos(math.radians(15)) ** 2 - math.sin(math.radians(15)) ** 2)
        )
    )
    assert upright_bound < bound < 1.2 * upright_bound
    held, weak = trial(1.08 * bound), trial(0.90 * bound)
    assert held.status == "ok" and held.held and held.slip < 5e-4, held.summary()
    assert weak.status == "ok" and (not weak.held or weak.slip > 5e-4), weak.summary()
