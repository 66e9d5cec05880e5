"""A 2-axis (roll, pitch) stabilised gimbal with angle limits, rate limit and lag.

Roll and pitch are held in the earth frame; yaw is the vehicle's (no pan axis), so a
commanded yaw is ignored, as ArduPilot does for a mount without a yaw axis. The pitch
follows its target through a rate limit (``RATE_MAX_DEG_S``) and a first-order lag
(``TAU_S``): a servo gimbal's lag is part of what the tracker must cope with.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

TAU_S = 0.08
RATE_MAX_DEG_S = 120.0


class Gimbal:
    """Gimbal state and its response to Gimbal Protocol v2 / DO_MOUNT_CONTROL targets."""

    def __init__(self, params: dict[str, float]) -> None:
        self.params = params
        self.pitch_rad = 0.0
        self.roll_rad = 0.0
        self.yaw_rad = 0.0
        self.target_pitch_rad = 0.0
        self._rate_target_rad_s: float | None = None

    def command_pitchyaw(
        self, pitch_deg: float, yaw_deg: float, pitch_rate_deg_s: float, yaw_rate_deg_s: float
    ) -> int:
        """DO_GIMBAL_MANAGER_PITCHYAW: angles if finite, else rates; returns a MAV_RESULT."""
        del yaw_deg, yaw_rate_deg_s  # no yaw axis on this mount
        if math.isfinite(pitch_deg):
            lo, hi = self.params["MNT1_PITCH_MIN"], self.params["MNT1_PITCH_MAX"]
            self.target_pitch_rad = math.radians(min(max(pitch_deg, lo), hi))
            self._rate_target_rad_s = None
            return mavlink.MAV_RESULT_ACCEPTED
        if math.isfinite(pitch_rate_deg_s):
            self._rate_target_rad_s = math.radians(pitch_rate_deg_s)
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_DENIED

    def step(self, dt_s: float) -> None:
        """Move toward the target within the rate limit, through the lag."""
        lo = math.radians(self.params["MNT1_PITCH_MIN"])
        hi = math.radians(self.params["MNT1_PITCH_MAX"])
        if self._rate_target_rad_s is not None:
            self.target_pitch_rad = min(
                max(self.target_pitch_rad + self._rate_target_rad_s * dt_s, lo), hi
            )
        err = self.target_pitch_rad - self.pitch_rad
        rate = err / TAU_S
        rmax = math.radians(RATE_MAX_DEG_S)
        rate = min(max(rate, -rmax), rmax)
        step = rate * dt_s
        if abs(step) > abs(err):
            step = err
        self.pitch_rad = min(max(self.pitch_rad + step, lo), hi)
