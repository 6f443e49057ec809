"""A local ``--backend ray`` instance: loopback only, and nothing of it outlives its driver.

Measured from outside with the kernel's own tables (``/proc/net/tcp*``, ``/proc/net/udp*``,
``/proc/PID/fd``), not with Ray's or psutil's view: every listening TCP socket and every bound
UDP socket of the driver's process tree must be on a loopback address; after the driver is
SIGKILLed, every process of that tree must be gone within 10 s (before: 7 of 7 listening
sockets on all interfaces, and Ray's DashboardAgent and RuntimeEnvAgent alive 40 s later).
"""

from __future__ import annotations

import ipaddress
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

_DRIVER = """
import sys, time
from pathlib import Path
from drake_grasp.pipeline.executors import RayExecutor, StopRequest, Task

flags = Path(sys.argv[1])

class Job:
    def __init__(self, grasp_id):
        self.grasp_id = grasp_id

def work(job, config, replay_dir):
    (flags / f"started_{job.grasp_id}").write_text("")
    time.sleep(120)
    return {"grasp_id": job.grasp_id, "status": "ok"}

RayExecutor(2, work=work).run(
    [Task(i, Job(i), None) for i in range(2)], lambda i, row: None, StopRequest(quiet=True)
)
"""


def _children() -> dict[int, list[int]]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                text = Path(f"/proc/{entry}/stat").read_bytes()
            except OSError:
                continue
            ppid = int(text[text.rfind(b")") + 2 :].split()[1])
            children.setdefault(ppid, []).append(int(entry))
    return children


def process_tree(root: int) -> set[int]:
    """``root`` and every process below it."""
    children, found, stack = _children(), {root}, [root]
    while stack:
        for child in children.get(stack.pop(), ()):
            found.add(child)
            stack.append(child)
    return found


def _address(hex_address: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address:
    """A /proc/net address (32-bit words in host order, little-endian here)."""
    raw = bytes.fromhex(hex_address)
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    address = ipaddress.ip_address(words)
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        return address.ipv4_mapped
    return address


def open_sockets(pids: set[int]) -> list[tuple[str, int, str]]:
    """(address, port, table) of every listening TCP and bound unconnected UDP socket that a
    process in ``pids`` holds."""
    inodes: set[str] = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    found = []
    for table, wanted in (("tcp", "0A"), ("tcp6", "0A"), ("udp", "07"), ("udp6", "07")):
        try:
            lines = Path(f"/proc/net/{table}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == wanted and inode in inodes:
                address, port = local.split(":")
                found.append((str(_address(address)), int(port, 16), table))
    return found


def _alive(pid: int) -> bool:
    try:
        text = Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return False
    return text[text.rfind(b")") + 2 :].split()[0] != b"Z"


@pytest.mark.slow
def test_local_ray_listens_on_loopback_only_and_dies_with_its_driver(tmp_path):
    pytest.importorskip("ray")
    driver = subprocess.Popen(
        [sys.executable, "-c", _DRIVER, str(tmp_path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 90
        while len(list(tmp_path.glob("started_*"))) < 2:
            assert driver.poll() is None and time.monotonic() < deadline, "Ray did not start"
            time.sleep(0.2)
        tree = process_tree(driver.pid)
        sockets = open_sockets(tree)
        # GCS, raylet (2), the driver, the two actors at least: the check looks at real sockets
        assert len(sockets) >= 5, sockets
        outside = [s for s in sockets if not ipaddress.ip_address(s[0]).is_loopback]
        assert outside == [], f"{len(outside)} of {len(sockets)} sockets off loopback: {outside}"
    finally:
        tree = process_tree(driver.pid)
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    start = time.monotonic()
    survivors = {p for p in tree if p != driver.pid}
    while survivors and time.monotonic() - start < 10.0:
        time.sleep(0.2)
        survivors = {p for p in survivors if _alive(p)}
    for pid in survivors:  # do not leave them running for the next test
        os.kill(pid, signal.SIGKILL)
    assert not survivors, f"{len(survivors)} Ray processes outlived the driver by 10 s"
