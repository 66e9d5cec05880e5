"""Read the flight controller's fence: FENCE_* parameters and the fence items.

Driven from the link's tick once the autopilot's heartbeat is seen (``start``):

1. PARAM_REQUEST_READ by name for each of :data:`FENCE_PARAMS` until every PARAM_VALUE
   has arrived;
2. MISSION_REQUEST_LIST (mission_type FENCE) → MISSION_COUNT;
3. MISSION_REQUEST_INT for each seq → MISSION_ITEM_INT (the MAV_CMD_NAV_FENCE_* items,
   as ArduPilot's MissionItemProtocol_Fence sends them);
4. MISSION_ACK (ACCEPTED, FENCE) ends the transfer; the result goes out as an
   :class:`~chasecam.msgs.fence.FcFence` on ``link/fence``.

Each request is repeated every ``RETRY_S`` until answered. After ``MAX_TRIES`` unanswered
tries of one request an FcFence carrying the error is published once (the envelope then
refuses to engage, saying why) and the requests go on: on a lossy radio (30 % loss each
way) a round trip fails half the time, and a read that gave up would ground the chase
for good; the complete fence, when it comes, replaces the error. A refusal (MISSION_ACK
with an error) ends the read. Items with a non-finite field, an unknown command or a
sequence number not asked for are ignored.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.msgs import Event
from chasecam.msgs import topics as T
from chasecam.msgs.fence import FENCE_COMMANDS, FcFence, FenceItem

FENCE_PARAMS = (
    "FENCE_ENABLE",
    "FENCE_TYPE",
    "FENCE_ACTION",
    "FENCE_ALT_MAX",
    "FENCE_ALT_MIN",
    "FENCE_RADIUS",
    "FENCE_MARGIN",
)
RETRY_S = 1.0
MAX_TRIES = 5
MAX_ITEMS = 512
FENCE = mavlink.MAV_MISSION_TYPE_FENCE


class FenceReader:
    """The fence download's state machine (see the module docstring).

    Parameters
    ----------
    bus, clock : Bus, Clock
        Where the result and events go; pipeline time.
    send : callable
        Sends one pymavlink message to the flight controller.
    target : callable
        The flight controller's (system, component).
    """

    def __init__(
        self,
        bus: Bus,
        clock: Clock,
        send: Callable[[mavlink.MAVLink_message], None],
        target: Callable[[], tuple[int, int]],
    ) -> None:
        self.bus = bus
        self.clock = clock
        self._send = send
        self._target = target
        self.enabled = False
        self.stage = "idle"  # idle, params, count, items, done, failed
        self.params: dict[str, float] = {}
        self.items: list[FenceItem | None] = []
        self._seq = 0
        self._tries = 0
        self._next_s = 0.0
        self.result: FcFence | None = None

    def start(self) -> None:
        """Begin reading at the next tick (the link calls it once the autopilot is heard)."""
        if self.enabled and self.stage == "idle":
            self.stage = "params"
            self._tries = 0
            self._next_s = -math.inf

    def tick(self, now_s: float) -> None:
        """Send the current request when it is due; give up after ``MAX_TRIES``."""
        if self.stage not in ("params", "count", "items") or now_s < self._next_s:
            return
        if self._tries == MAX_TRIES and self.result is None:
            self._report(
                f"no answer to the {self._what()} after {MAX_TRIES} tries (still asking; "
                "envelope.fc_fence: ignore for a flight controller without fence support)"
            )
        self._tries += 1
        self._next_s = now_s + RETRY_S
        sysid, comp = self._target()
        if self.stage == "params":
            for name in FENCE_PARAMS:
                if name not in self.params:
                    self._send(
                        mavlink.MAVLink_param_request_read_message(sysid, comp, name.encode(), -1)
                    )
        elif self.stage == "count":
            self._send(mavlink.MAVLink_mission_request_list_message(sysid, comp, FENCE))
        else:
            self._send(mavlink.MAVLink_mission_request_int_message(sysid, comp, self._seq, FENCE))

    def _what(self) -> str:
        return {
            "params": "FENCE_* parameter requests",
            "count": "fence MISSION_REQUEST_LIST",
            "items": f"fence item {self._seq} request",
        }.get(self.stage, self.stage)

    def handle(self, msg: mavlink.MAVLink_message) -> bool:
        """Take a message meant for the fence download; True when it was one."""
        t = msg.get_type()
        if t == "PARAM_VALUE":
            name = msg.param_id
            if isinstance(name, bytes):
                name = name.decode(errors="replace")
            name = name.split("\x00", 1)[0]
            if name not in FENCE_PARAMS:
                return False
            if self.stage == "params" and math.isfinite(msg.param_value):
                self.params[name] = float(msg.param_value)
                if all(n in self.params for n in FENCE_PARAMS):
                    self._advance("count")
            return True
        if getattr(msg, "mission_type", None) != FENCE:
            return False
        if t == "MISSION_COUNT" and self.stage == "count":
            n = int(msg.count)
            if n > MAX_ITEMS:
                self._finish(f"the fence has {n} items (at most {MAX_ITEMS} are read)")
                return True
            self.items = [None] * n
            self._seq = 0
            if n == 0:
                self._complete()
            else:
                self._advance("items")
        elif t == "MISSION_ITEM_INT" and self.stage == "items" and int(msg.seq) == self._seq:
            cmd = int(msg.command)
            lat, lon, p1 = msg.x * 1e-7, msg.y * 1e-7, float(msg.param1)
            if cmd not in FENCE_COMMANDS or not math.isfinite(p1):
                return True  # not a fence item: ask again
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                return True
            self.items[self._seq] = FenceItem(cmd, lat, lon, p1)
            self._seq += 1
            if self._seq >= len(self.items):
                self._complete()
            else:
                self._advance("items")
        elif t == "MISSION_ACK" and self.stage in ("count", "items"):
            if int(msg.type) != mavlink.MAV_MISSION_ACCEPTED:
                self._finish(f"the flight controller refused the fence download ({int(msg.type)})")
        return True

    def _advance(self, stage: str) -> None:
        self.stage = stage
        self._tries = 0
        self._next_s = -math.inf
        self.tick(self.clock.now_s())  # ask for the next part at once

    def _complete(self) -> None:
        sysid, comp = self._target()
        self._send(
            mavlink.MAVLink_mission_ack_message(sysid, comp, mavlink.MAV_MISSION_ACCEPTED, FENCE)
        )
        self._finish("")

    def _finish(self, error: str) -> None:
        self.stage = "failed" if error else "done"
        self._report(error)

    def _report(self, error: str) -> None:
        now = self.clock.now_s()
        items = tuple(i for i in self.items if i is not None) if not error else ()
        self.result = FcFence(now, dict(self.params), items, error)
        if error:
            text, sev = f"flight controller's fence not read: {error}", "warning"
        else:
            on = "enabled" if self.result.enabled else "disabled"
            text = (
                f"flight controller's fence read: {len(items)} items, FENCE_ENABLE {on}, "
                f"FENCE_TYPE {self.result.type_bits}"
            )
            sev = "info"
        self.bus.publish(T.EVENT, Event(now, "fence", text, sev))
        self.bus.publish(T.FC_FENCE, self.result)
