"""`drake-grasp run --hand panda --scene free --object cube --mass 0.5`: every grasp ok and held.

The combined optimum of a centred two-finger grasp is m g / (2 mu) = 0.5 x 9.81 / 0.66 =
7.432 N per finger; the stand-in's initial squeeze for the Panda is 10-20 N (its limit).
"""

from __future__ import annotations

import pandas as pd
import pytest

from drake_grasp.cli import main

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("drake_models_path")]


def test_panda_free_scene_run_holds_every_grasp(tmp_path):
    args = ["run", "--hand", "panda", "--scene", "free", "--object", "cube", "--mass", "0.5"]
    args += ["--grasps", "2", "--workers", "1", "--policy", "standin", "--out", str(tmp_path)]
    assert main(args) == 0
    rows = pd.read_parquet(tmp_path / "results.parquet")
    assert list(rows["status"]) == ["ok", "ok"]
    assert rows["held_initial"].all() and rows["held_combined"].all()
    assert rows["normal_force_combined"].to_numpy() == pytest.approx(0.5 * 9.81 / 0.66, rel=1e-3)
    assert (rows["squeeze_initial"] <= 20.0).all()
