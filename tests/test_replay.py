"""The replay (Meshcat's standalone HTML) rendered in headless Chromium: the camera is framed on
the grasp, so the object and the fingers are in view (issue: the 5 cm cube used to fill about
1 % of a browser window at Meshcat's default camera)."""

import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _launch(html, png, profile):
    return subprocess.Popen(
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
            f"--user-data-dir={profile}",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=800,600",
            "--virtual-time-budget=8000",
            f"--screenshot={png}",
            html.as_uri(),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def screenshot(html, png, tmp_path, attempts=3, wait=90.0):
    """Render ``html`` (a file) with Debian's Chromium, headless, software WebGL.

    Headless Chromium on a loaded CI machine sometimes writes the screenshot and then does not
    exit, or hangs before rendering. The PNG is taken as soon as it is complete (its size stops
    changing), the browser's process group is killed, and a launch that produced nothing within
    ``wait`` seconds is retried with a fresh profile."""
    for attempt in range(attempts):
        png.unlink(missing_ok=True)
        process = _launch(html, png, tmp_path / f"chromium{attempt}")
        deadline = time.monotonic() + wait
        size = -1
        try:
            while time.monotonic() < deadline:
                exited = process.poll() is not None
                if png.exists() and png.stat().st_size > 0:
                    if exited or png.stat().st_size == size:
                        break
                    size = png.stat().st_size
                elif exited:
                    break
                time.sleep(0.5)
        finally:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        if png.exists() and png.stat().st_size > 0:
            try:
                with Image.open(png) as image:
                    return np.asarray(image.convert("RGB")).astype(int)
            except OSError:  # a PNG cut short by the kill: launch again
                continue
    raise AssertionError(f"Chromium produced no screenshot of {html} in {attempts} launches")


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs it)")
def test_replay_shows_the_object_and_the_fingers(tmp_path):
    from drake_grasp import GraspTrial, run_grasp_trial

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
