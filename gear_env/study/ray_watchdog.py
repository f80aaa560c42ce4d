"""The watchdog of an in-process Ray instance: when its driver dies, Ray's processes go too.

A Ray instance started by ``ray.init()`` in a driver runs a raylet, a GCS server, worker
processes and per-node agents (the dashboard agent, the runtime-env agent). When the
driver is killed (SIGKILL: nothing runs in it), the raylet and the GCS notice, but the
agents and the idle workers live on for a minute. This process, started by
:class:`~gear_env.study.executors.RayExecutor` in a session of its own, blocks on a pidfd
of the driver; when the driver exits it sends SIGTERM to every process of this user that
belongs to the instance, waits up to :data:`GRACE_S` for them, then SIGKILLs the rest. A
process belongs to it if its environment holds ``GEAR_ENV_RAY_DRIVER=DRIVER_PID`` (the
executor sets it in the driver before ``ray.init``, and every Ray process started from
there inherits it: the workers rename their command line, not their environment) or its
command line names the session directory. The executor's ``close`` ends the watchdog
after a normal ``ray.shutdown()``.

Run as ``python -m gear_env.study.ray_watchdog DRIVER_PID SESSION_DIR``. Linux only (it
reads ``/proc``); elsewhere it exits at once.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import time
from pathlib import Path

__all__ = ["DRIVER_VARIABLE", "GRACE_S", "session_processes", "wait_for_exits", "watch"]

#: Seconds Ray's processes get to exit after SIGTERM before they are killed.
GRACE_S = 2.0
#: The environment variable that marks the processes of a driver's Ray instance.
DRIVER_VARIABLE = "GEAR_ENV_RAY_DRIVER"


def session_processes(driver: int, session_dir: str) -> list[int]:
    """PIDs of this user's processes of ``driver``'s Ray instance (see the module)."""
    me, uid = os.getpid(), os.getuid()
    mark = f"{DRIVER_VARIABLE}={driver}\0".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) in (me, driver):
            continue
        try:
            if entry.stat().st_uid != uid:
                continue
            cmdline = (entry / "cmdline").read_bytes()
            environ = (entry / "environ").read_bytes()
        except OSError:
            continue
        named = bool(session_dir) and session_dir.encode() in cmdline
        if (b"\0" + mark) in (b"\0" + environ) or named:
            found.append(int(entry.name))
    return found


def wait_for_exits(pids: list[int], timeout: float) -> list[int]:
    """Wait until ``pids`` have exited (their pidfds become readable: an event, not a
    poll) or ``timeout`` s passed; the ones still running."""
    handles = {}
    for pid in pids:
        try:
            handles[pid] = os.pidfd_open(pid)
        except OSError:
            continue  # gone already
    try:
        end = time.monotonic() + timeout
        pending = dict(handles)
        while pending and (left := end - time.monotonic()) > 0:
            ready, _, _ = select.select(list(pending.values()), [], [], left)
            pending = {p: fd for p, fd in pending.items() if fd not in ready}
        return list(pending)
    finally:
        for fd in handles.values():
            os.close(fd)


def _signal(pids: list[int], sig: int) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except OSError:
            pass


def watch(driver: int, session_dir: str) -> None:
    """Block until ``driver`` exits, then end the processes of ``session_dir``."""
    try:
        handle = os.pidfd_open(driver)
    except ProcessLookupError:
        handle = None  # died before the watch began
    if handle is not None:
        select.select([handle], [], [])
        os.close(handle)
    pids = session_processes(driver, session_dir)
    _signal(pids, signal.SIGTERM)
    _signal(wait_for_exits(pids, GRACE_S), signal.SIGKILL)


def main(argv: list[str]) -> int:
    if len(argv) != 2 or not argv[0].isdigit() or not hasattr(os, "pidfd_open"):
        return 0
    # Ctrl-C in the driver's terminal is the driver's business, not this process's.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch(int(argv[0]), argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
