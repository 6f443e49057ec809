"""The audit's security and input reproducers, counted (issue "Closed to strangers, honest at
the edges", items 1-8): writes the ``## audit: inputs and security`` section of RESULTS.md.

* every reproducer of tests/audit_reproducers.py, with its outcome now (GraspInputError is the
  only acceptable one);
* a local ``--backend ray`` instance measured from outside (``/proc``, as
  tests/test_ray_local.py): its listening sockets, how many are off loopback, and how long
  its processes outlive a SIGKILLed driver. The baseline in the same run is a bare
  ``ray.init(address="local")`` (what the executor did before), measured the same way.

Usage: ``python benchmarks/studies/input_audit.py [--no-ray]``.
"""

from __future__ import annotations

import argparse
import collections
import ipaddress
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))

from audit_reproducers import outcome, reproducers  # noqa: E402
from results_md import write_section  # noqa: E402
from test_ray_local import _alive, open_sockets, process_tree  # noqa: E402

HEADING = "## audit: inputs and security"

_BARE = """
import logging, os, sys, time
from pathlib import Path
import ray
ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level=logging.ERROR)
@ray.remote
class A:
    def pid(self):
        return os.getpid()
actors = [A.remote() for _ in range(2)]
ray.get([a.pid.remote() for a in actors])
Path(sys.argv[1], "started_0").write_text("")
Path(sys.argv[1], "started_1").write_text("")
time.sleep(600)
"""


def measure_ray(driver_code: str, folder: Path) -> dict:
    """Sockets of a driver's process tree while its two actors run, then the seconds until
    the last process of the tree is gone after the driver is SIGKILLed (capped at 60 s)."""
    folder.mkdir(parents=True, exist_ok=True)
    driver = subprocess.Popen(
        [sys.executable, "-c", driver_code, str(folder)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while len(list(folder.glob("started_*"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)  # the agents are up
    tree = process_tree(driver.pid)
    sockets = open_sockets(tree)
    outside = [s for s in sockets if not ipaddress.ip_address(s[0]).is_loopback]
    tree = process_tree(driver.pid)
    names = collections.Counter()
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    start = time.monotonic()
    survivors = {p for p in tree if p != driver.pid}
    for pid in survivors:
        try:
            names[Path(f"/proc/{pid}/comm").read_text().strip()] += 1
        except OSError:
            pass
    last = 0.0
    while survivors and time.monotonic() - start < 60.0:
        time.sleep(0.1)
        alive = {p for p in survivors if _alive(p)}
        if alive != survivors:
            last = time.monotonic() - start
        survivors = alive
    left = len(survivors)
    for pid in survivors:
        os.kill(pid, signal.SIGKILL)
    return {
        "processes": len(tree) - 1,
        "sockets": len(sockets),
        "outside": len(outside),
        "gone_after_s": last if not left else float("nan"),
        "left_after_60s": left,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray measurement")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cases = reproducers(Path(tmp) / "inputs")
        results = [(item, what, outcome(thunk)) for item, what, thunk in cases]
        ray_rows = []
        if not args.no_ray:
            from test_ray_local import _DRIVER

            ray_rows = [
                ("bare ray.init(address='local') (baseline)", measure_ray(_BARE, Path(tmp) / "b")),
                ("RayExecutor (start_local_ray)", measure_ray(_DRIVER, Path(tmp) / "e")),
            ]
    counts = collections.Counter(result for _, _, result in results)
    lines = [
        HEADING,
        "",
        f"{len(results)} reproducers of models and inputs that must be refused: "
        f"**{counts['typed']} typed errors (GraspInputError)**, "
        f"{sum(v for k, v in counts.items() if k.startswith('untyped'))} untyped errors, "
        f"{counts['accepted']} accepted (tests/test_audit_inputs.py requires all typed).",
        "",
        "| item | reproducer | outcome now |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {item} | `{what}` | {result} |" for item, what, result in results]
    if ray_rows:
        lines += [
            "",
            "Item 1, a local `--backend ray` with 2 actors running, measured from /proc: the "
            "listening TCP and bound UDP sockets of the driver's process tree, and the time "
            "until its last process is gone after the driver is SIGKILLed (tests/"
            "test_ray_local.py requires 0 off loopback and none left after 10 s):",
            "",
            "| start-up | processes | sockets | off loopback | last process gone after "
            "SIGKILL | left after 60 s |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for label, row in ray_rows:
            gone = "> 60 s" if row["left_after_60s"] else f"{row['gone_after_s']:.1f} s"
            lines.append(
                f"| {label} | {row['processes']} | {row['sockets']} | {row['outside']} | "
                f"{gone} | {row['left_after_60s']} |"
            )
    write_section(HEADING, "\n".join(lines))
    print("\n".join(lines))
    return 0 if counts["typed"] == len(results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
