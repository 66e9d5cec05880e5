"""MAVProxy (the real ground station, sysid 255) flies ``chasecam sitl``.

MAVProxy is driven through its command line on stdin: it must detect the vehicle, load
its parameters (its MAVFTP attempt is refused, so it falls back to PARAM_REQUEST_LIST),
then ``mode guided``, ``arm throttle``, ``takeoff 10``, ``guided LAT LON ALT``, ``rtl``.
A passive pymavlink observer on a second endpoint checks what the vehicle really does,
until it has landed and disarmed. Every wait has a timeout; both processes are killed.
"""

from __future__ import annotations

import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from sitl_harness import CHASECAM, ROOT, _connect, free_udp_port

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")


class _Lines:
    """MAVProxy's stdout, read on a thread, waited on with timeouts."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.q: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, args=(proc,), daemon=True).start()

    def _read(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self.q.put(line)

    def expect(self, needle: str, timeout: float = 30.0) -> str:
        for line in self.seen:
            if needle in line:
                self.seen.remove(line)
                return line
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.q.get(timeout=0.2)
            except queue.Empty:
                continue
            if needle in line:
                return line
            self.seen.append(line)
        raise AssertionError(
            f"MAVProxy never printed {needle!r}; last lines: {[s.strip() for s in self.seen[-15:]]}"
        )


@pytest.mark.skipif(
    not MAVPROXY.exists() and shutil.which("mavproxy.py") is None,
    reason="MAVProxy is a test dependency: pip install -e '.[test]'",
)
def test_mavproxy_detects_loads_params_and_flies_guided_takeoff_reposition_rtl(tmp_path):
    mp_port, obs_port = free_udp_port(), free_udp_port()
    observer = _connect(obs_port, 254, 190, 6, 8)
    observer.heartbeats = False  # a passive listener: MAVProxy is the ground station
    sitl = subprocess.Popen(
        [
            *CHASECAM,
            "sitl",
            "--quiet",
            "--speedup",
            "4",
            "--seed",
            "3",
            "--out",
            f"udpout:127.0.0.1:{mp_port}",
            "--out",
            f"udpout:127.0.0.1:{obs_port}",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    exe = str(MAVPROXY) if MAVPROXY.exists() else shutil.which("mavproxy.py")
    mp = subprocess.Popen(
        [
            sys.executable,
            exe,
            f"--master=udpin:127.0.0.1:{mp_port}",
            "--no-state",
            f"--state-basedir={tmp_path}",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=tmp_path,
        env=dict(os.environ, PYTHONUNBUFFERED="1", HOME=str(tmp_path)),
    )
    out = _Lines(mp)

    def send(cmd: str) -> None:
        mp.stdin.write(cmd + "\n")
        mp.stdin.flush()

    try:
        out.expect("Detected vehicle 1:1", 30)
        n = int(out.expect("Received", 40).split("Received")[1].split()[0])
        from chasecam.sim.vehicle.params import DEFAULTS

        assert n == len(DEFAULTS)
        observer.wait("HEARTBEAT", timeout=20)
        # the observer's own position stream (MAVProxy may have asked for it already)
        observer.conn.mav.command_long_send(1, 1, 511, 0, 33, 200000, 0, 0, 0, 0, 0)
        observer.wait("GLOBAL_POSITION_INT", timeout=30)
        send("mode guided")
        out.expect("Mode GUIDED")
        send("arm throttle")
        out.expect("ARMED")
        send("takeoff 10")
        out.expect("NAV_TAKEOFF: ACCEPTED")
        observer.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 9000, timeout=40)
        home = observer.wait("GLOBAL_POSITION_INT")
        lat, lon = (home.lat + 2700) * 1e-7, home.lon * 1e-7  # ~30 m north
        send(f"guided {lat:.7f} {lon:.7f} 12")
        observer.wait(
            "GLOBAL_POSITION_INT",
            lambda m: abs(m.lat - (home.lat + 2700)) < 150 and abs(m.relative_alt - 12000) < 800,
            timeout=60,
        )
        send("rtl")
        out.expect("Mode RTL")
        # RTL climbs to RTL_ALT, returns, loiters, and lands within RTL (as ArduPilot)
        observer.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 14000, timeout=40)
        observer.wait("HEARTBEAT", lambda m: not m.base_mode & 128, timeout=150)
        out.expect("DISARMED", 20)
        m = observer.wait("GLOBAL_POSITION_INT")
        # landed at home (the published altitude follows the GPS: vertical sigma 0.45 m)
        assert abs(m.relative_alt) < 1500 and abs(m.lat - home.lat) < 300
    finally:
        mp.kill()
        sitl.kill()
        mp.wait(timeout=10)
        sitl.wait(timeout=10)
        observer.conn.close()
