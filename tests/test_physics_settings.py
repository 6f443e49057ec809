"""The shake's time-step artefact (benchmarks/studies/physics_settings.py, docs/simulation.md
"Physics settings: the study", "Shake motion: where it comes from"): a held object drifts
outward from the carriage's rotation axes by r (w h)^2 / 2 per step."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

STUDY = Path(__file__).resolve().parents[1] / "benchmarks" / "studies"


def _study():
    import sys

    sys.path.insert(0, str(STUDY))  # the study imports pad_model and results_md by name
    sys.path.insert(0, str(STUDY.parent))
    spec = importlib.util.spec_from_file_location(
        "_physics_settings", STUDY / "physics_settings.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_rotation_drift_is_the_chords_sum_over_the_steps():
    """Independent formulation: step along the shake's own rate, each step a chord of length
    r w h from radius r, summed (sqrt(r^2 + (r w h)^2) - r) over both legs about H_x, H_y."""
    from drake_grasp.sim.protocols import Shake

    study = _study()
    r = 0.10365
    for h in (5e-3, 2e-3, 1e-3):
        total = 0.0
        for leg in Shake().legs():
            if leg.kind == "rotation" and leg.axis != 2:
                w = leg.rate(np.arange(0.0, leg.duration, h) + h)
                total += float(np.sum(np.sqrt(r**2 + (r * w * h) ** 2) - r))
        assert study.rotation_drift(h, r) == pytest.approx(total, rel=1e-3)
    assert study.rotation_drift(5e-3, r) == pytest.approx(2.5 * study.rotation_drift(2e-3, r))


@pytest.mark.slow
def test_the_drift_follows_the_carriage_pivot_not_the_commanded_motion():
    """The 40 g cube at 70 N and mu 1 (about 180x its weight), at 5 ms. Turned about the hand
    origin (r = 103.65 mm from the cube's centre) its protocol motion is the drift
    h r / 2 x the integral of w^2 (2.56 mm), not slip; turned about its own centre of mass
    (the shipped pivot: r = 0, so no drift) it moves less than 1 % of that."""
    import dataclasses
    import tempfile

    from drake_grasp.field import presets
    from drake_grasp.hands import load_hand

    study = _study()
    centre_z = float(load_hand("panda").grasp_centre_H()[2])
    to_sim = presets.ShakeSettings.to_sim
    motions = {}
    with tempfile.TemporaryDirectory() as folder:
        name, source, mass, pose = study.grasps(Path(folder), centre_z)[0]
        assert name == "cube 4 cm 40 g, centred"
        for pivot in ("hand", "object"):
            presets.ShakeSettings.to_sim = lambda self, p=pivot: dataclasses.replace(
                to_sim(self), pivot=p
            )
            try:
                result, _ = study.trial(source, mass, pose, "shake", {})
            finally:
                presets.ShakeSettings.to_sim = to_sim
            assert result.status == "ok" and result.held
            motions[pivot] = result.motion_protocol_linear
    drift = study.rotation_drift(5e-3, centre_z)
    assert motions["hand"] == pytest.approx(drift, rel=0.02)
    assert motions["object"] < 0.01 * drift
