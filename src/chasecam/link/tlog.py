"""Telemetry logs (.tlog) as MAVProxy writes them, and what a flight's log says.

A .tlog is the MAVLink packets of both directions in order, each preceded by its time as
an 8-byte big-endian count of microseconds since the Unix epoch (MAVProxy's
``mavproxy.py`` / pymavlink's ``mavutil.mavlogfile``); MAVExplorer, mavlogdump.py and
QGroundControl read it. Lives in ``link`` because only the link may speak pymavlink.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pymap3d
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

STAMP = struct.Struct(">Q")


def tlog_entry(unix_s: float, packet: bytes) -> bytes:
    """One .tlog record: the µs Unix timestamp, then the packet."""
    return STAMP.pack(int(round(unix_s * 1e6))) + packet


class PacketSplitter:
    """Cuts a byte stream into whole MAVLink packets (partial ones wait for the rest).

    By framing only (start byte, length, signature flag): no decoding and no CRC, which
    pymavlink does in Python at ~0.1 ms a packet; the .tlog is what arrived, as the
    readers that open it check the CRC. Bytes that do not start a packet are skipped
    and counted in ``bad``.
    """

    def __init__(self) -> None:
        self._buf = b""
        self.bad = 0

    def feed(self, data: bytes) -> list[bytes]:
        """The packets completed by ``data``."""
        buf = self._buf + data if self._buf else data
        out = []
        i, n = 0, len(buf)
        while i < n:
            if buf[i] not in (0xFD, 0xFE):
                j = min(
                    (k for k in (buf.find(b"\xfd", i), buf.find(b"\xfe", i)) if k >= 0), default=n
                )
                self.bad += 1
                i = j
                continue
            k = _packet_len(buf, i)
            if k == 0 or i + k > n:
                break  # the rest of this packet is still to come
            out.append(buf[i : i + k])
            i += k
        self._buf = buf[i:]
        return out


def _packet_len(buf: bytes, i: int) -> int:
    """Length of the packet starting at ``buf[i]`` (0 if it is not a packet start)."""
    magic = buf[i]
    if magic == 0xFD and i + 3 <= len(buf):
        signed = buf[i + 2] & 0x01
        return 10 + buf[i + 1] + 2 + (13 if signed else 0)
    if magic == 0xFE and i + 2 <= len(buf):
        return 6 + buf[i + 1] + 2
    return 0


def read_tlog(path: str | Path) -> Iterator[tuple[int, mavlink.MAVLink_message]]:
    """(µs Unix time, message) of every whole, valid record; stops at a cut-off tail.

    A record cut short by a crash (the last write before the process died) ends the
    iteration quietly: everything before it is read.
    """
    data = Path(path).read_bytes()
    mav = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
    mav.robust_parsing = True
    i, n = 0, len(data)
    while i + 8 < n:
        (us,) = STAMP.unpack_from(data, i)
        k = _packet_len(data, i + 8)
        if k == 0 or i + 8 + k > n:
            return
        try:
            msgs = mav.parse_buffer(data[i + 8 : i + 8 + k]) or []
        except Exception:  # noqa: BLE001
            msgs = []
        for m in msgs:
            if m.get_type() != "BAD_DATA":
                yield us, m
        i += 8 + k


def type_counts(path: str | Path) -> Counter[str]:
    """Messages per type in a .tlog."""
    return Counter(m.get_type() for _, m in read_tlog(path))


@dataclass
class FlightLog:
    """What a flight's .tlog says about the flight (``chasecam logs``)."""

    start_unix_s: float = math.nan
    duration_s: float = 0.0
    distance_m: float = 0.0
    max_alt_m: float = math.nan
    mode_s: dict[str, float] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    messages: int = 0


_FAILSAFE_WORDS = ("failsafe", "fence", "ekf", "glitch", "battery", "crash", "lost")


def summarise(path: str | Path, vehicle_sysid: int = 0) -> FlightLog:
    """Duration, distance flown (horizontal, GLOBAL_POSITION_INT), highest altitude above
    home, time in each flight mode (the autopilot's HEARTBEAT) and problems: warning-or-
    worse STATUSTEXTs from the vehicle, and ``system_status`` CRITICAL/EMERGENCY."""
    out = FlightLog()
    first = last = None
    prev_ned = None
    ref = None
    mode, mode_t = None, None
    critical = False
    for us, m in read_tlog(path):
        out.messages += 1
        t = us * 1e-6
        first = t if first is None else first
        last = t
        src = m.get_srcSystem()
        tp = m.get_type()
        if tp == "HEARTBEAT" and m.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
            if vehicle_sysid and src != vehicle_sysid:
                continue
            name = mavutil.mode_string_v10(m)
            if mode is not None and mode_t is not None:
                out.mode_s[mode] = out.mode_s.get(mode, 0.0) + (t - mode_t)
            mode, mode_t = name, t
            bad = m.system_status in (mavlink.MAV_STATE_CRITICAL, mavlink.MAV_STATE_EMERGENCY)
            if bad and not critical:
                out.problems.append(f"{t - first:7.1f} s  vehicle in failsafe (system_status)")
            critical = bad
        elif tp == "GLOBAL_POSITION_INT":
            lat, lon = m.lat * 1e-7, m.lon * 1e-7
            if ref is None:
                ref = (lat, lon)
            n, e, _ = pymap3d.geodetic2ned(lat, lon, 0.0, ref[0], ref[1], 0.0)
            if prev_ned is not None:
                out.distance_m += math.hypot(n - prev_ned[0], e - prev_ned[1])
            prev_ned = (n, e)
            alt = m.relative_alt * 1e-3
            out.max_alt_m = alt if not alt <= out.max_alt_m else out.max_alt_m
        elif tp == "STATUSTEXT" and m.severity <= mavlink.MAV_SEVERITY_WARNING:
            text = m.text.rstrip("\x00") if isinstance(m.text, str) else str(m.text)
            if m.get_srcComponent() != mavlink.MAV_COMP_ID_ONBOARD_COMPUTER or any(
                w in text.lower() for w in _FAILSAFE_WORDS
            ):
                out.problems.append(f"{t - first:7.1f} s  {text}")
    if first is not None and last is not None:
        out.start_unix_s = first
        out.duration_s = last - first
        if mode is not None and mode_t is not None:
            out.mode_s[mode] = out.mode_s.get(mode, 0.0) + (last - mode_t)
    return out
