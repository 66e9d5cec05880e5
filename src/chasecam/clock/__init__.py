"""Clocks: the only source of time for stage cores.

``SimClock`` is advanced explicitly by the lockstep simulator (tests, replays, benchmarks);
``RealClock`` reads the monotonic wall clock for live flight.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Anything that can say what time it is on the pipeline's time base, in seconds."""

    def now_s(self) -> float:
        """Current time, s."""
        ...


class SimClock:
    """A clock that only moves when told to (lockstep simulation)."""

    def __init__(self, start_s: float = 0.0) -> None:
        self._t = float(start_s)

    def now_s(self) -> float:
        """Current simulated time, s."""
        return self._t

    def advance(self, dt_s: float) -> float:
        """Move time forward by ``dt_s`` (≥ 0) and return the new time."""
        if not dt_s >= 0.0:
            raise ValueError(f"SimClock.advance: dt_s must be >= 0, got {dt_s}")
        self._t += dt_s
        return self._t

    def set(self, t_s: float) -> None:
        """Jump to ``t_s``; time never goes backwards."""
        if t_s < self._t:
            raise ValueError(f"SimClock.set: {t_s} is before now ({self._t})")
        self._t = float(t_s)


class RealClock:
    """Monotonic wall-clock time (``time.monotonic()``, whose epoch is arbitrary).

    Not zeroed, so capture stamps taken on the same clock by other threads (the camera
    grabber, a stamped MJPEG stream converted to it) need no conversion.
    """

    def now_s(self) -> float:
        """Monotonic seconds."""
        return time.monotonic()
