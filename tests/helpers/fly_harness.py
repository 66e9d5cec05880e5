"""Run ``chasecam fly`` (and friends) as real processes on loopback for tests."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from sitl_harness import free_tcp_port, free_udp_port

from chasecam.sim.relay import UdpRelay

__all__ = ["UdpRelay", "free_tcp_port", "free_udp_port", "spawn", "stop", "wait_for"]

ROOT = Path(__file__).resolve().parents[2]
CHASECAM = [sys.executable, "-m", "chasecam.app.cli"]


def spawn(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    """``chasecam ARGS`` with stdout and stderr to ``log``."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    fh = open(log, "wb")  # noqa: SIM115 - closed with the process by stop()
    return subprocess.Popen(CHASECAM + args, stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=ROOT)


def stop(p: subprocess.Popen[bytes], sig: int = signal.SIGTERM, timeout_s: float = 10.0) -> int:
    """Signal ``p`` and wait for it (killed if it will not go); its exit code."""
    if p.poll() is None:
        p.send_signal(sig)
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)
    return int(p.returncode)


def wait_for(fn, timeout_s: float, poll_s: float = 0.05):  # noqa: ANN001, ANN201
    """``fn()``'s first truthy value within ``timeout_s`` (wall), else its last value."""
    end = time.monotonic() + timeout_s
    got = fn()
    while not got and time.monotonic() < end:
        time.sleep(poll_s)
        got = fn()
    return got
