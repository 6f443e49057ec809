"""The reaper of a local Ray instance (:mod:`drake_grasp.pipeline.ray_local`), run as
``python -I ray_reaper.py DRIVER_PID`` with the driver's pipe as standard input.

Every 0.25 s it records the driver's descendants that started after the reaper and whose
command line names Ray (``gcs_server``, ``raylet``, ``ray::...``, Ray's Python helpers), each by
pid and start time. When its standard input closes (the driver ended, or died: the kernel
closes the pipe) it SIGKILLs every recorded process that is still the same process (same start
time) and exits. Linux only (it reads ``/proc``); standard library only, so it starts in tens
of milliseconds.
"""

import os
import select
import signal
import sys

_POLL = 0.25


def _stat(pid: int):
    """(ppid, start time in clock ticks) of ``pid`` from /proc, or None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as file:
            text = file.read()
    except OSError:
        return None
    fields = text[text.rfind(b")") + 2 :].split()  # after "pid (comm) "
    return int(fields[1]), int(fields[19])


def _is_ray(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as file:
            return b"ray" in file.read()
    except OSError:
        return False


def _descendants(root: int, since: int) -> dict:
    """pid -> start time of the Ray processes below ``root`` started at or after ``since``."""
    children: dict = {}
    starts: dict = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            stat = _stat(int(entry))
            if stat is not None:
                children.setdefault(stat[0], []).append(int(entry))
                starts[int(entry)] = stat[1]
    found, stack = {}, [root]
    while stack:
        for child in children.get(stack.pop(), ()):
            stack.append(child)
            if starts[child] >= since and child != os.getpid() and _is_ray(child):
                found[child] = starts[child]
    return found


def main(driver: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    me = _stat(os.getpid())
    since = me[1] if me is not None else 0
    known: dict = {}
    while True:
        known.update(_descendants(driver, since))
        ready, _, _ = select.select([sys.stdin.buffer], [], [], _POLL)
        if ready and not os.read(sys.stdin.fileno(), 4096):
            break  # the driver's end of the pipe is closed
    for pid, start in known.items():
        stat = _stat(pid)
        if stat is not None and stat[1] == start:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


if __name__ == "__main__":
    main(int(sys.argv[1]))
