"""Parameter writes to the flight controller: PARAM_SET, checked against its echo.

ArduPilot answers a PARAM_SET of a known name by setting it and broadcasting PARAM_VALUE
(GCS_Param.cpp); an unknown name is ignored (no reply). A write therefore counts as done
only when a PARAM_VALUE with the same name and the value asked for comes back (values
travel as float; integer parameters are compared after rounding, as ArduPilot stores
them); it is resent every ``RETRY_S`` and given up after ``MAX_TRIES``. An echo with
another value (the parameter clamped or refused) is a refusal. Consent: the kind
``set_param`` must be allowed, as every other command (the deployment's
``consent.mode_changes``: chasecam writes parameters only to hand the flight to the
flight controller's own FOLLOW).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.msgs import CommandRequest, CommandResult
from chasecam.msgs import topics as T

RETRY_S = 1.0
MAX_TRIES = 5
KIND = "set_param"


@dataclass
class _Write:
    value: float
    tries: int
    next_s: float


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= max(1e-4, 1e-6 * abs(b))


class ParamWriter:
    """PARAM_SET with the echo checked; each write's outcome as a CommandResult.

    Parameters
    ----------
    bus, clock : Bus, Clock
        Results go to ``topics.COMMAND_RESULT`` (kind ``set_param``, text = the name).
    mav : MAVLink
        The companion's sender (system/component ids set).
    target : callable
        Returns the vehicle's (sysid, compid) now.
    allowed : frozenset of str
        The command kinds the deployment consents to.
    """

    def __init__(self, bus: Bus, clock: Clock, mav: mavlink.MAVLink, allowed: frozenset[str]):
        self.bus = bus
        self.clock = clock
        self.mav = mav
        self.allowed = allowed
        self.target_sysid = 1
        self._pending: dict[str, _Write] = {}

    def _result(self, name: str, ok: bool, text: str) -> None:
        self.bus.publish(
            T.COMMAND_RESULT,
            CommandResult(self.clock.now_s(), KIND, ok, None, f"{name}: {text}" if text else name),
        )

    def request(self, req: CommandRequest) -> None:
        """Write ``req.name`` = ``req.value`` (if consented to); its CommandResult follows."""
        name = req.name
        if not name or len(name) > 16 or not name.isascii() or not math.isfinite(req.value):
            self._result(name or "?", False, f"invalid parameter write {req}")
            return
        if KIND not in self.allowed:
            self._result(
                name,
                False,
                "parameter writes not allowed by the deployment config (consent.mode_changes)",
            )
            return
        self._pending[name] = _Write(float(req.value), 1, self.clock.now_s() + RETRY_S)
        self._send(name, float(req.value))

    def _send(self, name: str, value: float) -> None:
        self.mav.param_set_send(
            self.target_sysid, 1, name.encode("ascii"), value, mavlink.MAV_PARAM_TYPE_REAL32
        )

    def on_value(self, msg: mavlink.MAVLink_message) -> None:
        """A PARAM_VALUE from the vehicle: the echo of a pending write, or nothing to us."""
        raw = msg.param_id
        name = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
        name = name.rstrip("\x00")
        w = self._pending.get(name)
        if w is None:
            return
        got = float(msg.param_value)
        want = w.value
        if int(msg.param_type) != mavlink.MAV_PARAM_TYPE_REAL32:
            want = float(round(want))
        del self._pending[name]
        if _same(got, want):
            self._result(name, True, "")
        else:
            self._result(name, False, f"echoed {got:g}, asked {w.value:g}")

    def retry(self, now_s: float) -> None:
        """Resend unanswered writes; give up after ``MAX_TRIES``."""
        for name, w in list(self._pending.items()):
            if now_s < w.next_s:
                continue
            if w.tries >= MAX_TRIES:
                del self._pending[name]
                self._result(name, False, "no PARAM_VALUE after retries (unknown parameter?)")
                continue
            w.tries += 1
            w.next_s = now_s + RETRY_S
            self._send(name, w.value)
