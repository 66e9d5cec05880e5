"""A ground-station script flying a SimVehicle in process, on its simulated clock.

The script's bytes are pymavlink-encoded (sysid 255 / compid 190, as MAVProxy) and fed to
:meth:`SimVehicle.receive`; the vehicle's output is parsed back with pymavlink, so the
figures are read exactly as a script flying ArduPilot's SITL over UDP reads them, only
deterministic and faster than real time. Used by ``test_step_responses.py`` and
``test_follow.py`` to compare our vehicle with ArduPilot Copter 4.5.7's measured figures
(shared/ARDUPILOT.md, "Seen on ArduPilot Copter 4.5.7's own SITL").
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import Home, SimVehicle

CMAC = Home(-35.363261, 149.165230, 584.0, 0.0)  # ArduPilot SITL's default home
DT_S = 0.01  # the vehicle steps at 100 Hz, as inside every lockstep scenario
POS_MASK = 3576  # position only
VEL_MASK = 3527  # velocity only


class _Sink:
    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, data: bytes) -> None:
        self.buf.extend(data)


class StepRig:
    """The vehicle and one ground station (plus, optionally, a lead vehicle's sender).

    Parameters
    ----------
    params : dict, optional
        Vehicle parameter overrides.
    seed : int
        Seed of the vehicle's sensor noise.
    """

    def __init__(self, params: dict[str, float] | None = None, seed: int = 1) -> None:
        self.vehicle = SimVehicle(CMAC, np.random.default_rng(seed), params)
        self._sink = _Sink()
        self.gcs = mavlink.MAVLink(self._sink, srcSystem=255, srcComponent=190)
        self._parser = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
        self._parser.robust_parsing = True
        self.t_s = 0.0
        self.gpi: mavlink.MAVLink_global_position_int_message | None = None
        self.acks: list[mavlink.MAVLink_command_ack_message] = []
        self._next_hb_s = 0.0

    # ------------------------------------------------------------- plumbing
    def step(self) -> None:
        """One vehicle step; the messages it sent are parsed."""
        if self.t_s >= self._next_hb_s:
            self.gcs.heartbeat_send(6, 8, 0, 0, 4)
            self._next_hb_s += 1.0
        if self._sink.buf:
            self.vehicle.receive(bytes(self._sink.buf))
            self._sink.buf.clear()
        self.vehicle.step(DT_S)
        self.t_s += DT_S
        for m in self._parser.parse_buffer(self.vehicle.drain()) or []:
            t = m.get_type()
            if t == "GLOBAL_POSITION_INT":
                self.gpi = m
            elif t == "COMMAND_ACK":
                self.acks.append(m)

    def run(self, seconds: float, each: Callable[[], None] | None = None) -> None:
        """Step for ``seconds``, calling ``each`` after every step."""
        for _ in range(int(round(seconds / DT_S))):
            self.step()
            if each is not None:
                each()

    def until(self, cond: Callable[[], bool], timeout_s: float) -> float:
        """Step until ``cond()``; the time it took (s). AssertionError after ``timeout_s``."""
        t0 = self.t_s
        while self.t_s - t0 < timeout_s:
            self.step()
            if cond():
                return self.t_s - t0
        raise AssertionError(f"not reached within {timeout_s} s")

    def command(self, cmd: int, *p: float) -> int:
        """COMMAND_LONG to the vehicle; its COMMAND_ACK result."""
        args = list(p) + [0.0] * (7 - len(p))
        n = len(self.acks)
        self.gcs.command_long_send(1, 1, cmd, 0, *args)
        self.until(lambda: len(self.acks) > n, 2.0)
        return int(self.acks[-1].result)

    # ------------------------------------------------------------- readings
    @property
    def ned_m(self) -> np.ndarray:
        """Position from the last GLOBAL_POSITION_INT, local NED about home (m)."""
        m = self.gpi
        assert m is not None
        h = CMAC
        n, e, _ = pymap3d.geodetic2ned(
            m.lat * 1e-7, m.lon * 1e-7, h.alt_amsl_m, h.lat_deg, h.lon_deg, h.alt_amsl_m
        )
        return np.array([n, e, -m.relative_alt * 1e-3])

    @property
    def speed_m_s(self) -> float:
        """Horizontal speed from the last GLOBAL_POSITION_INT (m/s)."""
        m = self.gpi
        assert m is not None
        return math.hypot(m.vx, m.vy) / 100.0

    # -------------------------------------------------------------- flights
    def ready(self) -> None:
        """GLOBAL_POSITION_INT at 50 Hz, GUIDED once a position estimate exists, armed."""
        assert self.command(511, 33, 20000) == 0
        self.until(lambda: self.vehicle.sensors.has_position, 30.0)
        self.run(1.0)
        assert self.command(176, 1, 4) == 0
        assert self.command(400, 1) == 0

    def takeoff_time(self, alt_m: float = 10.0) -> float:
        """Seconds from NAV_TAKEOFF to relative_alt above ``alt_m`` − 0.5 m."""
        self.ready()
        n = len(self.acks)
        self.gcs.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, alt_m)
        t0 = self.t_s
        self.until(lambda: len(self.acks) > n, 2.0)
        assert self.acks[-1].result == 0
        self.until(lambda: self.gpi.relative_alt > (alt_m - 0.5) * 1000, 60.0)
        return self.t_s - t0

    def airborne(self, alt_m: float = 10.0, settle_s: float = 8.0) -> None:
        """Take off and hover for ``settle_s``."""
        self.takeoff_time(alt_m)
        self.run(settle_s)

    def velocity(self, vn: float, ve: float = 0.0) -> None:
        """One SET_POSITION_TARGET_LOCAL_NED velocity target (m/s, NED)."""
        self.gcs.set_position_target_local_ned_send(
            0, 1, 1, 1, VEL_MASK, 0, 0, 0, vn, ve, 0, 0, 0, 0, 0, 0
        )

    def position(self, ned: np.ndarray) -> None:
        """One SET_POSITION_TARGET_LOCAL_NED position target (m, NED about home)."""
        self.gcs.set_position_target_local_ned_send(
            0, 1, 1, 1, POS_MASK, ned[0], ned[1], ned[2], 0, 0, 0, 0, 0, 0, 0, 0
        )

    def velocity_step(self, speed: float = 5.0, seconds: float = 8.0) -> tuple[float, float]:
        """Velocity targets north at 20 Hz: (s to reach 0.9 × speed, peak speed m/s)."""
        t0 = self.t_s
        reached: float | None = None
        peak = 0.0
        next_s = t0
        while self.t_s - t0 < seconds:
            if self.t_s >= next_s - 1e-9:
                self.velocity(speed)
                next_s += 0.05
            self.step()
            v = self.gpi.vx / 100.0
            peak = max(peak, v)
            if reached is None and v >= 0.9 * speed:
                reached = self.t_s - t0
        assert reached is not None, f"never reached {0.9 * speed} m/s (peak {peak})"
        return reached, peak

    def brake_time(self) -> float:
        """From the current motion, one position target at the current point: s to < 0.3 m/s."""
        self.position(self.ned_m)
        return self.until(lambda: self.speed_m_s < 0.3, 20.0)

    def position_step(self, east_m: float = 30.0) -> tuple[float, float, float]:
        """A position target ``east_m`` east: (s to 90 %, s to within 1 m for good, overshoot m)."""
        start = self.ned_m
        goal = start + np.array([0.0, east_m, 0.0])
        self.position(goal)
        t0 = self.t_s
        t90: float | None = None
        last_out = 0.0
        over = 0.0
        while self.t_s - t0 < 20.0:
            self.step()
            e = float(self.ned_m[1] - start[1])
            if t90 is None and e >= 0.9 * east_m:
                t90 = self.t_s - t0
            if abs(e - east_m) > 1.0:
                last_out = self.t_s - t0
            over = max(over, e - east_m)
        assert t90 is not None
        return t90, last_out, over


def lead_east_then_north(
    rig: StepRig, speed: float = 3.0, leg_s: float = 20.0, every_s: float = 4.0
) -> list[np.ndarray]:
    """The #16 FOLLOW script: vehicle minus lead (north, east) m every ``every_s`` s.

    FOLLOW is engaged with the vehicle hovering 15 m south of a lead (sysid 42) that
    sends GLOBAL_POSITION_INT (with vx, vy) at 5 Hz through the ground station's link; the
    lead then walks ``speed`` m/s east for ``leg_s`` s and north for ``leg_s`` s.
    """
    v = rig.vehicle
    lead = mavlink.MAVLink(rig._sink, srcSystem=42, srcComponent=1)
    h = CMAC
    start = rig.ned_m
    origin = start + np.array([15.0, 0.0, 0.0])
    state = {"pos": origin.copy(), "vel": np.zeros(3), "next": rig.t_s}

    def send() -> None:
        if rig.t_s + 1e-9 < state["next"]:
            return
        state["next"] += 0.2
        n, e, d = state["pos"]
        lat, lon, alt = pymap3d.ned2geodetic(n, e, 0.0, h.lat_deg, h.lon_deg, h.alt_amsl_m)
        vn, ve, _ = state["vel"]
        lead.global_position_int_send(
            int(rig.t_s * 1000), int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 0,
            int(round(vn * 100)), int(round(ve * 100)), 0, 65535,
        )  # fmt: skip

    for _ in range(10):
        send()
        rig.step()
    assert rig.command(176, 1, 23) == 0
    assert v.mode == 23
    out = []
    steps = int(round(2 * leg_s / DT_S))
    for k in range(steps + 1):
        t = k * DT_S
        state["vel"] = np.array([0.0, speed, 0.0] if t < leg_s else [speed, 0.0, 0.0])
        if k % int(round(every_s / DT_S)) == 0:
            out.append((rig.ned_m - state["pos"])[:2])
        send()
        rig.step()
        state["pos"] = state["pos"] + state["vel"] * DT_S
    return out
