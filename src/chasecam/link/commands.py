"""Commands to the flight controller: CommandRequest → COMMAND_LONG, with COMMAND_ACK
handling, retries, and the deployment's consent checked before anything reaches the wire."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.msgs import CommandRequest, CommandResult
from chasecam.msgs import topics as T

RETRY_S = 1.0
MAX_TRIES = 5
ALL_COMMANDS = frozenset({"set_mode", "arm", "disarm", "takeoff", "land", "rtl"})

SendLong = Callable[[int, list[float]], mavlink.MAVLink_message]


@dataclass
class _Pending:
    kind: str
    msg: mavlink.MAVLink_message
    tries: int
    next_s: float


def _wire(req: CommandRequest) -> tuple[int, list[float]] | None:
    """The MAV_CMD and its seven parameters for ``req`` (None: not a command we know)."""
    kinds: dict[str, tuple[int, list[float]]] = {
        "set_mode": (
            mavlink.MAV_CMD_DO_SET_MODE,
            [mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, req.value, 0, 0, 0, 0, 0],
        ),
        "arm": (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [1, 0, 0, 0, 0, 0, 0]),
        "disarm": (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [0, 0, 0, 0, 0, 0, 0]),
        "takeoff": (mavlink.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, 0, 0, 0, req.value]),
        "land": (mavlink.MAV_CMD_NAV_LAND, [0] * 7),
        "rtl": (mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, [0] * 7),
    }
    return kinds.get(req.kind)


class Commands:
    """Sends commands, retries them and publishes each one's CommandResult.

    Parameters
    ----------
    bus, clock : Bus, Clock
        Results go to ``topics.COMMAND_RESULT``.
    send_long : callable
        Sends a COMMAND_LONG ``(command, params)`` to the vehicle; returns the message.
    allowed : frozenset of str
        The command kinds the deployment consents to.
    """

    def __init__(self, bus: Bus, clock: Clock, send_long: SendLong, allowed: frozenset[str]):
        self.bus = bus
        self.clock = clock
        self.send_long = send_long
        self.allowed = allowed
        self._pending: dict[int, _Pending] = {}

    def _refuse(self, kind: str, text: str) -> None:
        self.bus.publish(
            T.COMMAND_RESULT, CommandResult(self.clock.now_s(), kind, False, None, text)
        )

    def request(self, req: CommandRequest) -> None:
        """Send a command for ``req`` and publish its CommandResult when acknowledged."""
        wire = _wire(req)
        if wire is None or not math.isfinite(req.value):
            self._refuse(req.kind, f"invalid command request {req}")
            return
        if req.kind == "takeoff" and not 0.5 <= req.value <= 500.0:
            self._refuse(req.kind, "takeoff altitude out of range")
            return
        if req.kind not in self.allowed:
            self._refuse(req.kind, f"{req.kind} not allowed by the deployment config (consent)")
            return
        cmd, params = wire
        msg = self.send_long(cmd, params)
        self._pending[cmd] = _Pending(req.kind, msg, 1, self.clock.now_s() + RETRY_S)

    def on_ack(self, command: int, result: int) -> None:
        """A COMMAND_ACK from the vehicle."""
        p = self._pending.pop(command, None)
        if p is not None and result != mavlink.MAV_RESULT_IN_PROGRESS:
            self._result(p, result)
        elif p is not None:
            self._pending[command] = p

    def retry(self, now_s: float, resend: Callable[[mavlink.MAVLink_message], None]) -> None:
        """Resend what is unanswered; give up after ``MAX_TRIES``."""
        for cmd, p in list(self._pending.items()):
            if now_s >= p.next_s:
                if p.tries >= MAX_TRIES:
                    del self._pending[cmd]
                    self._result(p, None)
                    continue
                p.tries += 1
                p.next_s = now_s + RETRY_S
                resend(p.msg)

    def _result(self, p: _Pending, result: int | None) -> None:
        ok = result == mavlink.MAV_RESULT_ACCEPTED
        text = (
            "no COMMAND_ACK after retries"
            if result is None
            else (
                mavlink.enums["MAV_RESULT"][result].name
                if result in mavlink.enums["MAV_RESULT"]
                else str(result)
            )
        )
        self.bus.publish(
            T.COMMAND_RESULT, CommandResult(self.clock.now_s(), p.kind, ok, result, text)
        )
