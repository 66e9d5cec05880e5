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
        self.target_roll_rad = 0.0
        self._rate_target_rad_s: float | None = None

    def command_pitchyaw(
        self,
        pitch_deg: float,
        yaw_deg: float,
        pitch_rate_deg_s: float,
        yaw_rate_deg_s: float,
        flags: int = 0,
    ) -> int:
        """DO_GIMBAL_MANAGER_PITCHYAW: angles if finite, else rates; returns a MAV_RESULT.

        Pitch is clamped to MNT1_PITCH_MIN/MAX. Yaw is accepted and ignored (no pan axis:
        ArduPilot turns nothing for a 2-axis mount); ``flags`` (YAW_LOCK 16) likewise.
        """
        del yaw_deg, yaw_rate_deg_s, flags  # no yaw axis on this mount
        if math.isfinite(pitch_deg):
            lo, hi = self.params["MNT1_PITCH_MIN"], self.params["MNT1_PITCH_MAX"]
            self.target_pitch_rad = math.radians(min(max(pitch_deg, lo), hi))
            self._rate_target_rad_s = None
            return mavlink.MAV_RESULT_ACCEPTED
        if math.isfinite(pitch_rate_deg_s) and abs(pitch_rate_deg_s) < 1000:
            self._rate_target_rad_s = math.radians(pitch_rate_deg_s)
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_DENIED

    def command_angles(self, pitch_deg: float, roll_deg: float, yaw_deg: float) -> int:
        """DO_MOUNT_CONTROL in MAVLINK_TARGETING: earth-frame pitch/roll (deg), clamped."""
        del yaw_deg
        if not (math.isfinite(pitch_deg) and math.isfinite(roll_deg)):
            return mavlink.MAV_RESULT_DENIED
        lo, hi = self.params["MNT1_PITCH_MIN"], self.params["MNT1_PITCH_MAX"]
        self.target_pitch_rad = math.radians(min(max(pitch_deg, lo), hi))
        rlo, rhi = self.params["MNT1_ROLL_MIN"], self.params["MNT1_ROLL_MAX"]
        self.target_roll_rad = math.radians(min(max(roll_deg, rlo), rhi))
        self._rate_target_rad_s = None
        return mavlink.MAV_RESULT_ACCEPTED

    def set_pitchyaw_rad(
        self,
        pitch_rad: float,
        yaw_rad: float,
        pitch_rate_rad_s: float,
        yaw_rate_rad_s: float,
        flags: int = 0,
    ) -> None:
        """GIMBAL_MANAGER_SET_PITCHYAW (rad, rad/s; no ACK)."""
        self.command_pitchyaw(
            math.degrees(pitch_rad),
            math.degrees(yaw_rad),
            math.degrees(pitch_rate_rad_s),
            math.degrees(yaw_rate_rad_s),
            flags,
        )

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
        self.roll_rad += (self.target_roll_rad - self.roll_rad) * min(dt_s / TAU_S, 1.0)
