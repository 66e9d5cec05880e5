"""Frame-to-setpoint latency of ``chasecam fly``, measured at the receiver.

Three processes on this machine, in real time: ``chasecam sitl --scenario walk`` (the
vehicle and its world camera, serving MJPEG with each part's capture time), this script's
UDP relay standing in for the vehicle's radio (:class:`chasecam.sim.relay.UdpRelay`), and
``chasecam fly`` with the colour detector at 640×480 30 fps. For every setpoint the
relay receives, the frame it was built from is found in the world's truth file (fly puts
the frame's capture time, on the vehicle's clock, in the message's ``time_boot_ms``; the
relay maps the vehicle's clock to Unix time itself, from the vehicle's own messages), and
the latency is the setpoint's arrival at the relay minus that frame's capture time as the
world stamped it. Nothing is taken from what fly says about its own timing.

``chasecam bench --fly-latency`` and ``benchmarks/bench_fly_latency.py`` run it.
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from chasecam.sim.relay import UdpRelay

CHASECAM = [sys.executable, "-m", "chasecam.app.cli"]
MATCH_S = 0.012  # a setpoint's capture time must lie this close to a frame's (frames: 33 ms)


def _port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def measure(duration_s: float, scenario: str = "walk") -> dict[str, float]:
    """Run the three processes for ``duration_s`` of following; the latency statistics."""
    tmp = Path(tempfile.mkdtemp(prefix="chasecam-latency-"))
    fly_port, cam_port = _port(socket.SOCK_DGRAM), _port(socket.SOCK_STREAM)
    relay = UdpRelay(fly_port)
    truth = tmp / "truth.jsonl"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    sitl = subprocess.Popen(
        [*CHASECAM, "sitl", "--scenario", scenario, "--quiet", "--speedup", "1",
         "--out", f"udpout:127.0.0.1:{relay.vehicle_port}",
         "--camera", f"127.0.0.1:{cam_port}", "--truth", str(truth)],
        stdout=subprocess.DEVNULL, stderr=open(tmp / "sitl.log", "wb"), env=env,
    )  # fmt: skip
    fly = subprocess.Popen(
        [*CHASECAM, "fly", "--scenario", scenario, "--connect", f"udpin:127.0.0.1:{fly_port}",
         "--camera", f"http://127.0.0.1:{cam_port}/camera.mjpg", "--set", "consent.takeoff=true",
         "--duration", str(duration_s + 25.0)],
        stdout=subprocess.DEVNULL, stderr=open(tmp / "fly.log", "wb"), env=env,
    )  # fmt: skip
    try:
        fly.wait(duration_s + 60.0)
    finally:
        for p in (fly, sitl):
            if p.poll() is None:
                p.terminate()
                p.wait(10)
        relay.close()
    frames = []
    for line in truth.read_text().splitlines():
        r = json.loads(line)
        if r.get("type") == "frame":
            frames.append((r["capture_unix_s"], r.get("published_unix_s", math.nan)))
    frames.sort()
    caps = np.array([f[0] for f in frames])
    served = np.array([f[1] for f in frames])
    boot = relay.vehicle_boot_unix_s
    assert boot is not None and caps.size, f"no run: see {tmp}"
    lat, cam = [], []
    for t_mono, m in list(relay.from_fly):
        if m.get_type() != "SET_POSITION_TARGET_GLOBAL_INT" or m.time_boot_ms == 0:
            continue
        cap = boot + m.time_boot_ms * 1e-3
        k = int(np.searchsorted(caps, cap))
        near = [j for j in (k - 1, k) if 0 <= j < caps.size]
        j = min(near, key=lambda j: abs(caps[j] - cap))
        if abs(caps[j] - cap) > MATCH_S:
            continue
        lat.append((t_mono + relay.epoch_offset_s - caps[j]) * 1e3)
        cam.append((served[j] - caps[j]) * 1e3)
    a, c = np.array(lat), np.array(cam)
    # the simulated camera's own share (render and encode before it serves the frame), and
    # the rest: transfer, decode, chasecam's pipeline and control, the setpoint's way back
    fly_share = a - c
    fly_log = (tmp / "fly.log").read_text(errors="replace")
    following = "following track" in fly_log
    return {
        "setpoints_matched": float(a.size),
        "latency_ms_median": _percentile(a, 50),
        "latency_ms_p90": _percentile(a, 90),
        "latency_ms_p99": _percentile(a, 99),
        "latency_ms_max": _percentile(a, 100),
        "camera_ms_median": _percentile(c, 50),
        "after_served_ms_median": _percentile(fly_share, 50),
        "after_served_ms_p99": _percentile(fly_share, 99),
        "followed": float(following),
    }


def _percentile(values: np.ndarray, q: float) -> float:
    """The ``q``-th percentile of the finite ``values`` (NaN if there are none)."""
    finite = values[np.isfinite(values)]
    return float(np.percentile(finite, q)) if finite.size else float("nan")
