"""The carriage's rotation pivot and the shake's rotation legs (drake_grasp.sim.palm_carriage,
drake_grasp.sim.protocols; docs/simulation.md "Shake motion: where it comes from")."""

from __future__ import annotations

import numpy as np
import pytest


def _carriage():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import SpatialInertia

    from drake_grasp.sim.palm_carriage import add_palm_carriage

    plant = MultibodyPlant(0.0)
    instance = plant.AddModelInstance("hand")
    body = plant.AddRigidBody("base", instance, SpatialInertia.SolidSphereWithMass(1.0, 0.05))
    add_palm_carriage(plant, instance, body)
    plant.Finalize()
    return plant, body, instance


def test_the_pivot_stays_put_and_moves_nothing_at_zero_angles():
    """Drake's kinematics against the closed form p_WH = q + (R_WH0 - R) p_HP: the hand turns
    about P, and moving P while the angles are zero leaves the hand where it is."""
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    from drake_grasp.sim.palm_carriage import (
        hand_pose_in_world,
        set_hand_orientation,
        set_rotation_pivot,
    )

    plant, body, instance = _carriage()
    ctx = plant.CreateDefaultContext()
    R_WH0 = RollPitchYaw(0.3, -0.7, 1.2).ToRotationMatrix().matrix()
    p_HP = np.array([0.01, -0.02, 0.1034])
    q = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    set_hand_orientation(plant, ctx, R_WH0)
    plant.SetPositions(ctx, instance, q)
    before = plant.EvalBodyPoseInWorld(ctx, body)
    set_rotation_pivot(plant, ctx, p_HP)
    after = plant.EvalBodyPoseInWorld(ctx, body)
    assert after.IsNearlyEqualTo(before, 1e-12)
    assert before.IsNearlyEqualTo(RigidTransform(RotationMatrix(R_WH0), q[:3]), 1e-12)
    p_WP = before @ p_HP
    for angles in ([0.4, 0.0, 0.0], [0.0, -0.3, 0.2], [0.5, 0.25, -0.5]):
        q[3:] = angles
        plant.SetPositions(ctx, instance, q)
        X_WH = plant.EvalBodyPoseInWorld(ctx, body)
        assert X_WH.IsNearlyEqualTo(hand_pose_in_world(R_WH0, q, p_HP), 1e-12)
        np.testing.assert_allclose(X_WH @ p_HP, p_WP, atol=1e-12)


def test_rotation_legs_turn_about_the_hand_axis_with_consistent_rates():
    """Each rotation leg is a rotation by theta(t) about the hand's own axis (angle-axis of
    R(t) R(0)^T), and the samples' rates are the derivative of their positions."""
    from pydrake.math import RollPitchYaw

    from drake_grasp.sim.palm_carriage import hand_pose_in_world
    from drake_grasp.sim.protocols import Shake, rotation_samples

    R_WH0 = RollPitchYaw(0.3, -0.7, 1.2).ToRotationMatrix().matrix()
    centre = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    X0 = hand_pose_in_world(R_WH0, centre)
    for leg in [leg for leg in Shake().legs() if leg.kind == "rotation"]:
        t = np.linspace(0.0, leg.duration, 33)
        a_W = R_WH0[:, leg.axis]
        q, v = rotation_samples(centre, a_W, leg, t)
        np.testing.assert_allclose(q[:3], centre[:3, None] * np.ones((1, t.size)))
        turn = hand_pose_in_world(R_WH0, q[:, 8]).rotation() @ X0.rotation().inverse()
        turn = turn.ToAngleAxis()
        assert turn.angle() == pytest.approx(float(leg.offset(t[8])), abs=1e-12)
        np.testing.assert_allclose(turn.axis(), a_W, atol=1e-9)
        h = 1e-6
        ahead, _ = rotation_samples(centre, a_W, leg, t + h)
        behind, _ = rotation_samples(centre, a_W, leg, t - h)
        np.testing.assert_allclose((ahead - behind) / (2 * h), v, atol=1e-4)


def test_shake_pivot_input_errors():
    from drake_grasp.errors import GraspInputError
    from drake_grasp.sim.protocols import Shake

    with pytest.raises(GraspInputError, match=r"shake\.pivot must be one of"):
        Shake(pivot="elbow").validated()
    p_HC = np.array([0.0, 0.01, 0.09])
    assert np.array_equal(Shake().pivot_H(None, p_HC), p_HC)
    assert np.array_equal(Shake(pivot="hand").pivot_H(None, p_HC), np.zeros(3))
