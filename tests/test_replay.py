"""The replay (Meshcat's standalone HTML) rendered in headless Chromium: the camera is framed on
the grasp, so the object and the fingers are in view (issue: the 5 cm cube used to fill about
1 % of a browser window at Meshcat's default camera)."""

import shutil
import subprocess

import numpy as np
import pytest

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(html, png, tmp_path):
    """Render ``html`` (a file) with Debian's Chromium, headless, software WebGL."""
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'chromium'}",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=800,600",
            "--virtual-time-budget=8000",
            f"--screenshot={png}",
            html.as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs it)")
def test_replay_shows_the_object_and_the_fingers(tmp_path):
    from drake_grasp.sim.trial import GraspTrial, run_grasp_trial

    html = tmp_path / "replay.html"
    trial = GraspTrial(
        squeeze_force=32.1,
        lift_height=0.02,
        lift_duration=0.3,
        hold_duration=0.1,
        replay_path=str(html),
    )
    assert run_grasp_trial(trial).status == "ok"
    image = screenshot(html, tmp_path / "replay.png", tmp_path)
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    cube = (b > 150) & (r < 110) & (b - r > 80)  # models/cube.sdf: diffuse (0.2, 0.5, 0.9)
    fingers = (r < 50) & (g < 50) & (b < 50)  # the fingers' diffuse (0.15, 0.15, 0.15)
    assert cube.mean() > 0.01 and fingers.mean() > 0.005, (cube.mean(), fingers.mean())
    rows, cols = np.nonzero(cube)
    height, width = cube.shape
    # The cube is near the middle of the view, not at an edge.
    assert 0.2 * height < rows.mean() < 0.8 * height and 0.2 * width < cols.mean() < 0.8 * width
