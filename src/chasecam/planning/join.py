"""No step in the targets sent to the flight controller.

A new target can lie metres from where the last one was going: following after a hold,
a search or a restarted companion's first hold; a new track's first swings; the
subject's velocity estimate stepping when a fleet's triangulation ends (3 m/s, the
vantage 6 m over, when a pair's link was cut); a fleet's peer no longer pushing this
vehicle aside. Sent at once, it is a step the flight controller flies at full
acceleration, and a jump on the wire.

:class:`StepBound` keeps every target within ``(speed + |v|)·dt`` horizontally of the
last one carried on by its own velocity ``v`` (the vantage's, not the share of it fed
forward), so ordinary motion never binds and a step is flown at most ``speed`` beyond
the target's own motion. Holds (stop where the vehicle is) pass unbounded.
:class:`Join` keeps a fleet's push as an offset and lets it go at a bounded speed.

Two other ways were tried and measured on ``run`` seed 1 (a runner met at take-off):
an offset kept from every step of more than 3 m and closed at 10 m/s held the vehicle
on a new track's first swing while the true vantage was on the other side (in frame
100 → 25 %); a limit on the sent target's speed (the subject's speed + 3 m/s) fell
behind the runner's vantage and never caught up (standoff RMS 4.0 → 32 m). With the
bound, seed 1's standoff RMS: walk 1.03 m (1.03 before), run 3.94 (4.01), bike 6.22
(6.81), ski 10.30 (10.15), car 6.64 (6.50). A bound target carries no feed-forward: a new
track's first velocity can point anywhere, and with the position error bounded away it
flew the walk's vehicle 8 m the wrong way (10–20 s standoff 3.24 m against 0.84).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Join:
    """An offset from the target, closed at ``speed_m_s``: sent = target + offset.

    The offset rides on the target, so letting it go never lags the target's motion."""

    def __init__(self, speed_m_s: float) -> None:
        if not (math.isfinite(speed_m_s) and speed_m_s > 0):
            raise ValueError(f"join speed must be a positive number of m/s, not {speed_m_s}")
        self.speed_m_s = speed_m_s
        self.offset: FloatArray | None = None
        self._t: float | None = None

    @property
    def active(self) -> bool:
        """Whether a gap is still being closed."""
        return self.offset is not None

    def begin(self, from_ned_m: FloatArray, target_ned_m: FloatArray, now_s: float) -> None:
        """Start from ``from_ned_m`` (where the last target was) toward ``target_ned_m``."""
        off = np.asarray(from_ned_m, float) - np.asarray(target_ned_m, float)
        if not np.all(np.isfinite(off)) or float(np.linalg.norm(off)) < 1e-6:
            self.cancel()
            return
        self.offset = off
        self._t = now_s

    def hold(self, offset: FloatArray, now_s: float) -> None:
        """Keep at least ``offset`` now (it is closed from here on)."""
        self.begin(np.asarray(offset, float), np.zeros(len(offset)), now_s)

    def cancel(self) -> None:
        """Drop the gap: the next target is sent as it is."""
        self.offset = None
        self._t = None

    def current(self, now_s: float) -> FloatArray | None:
        """The offset left at ``now_s`` (None once closed)."""
        if self.offset is None or self._t is None:
            return None
        dt = max(0.0, now_s - self._t)
        n = float(np.linalg.norm(self.offset))
        left = n - self.speed_m_s * dt
        if left <= 0.0:
            self.cancel()
            return None
        self.offset = self.offset * (left / n)
        self._t = now_s
        return self.offset.copy()

    def apply(self, target_ned_m: FloatArray, now_s: float) -> FloatArray:
        """``target_ned_m`` plus the offset left."""
        off = self.current(now_s)
        t = np.asarray(target_ned_m, float)
        return t if off is None else t + off


class StepBound:
    """Each target within ``speed_m_s · dt`` (horizontally) of where the last one was going.

    "Where it was going" is the last target carried on by its own velocity (the
    vantage's, not the share of it fed forward) for the time since. Ordinary motion
    never binds — a target's own velocity carries it, and ``speed_m_s`` (10 m/s) beyond
    that is 1 m in a 10 Hz step — while any step of the target (a hold given up for the
    vantage, a restarted companion's first vantage, a new track's first swings, the
    subject's velocity stepping when a fleet's triangulation ends) is flown at most
    ``speed_m_s`` faster than the target moves. Targets further apart in time than
    ``max_gap_s`` start afresh.
    """

    def __init__(self, speed_m_s: float, max_gap_s: float = 1.0) -> None:
        if not (math.isfinite(speed_m_s) and speed_m_s > 0):
            raise ValueError(f"step bound must be a positive number of m/s, not {speed_m_s}")
        self.speed_m_s = speed_m_s
        self.max_gap_s = max_gap_s
        self.bound = 0  # targets moved to the bound
        self._last: tuple[FloatArray, FloatArray, float] | None = None  # (target, vel, when)

    def apply(
        self,
        target_ned_m: FloatArray,
        own_vel_ned_m_s: FloatArray | None,
        now_s: float,
        free: bool = False,
        start_ned_m: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray | None]:
        """The target to send, and the velocity it was moved at beyond its own (None when
        it was not moved). ``free``: a hold where the vehicle is (stop now, not a step for
        the vehicle), sent as it is and carried on from. ``start_ned_m``: where the
        vehicle is, the start when there is no recent target (a restarted companion whose
        first target is a vantage, following again after a silence)."""
        t = np.array(target_ned_m, dtype=float)
        vel = np.zeros(3) if own_vel_ned_m_s is None else np.asarray(own_vel_ned_m_s, float)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(vel))):
            return t, None
        last, moved = self._last, None
        fresh = last is not None and 0.0 <= now_s - last[2] <= self.max_gap_s
        if not fresh and start_ned_m is not None and np.all(np.isfinite(start_ned_m)):
            last, fresh = (np.asarray(start_ned_m, float), np.zeros(3), now_s - 1e-3), True
        if not free and fresh:
            assert last is not None
            dt = now_s - last[2]
            carried = last[0][:2] + last[1][:2] * dt
            d = t[:2] - carried
            n = math.hypot(d[0], d[1])
            speed = self.speed_m_s + math.hypot(last[1][0], last[1][1])
            r = speed * dt
            if n > r:
                t[:2] = carried + d * (r / n)
                moved = np.zeros(3)
                moved[:2] = d / n * speed
                self.bound += 1
        self._last = (t.copy(), vel.copy(), now_s)
        return t, moved

    def shift(self, delta_ned_m: FloatArray) -> None:
        """The navigation frame jumped by ``delta_ned_m``: the last target moves with it."""
        if self._last is not None:
            p, v, t = self._last
            self._last = (p + np.asarray(delta_ned_m, float), v, t)
