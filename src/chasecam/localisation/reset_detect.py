"""Detect an EKF position reset: a vehicle position step its reported velocity does not
explain (the EKF resetting onto a glitched, or recovered, GPS)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import VehicleState


class ResetDetector:
    """Compares each new position sample with the previous one moved on by the mean velocity.

    Parameters
    ----------
    jump_m : float
        A horizontal step this far beyond the velocity's prediction is a reset, m.
    """

    def __init__(self, jump_m: float) -> None:
        self.jump_m = jump_m
        self._prev: VehicleState | None = None

    def step(self, s: VehicleState) -> NDArray[np.float64] | None:
        """The reset's NED step (m) if ``s`` follows one, else None."""
        prev = self._prev
        if prev is not None and s.pos_stamp_s == prev.pos_stamp_s:
            return None
        self._prev = s
        if prev is None:
            return None
        dt = s.pos_stamp_s - prev.pos_stamp_s
        if not 0.0 < dt <= 0.5:  # after a radio gap the motion is unknown
            return None
        jump = s.pos_ned_m - (prev.pos_ned_m + 0.5 * (prev.vel_ned_m_s + s.vel_ned_m_s) * dt)
        if math.hypot(jump[0], jump[1]) <= self.jump_m:
            return None
        return jump
