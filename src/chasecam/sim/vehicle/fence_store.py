"""The vehicle's fence items and the mission protocol for them (mission_type FENCE).

As ArduPilot's MissionItemProtocol_Fence and AC_PolyFence_loader:

- Upload: MISSION_COUNT (FENCE) → MISSION_REQUEST_INT seq 0, 1, … → MISSION_ITEM_INT
  each → MISSION_ACK (ACCEPTED once the whole fence is valid and stored; otherwise the
  error: UNSUPPORTED_FRAME for a frame that is not global, INVALID_PARAM1 for a
  non-finite or out-of-range param1, UNSUPPORTED for another command, INVALID_SEQUENCE
  for an item out of turn, ERROR for a malformed polygon). A count of 0 clears the fence.
  An upload stalled for ``UPLOAD_TIMEOUT_S`` is abandoned ("Fence upload timeout").
- Download: MISSION_REQUEST_LIST (FENCE) → MISSION_COUNT; MISSION_REQUEST_INT (or
  MISSION_REQUEST) seq → MISSION_ITEM_INT, frame GLOBAL, z 0, as ArduPilot sends them;
  a seq beyond the count → MISSION_ACK INVALID_SEQUENCE. The client's MISSION_ACK ends it.
- MISSION_CLEAR_ALL (FENCE) clears it.

The stored items are converted to NE metres about home when stored; ``breached`` says
whether a position is outside any inclusion polygon/circle or inside any exclusion one
(AC_PolyFence_loader::breached: the vehicle must be inside every inclusion fence).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs.fence import (
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    FENCE_RETURN_POINT,
    POLYGON_VERTEX_EXCLUSION,
    POLYGON_VERTEX_INCLUSION,
    FenceItem,
)

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
MAX_ITEMS = 84  # AC_PolyFence_loader's storage on a 4 kB-fence board, roughly
UPLOAD_TIMEOUT_S = 8.0
_GLOBAL_FRAMES = (
    mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
)
_COMMANDS = (
    FENCE_RETURN_POINT,
    POLYGON_VERTEX_INCLUSION,
    POLYGON_VERTEX_EXCLUSION,
    CIRCLE_INCLUSION,
    CIRCLE_EXCLUSION,
)


def validate(items: Sequence[FenceItem]) -> str:
    """'' if ``items`` form a valid fence; else what is wrong."""
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (POLYGON_VERTEX_INCLUSION, POLYGON_VERTEX_EXCLUSION):
            k = int(it.param1)
            run = items[i : i + k]
            if (
                k < 3
                or len(run) < k
                or any(r.command != it.command or int(r.param1) != k for r in run)
            ):
                return f"item {i}: a polygon needs {k} ≥ 3 vertex items of one kind"
            i += k
            continue
        if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION) and not it.param1 > 0:
            return f"item {i}: a circle needs a radius > 0"
        i += 1
    return ""


class FenceStore:
    """The stored fence, the upload in progress, and the breach test."""

    def __init__(self) -> None:
        self.items: list[FenceItem] = []
        self._polys: list[tuple[bool, np.ndarray]] = []  # (inclusion, (k, 2) NE m)
        self._circles: list[tuple[bool, float, float, float]] = []  # (incl, n, e, r)
        self._rx: list[FenceItem | None] | None = None
        self._rx_last_s = 0.0
        self._rx_from = (0, 0)

    # ------------------------------------------------------------ geometry
    def store(self, v: SimVehicle, items: Sequence[FenceItem]) -> None:
        """Replace the fence with ``items`` (already validated)."""
        self.items = list(items)
        self._polys, self._circles = [], []
        h = v.home

        def ne(it: FenceItem) -> tuple[float, float]:
            n, e, _ = pymap3d.geodetic2ned(
                it.lat_deg, it.lon_deg, h.alt_amsl_m, h.lat_deg, h.lon_deg, h.alt_amsl_m
            )
            return float(n), float(e)

        i = 0
        while i < len(self.items):
            it = self.items[i]
            if it.command in (POLYGON_VERTEX_INCLUSION, POLYGON_VERTEX_EXCLUSION):
                k = int(it.param1)
                pts = np.array([ne(r) for r in self.items[i : i + k]])
                self._polys.append((it.command == POLYGON_VERTEX_INCLUSION, pts))
                i += k
                continue
            if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
                n, e = ne(it)
                self._circles.append((it.command == CIRCLE_INCLUSION, n, e, float(it.param1)))
            i += 1

    def breached(self, pos_ned: np.ndarray) -> bool:
        """Outside an inclusion polygon/circle or inside an exclusion one."""
        n, e = float(pos_ned[0]), float(pos_ned[1])
        for inc, pts in self._polys:
            if _inside(pts, n, e) != inc:
                return True
        for inc, cn, ce, r in self._circles:
            if (math.hypot(n - cn, e - ce) <= r) != inc:
                return True
        return False

    @property
    def has_items(self) -> bool:
        return bool(self._polys or self._circles)

    # ------------------------------------------------------------ protocol
    def handle(self, v: SimVehicle, msg: mavlink.MAVLink_message) -> bool:
        """A mission-protocol message of mission_type FENCE; True if it was one."""
        if getattr(msg, "mission_type", None) != FENCE:
            return False
        t = msg.get_type()
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if t == "MISSION_REQUEST_LIST":
            v.send(mavlink.MAVLink_mission_count_message(src, comp, len(self.items), FENCE))
        elif t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = int(msg.seq)
            if not 0 <= seq < len(self.items):
                self._ack(v, src, comp, mavlink.MAV_MISSION_INVALID_SEQUENCE)
                return True
            it = self.items[seq]
            v.send(
                mavlink.MAVLink_mission_item_int_message(
                    src,
                    comp,
                    seq,
                    mavlink.MAV_FRAME_GLOBAL,
                    it.command,
                    0,
                    0,
                    it.param1,
                    0.0,
                    0.0,
                    0.0,
                    int(round(it.lat_deg * 1e7)),
                    int(round(it.lon_deg * 1e7)),
                    0.0,
                    FENCE,
                )
            )
        elif t == "MISSION_COUNT":
            n = int(msg.count)
            if n > MAX_ITEMS:
                self._ack(v, src, comp, mavlink.MAV_MISSION_NO_SPACE)
                return True
            if n == 0:
                self.store(v, [])
                self._ack(v, src, comp, mavlink.MAV_MISSION_ACCEPTED)
                return True
            self._rx = [None] * n
            self._rx_from = (src, comp)
            self._rx_last_s = v.t_s
            self._request(v, 0)
        elif t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._item(v, msg, src, comp)
        elif t == "MISSION_CLEAR_ALL":
            self.store(v, [])
            self._rx = None
            self._ack(v, src, comp, mavlink.MAV_MISSION_ACCEPTED)
        return True  # MISSION_ACK from a client ends a download: nothing to do

    def _item(self, v: SimVehicle, msg: mavlink.MAVLink_message, src: int, comp: int) -> None:
        rx = self._rx
        if rx is None:
            self._ack(v, src, comp, mavlink.MAV_MISSION_ERROR)
            return
        seq = int(msg.seq)
        expected = next((i for i, x in enumerate(rx) if x is None), len(rx))
        if seq < expected:
            return  # a repeat of one we have: ArduPilot ignores it
        if seq != expected:
            self._ack(v, src, comp, mavlink.MAV_MISSION_INVALID_SEQUENCE)
            return
        if int(msg.frame) not in _GLOBAL_FRAMES:
            self._abort(v, src, comp, mavlink.MAV_MISSION_UNSUPPORTED_FRAME)
            return
        p1 = float(msg.param1)
        cmd = int(msg.command)
        if not math.isfinite(p1):
            self._abort(v, src, comp, mavlink.MAV_MISSION_INVALID_PARAM1)
            return
        if cmd not in _COMMANDS:
            self._abort(v, src, comp, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        if cmd in (POLYGON_VERTEX_INCLUSION, POLYGON_VERTEX_EXCLUSION) and not 0 <= p1 <= 255:
            self._abort(v, src, comp, mavlink.MAV_MISSION_INVALID_PARAM1)
            return
        scale = 1e-7 if msg.get_type() == "MISSION_ITEM_INT" else 1.0
        rx[seq] = FenceItem(cmd, msg.x * scale, msg.y * scale, p1)
        self._rx_last_s = v.t_s
        if seq + 1 < len(rx):
            self._request(v, seq + 1)
            return
        items = [x for x in rx if x is not None]
        self._rx = None
        why = validate(items)
        if why:
            v.statustext(mavlink.MAV_SEVERITY_WARNING, f"Fence: {why}"[:50])
            self._ack(v, src, comp, mavlink.MAV_MISSION_ERROR)
            return
        self.store(v, items)
        self._ack(v, src, comp, mavlink.MAV_MISSION_ACCEPTED)

    def step(self, v: SimVehicle) -> None:
        """Abandon an upload that stalled (GCS_MAVLINK's mission protocol timeout)."""
        if self._rx is not None and v.t_s - self._rx_last_s > UPLOAD_TIMEOUT_S:
            self._rx = None
            v.statustext(mavlink.MAV_SEVERITY_WARNING, "Fence upload timeout")

    def _request(self, v: SimVehicle, seq: int) -> None:
        src, comp = self._rx_from
        v.send(mavlink.MAVLink_mission_request_int_message(src, comp, seq, FENCE))

    def _abort(self, v: SimVehicle, src: int, comp: int, result: int) -> None:
        self._rx = None
        self._ack(v, src, comp, result)

    @staticmethod
    def _ack(v: SimVehicle, src: int, comp: int, result: int) -> None:
        v.send(mavlink.MAVLink_mission_ack_message(src, comp, result, FENCE))


def _inside(pts: np.ndarray, n: float, e: float) -> bool:
    """Even-odd point-in-polygon (the same rule as AP_Math's Polygon_outside)."""
    inside = False
    k = len(pts)
    for i in range(k):
        n1, e1 = pts[i]
        n2, e2 = pts[(i + 1) % k]
        if (e1 > e) != (e2 > e):
            nc = n1 + (e - e1) * (n2 - n1) / (e2 - e1)
            if n < nc:
                inside = not inside
    return inside
