"""Gimbal pointing: the pitch command slewed at a rate limit.

A fast slew (the jump from the search pitch to the subject's, at the gimbal's 120°/s)
makes every frame taken during it localise with a stale gimbal angle: the gimbal's
attitude reports arrive at 25 Hz, and near the horizon a few degrees of pitch move the
ground point by tens of metres. Slewing the command at ``gimbal_rate_max_deg_s`` keeps
the angle the localiser interpolates within a degree or two of the true one.
"""

from __future__ import annotations

import math


class PitchSlew:
    """Rate-limits successive pitch commands (rad) to ``rate_max_deg_s``."""

    def __init__(self, rate_max_deg_s: float) -> None:
        self.rate_rad_s = math.radians(rate_max_deg_s)
        self.last: tuple[float, float] | None = None  # (time s, commanded pitch rad)

    def step(self, pitch_rad: float, now_s: float) -> float:
        """The pitch to command at ``now_s`` on the way to ``pitch_rad``."""
        if self.last is not None and math.isfinite(pitch_rad):
            t0, p0 = self.last
            step = self.rate_rad_s * max(0.0, now_s - t0)
            pitch_rad = p0 + min(max(pitch_rad - p0, -step), step)
        self.last = (now_s, pitch_rad)
        return pitch_rad
