"""Benchmark: the simulated vehicle alone, lockstep, flying a 60 s chase-like flight.

A companion-like client (pymavlink, sysid 1 / compid 191) requests the companion's
streams, arms, takes off to 12 m and sends SET_POSITION_TARGET_GLOBAL_INT position+yaw
targets at 10 Hz along a circle, while the vehicle steps at 100 Hz (or --dt). The client's
bytes are packed beforehand and the vehicle's output is drained but not parsed, so the
time is the vehicle's own. Prints simulated seconds per wall second (goal: ≥ 100× on one
core).

    .venv/bin/python benchmarks/bench_vehicle.py [--seconds 60] [--dt 0.01] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import Home, SimVehicle

STREAMS = ((30, 0.02), (33, 0.04), (285, 0.04), (24, 0.2), (1, 0.5), (245, 0.5))


class _Sink:
    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, data: bytes) -> None:
        self.buf.extend(data)


def flight(seconds: float, dt: float, seed: int) -> tuple[float, float, float, int]:
    """Fly once; returns (wall s, CPU s, final altitude m, bytes the vehicle sent)."""
    home = Home(-35.363261, 149.165230, 584.0, 0.0)
    v = SimVehicle(home, np.random.default_rng(seed), {"WPNAV_SPEED": 500})
    sink = _Sink()
    c = mavlink.MAVLink(sink, srcSystem=1, srcComponent=191)
    for mid, iv in STREAMS:
        c.command_long_send(1, 1, 511, 0, mid, iv * 1e6, 0, 0, 0, 0, 0)
    got = 0
    t_next_sp = 0.0
    t_next_hb = 0.0
    armed_sent = takeoff_sent = False
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    n = int(round(seconds / dt))
    for k in range(n):
        t = k * dt
        if t >= 1.0 and not armed_sent:
            c.command_long_send(1, 1, 176, 0, 1, 4, 0, 0, 0, 0, 0)
            c.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
            armed_sent = True
        if t >= 1.5 and not takeoff_sent:
            c.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 12)
            takeoff_sent = True
        if t >= t_next_hb:
            c.heartbeat_send(18, 8, 0, 0, 4)
            t_next_hb += 1.0
        if t >= 12.0 and t >= t_next_sp:
            t_next_sp = t + 0.1
            ang = 0.1 * (t - 12.0)
            lat, lon, _ = pymap3d.ned2geodetic(
                20 * math.cos(ang),
                20 * math.sin(ang),
                0.0,
                home.lat_deg,
                home.lon_deg,
                home.alt_amsl_m,
            )
            c.set_position_target_global_int_send(
                0,
                1,
                1,
                6,
                2552,
                int(lat * 1e7),
                int(lon * 1e7),
                12.0,
                0,
                0,
                0,
                0,
                0,
                0,
                ang + math.pi,
                0,
            )
            c.command_long_send(1, 1, 1000, 0, -30, 0, math.nan, math.nan, 0, 0, 0)
        if sink.buf:
            v.receive(bytes(sink.buf))
            sink.buf.clear()
        v.step(dt)
        got += len(v.drain())
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    return wall, cpu, float(-v.body.state.pos_ned_m[2]), got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    walls, cpus = [], []
    for i in range(a.repeat):
        wall, cpu, alt, got = flight(a.seconds, a.dt, i)
        walls.append(wall)
        cpus.append(cpu)
        print(
            f"run {i}: {a.seconds:.0f} s simulated in {wall:.3f} s wall, {cpu:.3f} s CPU "
            f"({a.seconds / cpu:.0f}x real time on one core), final alt {alt:.1f} m, "
            f"{got} bytes out"
        )
    best, best_cpu = min(walls), min(cpus)
    steps = a.seconds / a.dt
    print(
        f"vehicle lockstep: {a.seconds / best_cpu:.0f}x real time per CPU second "
        f"({a.seconds / best:.0f}x by wall clock on this possibly shared machine), best of "
        f"{a.repeat}, dt {a.dt} s, {steps:.0f} steps, {1e6 * best_cpu / steps:.0f} us/step"
    )


if __name__ == "__main__":
    main()
