"""A private local Ray instance: reachable from this machine only, gone when its driver is.

``ray.init(address="local")`` on Linux (Ray 2.61, measured, ``tests/test_ray_local.py``) has
two defects for a batch that should stay private:

* **every gRPC server listens on all interfaces** (GCS, raylet, object manager, each worker,
  the driver, the runtime-env agent: 7 to 13 sockets): Ray makes the node's IP the outward
  one even when it is given ``_node_ip_address="127.0.0.1"`` (``resolve_ip_for_localhost``),
  and its servers bind to the node's IP family's wildcard. Only Ray's single-machine mode
  (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, the default on macOS and Windows) takes the
  loopback address as the node IP; then every listening socket is on 127.0.0.1.
  :func:`start_local_ray` turns that mode on for the duration of ``ray.init`` (the
  environment variable for the processes Ray starts, Ray's constant for this one);
* **after a SIGKILLed driver the DashboardAgent and the RuntimeEnvAgent live on** for more
  than 40 s: they notice the raylet's death at once but then wait up to 60 s on the dead GCS
  to report it. :func:`start_local_ray` starts a reaper (``ray_reaper.py``, a separate
  process in its own session, no imports beyond the standard library) that records the Ray
  processes descended from the driver every 0.25 s and SIGKILLs those still alive when the
  driver's pipe closes: at the driver's death or at the end of the run.

A cluster joined with ``--address`` is the user's: neither applies (docs/pipeline.md, "Ray
on a network").
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

#: Ray's single-machine switch: 0 makes the node IP the loopback address.
_SINGLE_MACHINE = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
_REAPER = Path(__file__).with_name("ray_reaper.py")


class LocalRay:
    """A local Ray instance started by :func:`start_local_ray`; :meth:`close` shuts it down
    and ends every Ray process of it that is still alive."""

    def __init__(self, ray, reaper: subprocess.Popen | None):
        self._ray = ray
        self._reaper = reaper

    def close(self) -> None:
        try:
            self._ray.shutdown()
        finally:
            if self._reaper is not None:
                self._reaper.stdin.close()  # the reaper ends what shutdown left running
                try:
                    self._reaper.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    self._reaper.kill()
                self._reaper = None


def _start_reaper() -> subprocess.Popen | None:
    if not sys.platform.startswith("linux"):
        return None  # the reaper reads /proc
    return subprocess.Popen(
        [sys.executable, "-I", str(_REAPER), str(os.getpid())],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # not ended by the terminal's Ctrl-C or hang-up with us
    )


def start_local_ray(ray, num_cpus: int, **options) -> LocalRay:
    """``ray.init(address="local", num_cpus=num_cpus, **options)`` on loopback only, with a
    reaper for its processes (module docstring)."""
    from ray._private import ray_constants

    reaper = _start_reaper()
    previous_env = os.environ.get(_SINGLE_MACHINE)
    previous_flag = ray_constants.ENABLE_RAY_CLUSTER
    os.environ[_SINGLE_MACHINE] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        ray.init(address="local", num_cpus=num_cpus, **options)
    except BaseException:
        if reaper is not None:
            reaper.stdin.close()
            reaper.wait(timeout=10.0)
        raise
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = previous_flag
        if previous_env is None:
            os.environ.pop(_SINGLE_MACHINE, None)
        else:
            os.environ[_SINGLE_MACHINE] = previous_env
    return LocalRay(ray, reaper)


__all__ = ["LocalRay", "start_local_ray"]
