"""The flight controller's parameters the companion plans with: read, never set.

The chase splits its velocity feed-forward into a position lead
(:mod:`chasecam.planning.horizon`) by the flight controller's own shaping limits,
PSC_JERK_XY (m/s³) and WPNAV_ACCEL (cm/s²). They are asked for by name with
PARAM_REQUEST_READ (index −1) every ``RETRY_S`` until answered; a value that is not
finite or lies outside what ArduPilot accepts is not taken (the config's values stand).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

RETRY_S = 2.0
# name → (scale to SI, lowest, highest accepted SI value)
WANTED: dict[str, tuple[float, float, float]] = {
    "PSC_JERK_XY": (1.0, 0.5, 50.0),  # m/s³
    "WPNAV_ACCEL": (0.01, 0.5, 20.0),  # cm/s² → m/s²
}


class FcParams:
    """The wanted parameters' values (SI), as the flight controller reported them."""

    def __init__(self) -> None:
        self.values: dict[str, float] = {}
        self._next_s = 0.0

    def due(self, now_s: float) -> list[str]:
        """The names to ask for now (none until ``RETRY_S`` after the last ask)."""
        if now_s < self._next_s:
            return []
        missing = [n for n in WANTED if n not in self.values]
        if missing:
            self._next_s = now_s + RETRY_S
        return missing

    def handle(self, msg: mavlink.MAVLink_message) -> None:
        """Take a PARAM_VALUE of a wanted name with a value in its range."""
        raw = msg.param_id
        name = (raw.decode(errors="replace") if isinstance(raw, bytes) else str(raw)).rstrip("\0")
        spec = WANTED.get(name)
        if spec is None:
            return
        scale, lo, hi = spec
        value = float(msg.param_value) * scale
        if math.isfinite(value) and lo <= value <= hi:
            self.values[name] = value

    def shaping(self) -> tuple[float, float] | None:
        """(PSC_JERK_XY m/s³, WPNAV_ACCEL m/s²) once both are known, else None."""
        v = self.values
        if "PSC_JERK_XY" in v and "WPNAV_ACCEL" in v:
            return v["PSC_JERK_XY"], v["WPNAV_ACCEL"]
        return None
