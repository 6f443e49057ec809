"""Evaluation protocols (drake_grasp.sim.protocols), bracketed by hand-derived forces.

The Panda holds the 0.5 kg cube from above (free scene, closing along O_x).

* disturb6: gravity off; a push of 10 m/s^2 x 0.5 kg = 5 N. Along the closing axis it is met
  by a finger's normal force (any squeeze above 5 N); across it, by friction on both pads:
  2 mu f >= 5 N, f >= 7.58 N. At the 20 N limit every push is held; at 6 N the pushes across
  the closing axis (+-y, +-z here) exceed 2 x 0.33 x 6 = 3.96 N and the cube is pushed out.
* shake: at 20 N per finger the cube (needing 7.4 N against gravity) stays; the protocol runs
  its six oscillations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_grasp import GraspTrial, run_grasp_trial
from drake_grasp.errors import GraspInputError
from drake_grasp.hands import load_hand
from drake_grasp.trials import validated

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("drake_models_path")]

MASS = 0.5
FAST = {"time_step": 4e-3, "log_period": 0.04}


def _top_down_pose() -> list[list[float]]:
    hand = load_hand("panda")
    R = np.diag([-1.0, 1.0, -1.0]) @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    X = np.eye(4)
    X[:3, :3] = R  # fingers down, closing along O_x
    X[:3, 3] = -R @ hand.grasp_centre_H() + [0.0, 0.0, 0.0056]  # palm clears the cube
    return X.tolist()


def _trial(**fields):
    return GraspTrial(
        hand="panda", scene="free", mass=MASS, hand_pose=_top_down_pose(), **FAST, **fields
    )


def test_disturb6_holds_at_the_force_limit_and_fails_below_the_friction_bound():
    held = run_grasp_trial(_trial(protocol="disturb6", squeeze_force=20.0))
    assert held.status == "ok" and held.held, held.summary()
    assert held.outcome.failed_at is None
    assert len(held.outcome.phases) == 6
    assert held.outcome.displacement < 0.05 and held.outcome.rotation < math.radians(15)
    weak = run_grasp_trial(_trial(protocol="disturb6", squeeze_force=6.0))
    assert weak.status == "ok" and not weak.held
    assert weak.outcome.failed_at in {"disturb+y", "disturb-y", "disturb+z", "disturb-z"}


def test_shake_runs_its_six_motions_and_keeps_the_cube():
    result = run_grasp_trial(_trial(protocol="shake", squeeze_force=20.0))
    assert result.status == "ok" and result.held, result.summary()
    names = [f"shake_{k}_{a}" for k in ("translate", "rotate") for a in "xyz"]
    assert result.outcome.phases == names
    assert set(names) <= set(result.logs["phase"])


def test_protocol_input_errors():
    with pytest.raises(GraspInputError, match="unknown protocol 'wiggle'"):
        validated(_trial(protocol="wiggle", squeeze_force=10.0))
    with pytest.raises(GraspInputError, match="needs scene='free'"):
        validated(GraspTrial(protocol="disturb6"))


def test_a_grasp_in_deep_penetration_is_a_status_not_a_crash():
    """The Panda's open hand 3 cm too deep: the cube's near face at z = 0.1093 - 0.025 - 0.03
    = 0.0543 m of H, the palm (Franka's hand.stl) reaches z = 0.066 m: deeper than 5 mm."""
    pose = np.array(_top_down_pose())
    pose[2, 3] -= 0.03
    result = run_grasp_trial(
        GraspTrial(
            hand="panda", scene="free", mass=MASS, hand_pose=pose.tolist(), squeeze_force=10.0
        )
    )
    assert result.status.startswith("deep penetration at the start")
    assert not result.held and result.penetration_initial > 0.005


def test_the_back_off_clears_the_palm():
    """The cube centred at ACRONYM's pad centre z = 0.089 m of H presses the palm (Franka's
    hand.stl reaches z = 0.06596 m) 1.96 mm into it; a 2 cm allowance backs the hand off in
    0.5 mm steps until it clears: 2.0 mm (the first step past 1.96 mm)."""
    R = np.diag([-1.0, 1.0, -1.0])
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -R @ np.array([0.0, 0.0, 0.089])
    result = run_grasp_trial(
        GraspTrial(
            hand="panda",
            scene="free",
            mass=MASS,
            hand_pose=X.tolist(),
            squeeze_force=10.0,
            max_back_off=0.02,
            **FAST,
        )
    )
    assert result.penetration_initial == 0.0
    assert result.back_off == pytest.approx(0.002)
    assert result.held
