"""``chasecam sitl``: the simulated Copter as its own process, behind real sockets.

The vehicle (:class:`chasecam.sim.vehicle.SimVehicle`) steps at 100 Hz of simulated
time, paced to ``speedup`` × wall-clock time. Each ``--out`` endpoint is a pymavlink
``mavutil`` connection (``udpout:HOST:PORT`` sends to a ground station listening there,
``udpin:HOST:PORT`` listens, ``tcpin:HOST:PORT`` accepts one TCP client, ``tcp:HOST:PORT``
connects). Endpoint *i* is the vehicle's MAVLink channel *i*, as ArduPilot's SERIALi: it
has its own stream rates (``SRi_*``, SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM) and gets
the replies to what arrived on it, plus what ArduPilot sends to every channel (HEARTBEAT,
STATUSTEXT, PARAM_VALUE after a PARAM_SET; see :mod:`chasecam.sim.vehicle.channels`).
The simulated radio (:class:`Radio`) can drop a percentage of packets in each direction
(each endpoint's own) and go silent during scheduled outages (simulated seconds).

A scenario's fault schedule (:class:`FaultSchedule`) changes vehicle parameters at given
simulated times the way a tester does in ArduPilot's SITL: a PARAM_SET from the tester's
ground station (MAVProxy's ``param set SIM_GPS1_GLTCH_X 0.0002``), on its own local link
(the SITL console), so the radio's faults do not apply to it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs.fence import FenceItem
from chasecam.sim.fence_upload import upload_fence
from chasecam.sim.vehicle import Home, SimVehicle

STEP_S = 0.01
TESTER_SYSID = 255  # the tester's ground station (MAVProxy)
TESTER_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER
TESTER_LINK = 99  # the vehicle parses it separately from the radio links


class _Packets:
    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.packets.append(bytes(data))


@dataclass(frozen=True)
class Fault:
    """Set vehicle parameter ``param`` to ``value`` (ArduPilot units) at ``at_s`` (sim s)."""

    at_s: float
    param: str
    value: float


class FaultSchedule:
    """Scheduled parameter changes, delivered to the vehicle as a tester's PARAM_SET.

    Parameters
    ----------
    faults : sequence of Fault
        In any order; applied in time order (ties in the given order).
    """

    def __init__(self, faults: Sequence[Fault] = ()) -> None:
        self.pending = sorted(faults, key=lambda f: f.at_s)
        self.applied: list[Fault] = []
        self._sink = _Packets()
        self._mav = mavlink.MAVLink(self._sink, srcSystem=TESTER_SYSID, srcComponent=TESTER_COMPID)

    def apply(self, vehicle: SimVehicle) -> list[Fault]:
        """Send every fault due by the vehicle's time; returns those sent now."""
        now: list[Fault] = []
        while self.pending and self.pending[0].at_s <= vehicle.t_s + 1e-9:
            f = self.pending.pop(0)
            self._mav.param_set_send(
                vehicle.sysid, 1, f.param.encode(), float(f.value), mavlink.MAV_PARAM_TYPE_REAL32
            )
            now.append(f)
        if now:
            data = b"".join(self._sink.packets)
            self._sink.packets = []
            vehicle.receive(data, link=TESTER_LINK)
            self.applied.extend(now)
        return now


@dataclass
class Radio:
    """Link faults of the simulated radio.

    Parameters
    ----------
    loss_pct : float
        Chance (%) that any one packet, either way, is lost.
    outages_s : sequence of (start, end)
        Simulated-time windows (s) in which nothing gets through.
    """

    loss_pct: float = 0.0
    outages_s: Sequence[tuple[float, float]] = field(default_factory=tuple)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def passes(self, t_s: float) -> bool:
        """Whether one packet at simulated time ``t_s`` gets through."""
        for a, b in self.outages_s:
            if a <= t_s < b:
                return False
        return not (self.loss_pct > 0 and self.rng.random() * 100.0 < self.loss_pct)


@dataclass
class SitlConfig:
    """Everything a ``chasecam sitl`` run needs."""

    outs: list[str]
    home: Home
    seed: int = 0
    speedup: float = 1.0
    params: dict[str, float] = field(default_factory=dict)
    radio_loss_pct: float = 0.0
    radio_outages_s: list[tuple[float, float]] = field(default_factory=list)
    duration_s: float | None = None
    faults: list[Fault] = field(default_factory=list)
    fence: list[FenceItem] = field(default_factory=list)  # uploaded before the first step


def parse_home(text: str) -> Home:
    """``lat,lon,alt,heading`` (deg, deg, m AMSL, deg) → Home; ValueError naming the problem."""
    parts = text.split(",")
    if len(parts) not in (3, 4):
        raise ValueError(f"--home must be lat,lon,alt[,heading], got {text!r}")
    try:
        vals = [float(x) for x in parts]
    except ValueError:
        raise ValueError(f"--home must be numbers lat,lon,alt[,heading], got {text!r}") from None
    if not all(math.isfinite(x) for x in vals):
        raise ValueError(f"--home values must be finite, got {text!r}")
    lat, lon, alt = vals[:3]
    heading = vals[3] if len(vals) == 4 else 0.0
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and -500 <= alt <= 9000):
        raise ValueError(f"--home out of range (lat ±90, lon ±180, alt -500..9000 m): {text!r}")
    return Home(lat, lon, alt, heading)


def parse_outages(text: str) -> list[tuple[float, float]]:
    """``START-END,START-END`` (simulated s) → windows; ValueError naming the bad one."""
    out = []
    for chunk in filter(None, (c.strip() for c in text.split(","))):
        try:
            a, b = (float(x) for x in chunk.split("-", 1))
        except ValueError:
            raise ValueError(f"--radio-outage: expected START-END seconds, got {chunk!r}") from None
        if not (0 <= a < b):
            raise ValueError(f"--radio-outage: need 0 <= START < END, got {chunk!r}")
        out.append((a, b))
    return out


def open_endpoint(device: str) -> mavutil.mavfile:
    """A pymavlink connection for one ``--out`` string; ValueError with what is allowed."""
    kinds = ("udpout:", "udpin:", "tcpin:", "tcp:", "udp:")
    if not device.startswith(kinds):
        raise ValueError(
            f"--out {device!r}: use one of udpout:HOST:PORT, udpin:HOST:PORT, "
            "tcpin:HOST:PORT, tcp:HOST:PORT"
        )
    try:
        return mavutil.mavlink_connection(device, source_system=1, source_component=1)
    except (OSError, ValueError) as exc:
        raise ValueError(f"--out {device!r}: cannot open: {exc}") from exc


class Sitl:
    """The vehicle, its endpoints and radio, and the paced main loop."""

    def __init__(self, cfg: SitlConfig) -> None:
        if not (math.isfinite(cfg.speedup) and 0 < cfg.speedup <= 1000):
            raise ValueError(f"--speedup must be in (0, 1000], got {cfg.speedup}")
        r_vehicle, r_radio = (
            np.random.default_rng(s) for s in np.random.SeedSequence(cfg.seed).spawn(2)
        )
        self.cfg = cfg
        self.vehicle = SimVehicle(cfg.home, r_vehicle, cfg.params, links=range(len(cfg.outs)))
        if cfg.fence:
            upload_fence(self.vehicle, cfg.fence)
        self.radio = Radio(cfg.radio_loss_pct, tuple(cfg.radio_outages_s), r_radio)
        self.faults = FaultSchedule(cfg.faults)
        self.links = [open_endpoint(d) for d in cfg.outs]

    def poll(self) -> None:
        """Move bytes between the sockets and the vehicle."""
        v = self.vehicle
        for i, link in enumerate(self.links):
            for _ in range(200):
                try:
                    data = link.recv(65536)
                except OSError:
                    data = b""
                if not data:
                    break
                if isinstance(data, str):
                    data = data.encode("latin-1")
                # loss is applied per received datagram/chunk (one packet each over UDP)
                if self.radio.passes(v.t_s):
                    v.receive(bytes(data), link=i)
        out = v.drain_links()
        for i, link in enumerate(self.links):
            packets = [p for p in out.get(i, ()) if self.radio.passes(v.t_s)]
            if not packets:
                continue
            try:
                if isinstance(link, mavutil.mavudp):
                    for p in packets:  # one datagram per packet, as ArduPilot
                        link.write(p)
                else:
                    link.write(b"".join(packets))
            except OSError:
                pass

    def run(
        self,
        on_tick: Callable[[SimVehicle], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        """Step and pace until ``duration_s`` (if set) or ``should_stop()``."""
        v = self.vehicle
        wall0 = time.monotonic()
        next_tick = 0.0
        while self.cfg.duration_s is None or v.t_s < self.cfg.duration_s:
            if should_stop is not None and should_stop():
                break
            self.poll()
            v.step(STEP_S)
            self.faults.apply(v)
            if on_tick is not None and v.t_s >= next_tick:
                next_tick += 1.0
                on_tick(v)
            ahead = v.t_s / self.cfg.speedup - (time.monotonic() - wall0)
            if ahead > 0:
                time.sleep(min(ahead, 0.05))
        self.poll()

    def close(self) -> None:
        """Close every endpoint."""
        for link in self.links:
            try:
                link.close()
            except OSError:
                pass
