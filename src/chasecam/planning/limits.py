"""Speed and acceleration limits on the setpoint stream (DESIGN §6).

The setpoints themselves — not only the vehicle — move at most ``speed`` and change
their velocity by at most ``accel``: a target that jumps (a new track far away, a state
change, a detour corner) is walked there, decelerating on the way (the square-root
profile of ArduPilot's position controller, v = √(2·a·d)), so it never asks the flight
controller for more than the configured limits. A target moving within the limits passes
through unchanged. Horizontal and vertical limits are separate; vertical up and down
speeds differ (ArduPilot's WPNAV_SPEED_UP / _DN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
RESET_S = 1.0  # a gap this long between setpoints starts the limiter again from the vehicle


@dataclass(frozen=True)
class Limits:
    """Setpoint limits: speeds m/s, accelerations m/s²; 0 (or less) means no limit."""

    speed_h_m_s: float
    speed_up_m_s: float
    speed_down_m_s: float
    accel_h_m_s2: float
    accel_v_m_s2: float

    def __post_init__(self) -> None:
        for name in (
            "speed_h_m_s",
            "speed_up_m_s",
            "speed_down_m_s",
            "accel_h_m_s2",
            "accel_v_m_s2",
        ):
            if not getattr(self, name) > 0:
                object.__setattr__(self, name, math.inf)

    @property
    def unlimited(self) -> bool:
        """Whether no limit is set (the limiter passes everything through)."""
        return all(
            math.isinf(x)
            for x in (
                self.speed_h_m_s,
                self.speed_up_m_s,
                self.speed_down_m_s,
                self.accel_h_m_s2,
                self.accel_v_m_s2,
            )
        )


def _clip_norm(v: Array, limit: float) -> Array:
    n = float(np.hypot(v[0], v[1])) if v.shape == (2,) else float(np.linalg.norm(v))
    return v * (limit / n) if n > limit else v


class SetpointLimiter:
    """Rate-limits a stream of position targets (NED m) in speed and acceleration."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.pos: Array | None = None
        self.vel = np.zeros(3)
        self.t_s = -math.inf
        self.limited = 0  # setpoints that had to be limited

    def reset(self) -> None:
        """Start again from the vehicle at the next setpoint."""
        self.pos = None

    def _ok(self, v: Array, dv: Array, dt: float) -> bool:
        lim = self.limits
        return bool(
            math.hypot(v[0], v[1]) <= lim.speed_h_m_s + 1e-6
            and -lim.speed_up_m_s - 1e-6 <= v[2] <= lim.speed_down_m_s + 1e-6
            and math.hypot(dv[0], dv[1]) <= lim.accel_h_m_s2 * dt + 1e-6
            and abs(dv[2]) <= lim.accel_v_m_s2 * dt + 1e-6
        )

    def step(
        self,
        target_ned_m: Array,
        now_s: float,
        vehicle_ned_m: Array,
        vehicle_vel_ned_m_s: Array | None = None,
        target_vel_ned_m_s: Array | None = None,
    ) -> tuple[Array, bool]:
        """The limited target at ``now_s``, and whether it had to be limited."""
        target = np.asarray(target_ned_m, float)
        lim = self.limits
        if lim.unlimited:
            return target.copy(), False
        if self.pos is None or now_s - self.t_s > RESET_S or now_s <= self.t_s:
            self.pos = np.asarray(vehicle_ned_m, float).copy()
            vv = np.zeros(3) if vehicle_vel_ned_m_s is None else np.asarray(vehicle_vel_ned_m_s)
            self.vel = self._clip_speed(np.where(np.isfinite(vv), vv, 0.0))
            dt = 0.1
        else:
            dt = now_s - self.t_s
        self.t_s = now_s
        direct = (target - self.pos) / dt
        if self._ok(direct, direct - self.vel, dt):
            self.pos, self.vel = target.copy(), direct
            return target.copy(), False
        self.limited += 1
        e = target - self.pos
        ff = np.zeros(3) if target_vel_ned_m_s is None else np.asarray(target_vel_ned_m_s, float)
        want = np.empty(3)
        # horizontal: the target's own velocity plus a square-root approach to it
        eh = e[:2]
        dh = float(np.hypot(*eh))
        approach = min(lim.speed_h_m_s, math.sqrt(2.0 * lim.accel_h_m_s2 * dh), dh / dt)
        want[:2] = ff[:2] + (eh / dh * approach if dh > 1e-9 else 0.0)
        dz = float(e[2])
        vz = math.copysign(min(math.sqrt(2.0 * lim.accel_v_m_s2 * abs(dz)), abs(dz) / dt), dz)
        want[2] = ff[2] + vz
        want = self._clip_speed(want)
        dv = want - self.vel
        dv[:2] = _clip_norm(dv[:2], lim.accel_h_m_s2 * dt)
        dv[2] = float(np.clip(dv[2], -lim.accel_v_m_s2 * dt, lim.accel_v_m_s2 * dt))
        self.vel = self._clip_speed(self.vel + dv)
        self.pos = self.pos + self.vel * dt
        return self.pos.copy(), True

    def _clip_speed(self, v: Array) -> Array:
        lim = self.limits
        out = np.array(v, float)
        out[:2] = _clip_norm(out[:2], lim.speed_h_m_s)
        out[2] = float(np.clip(out[2], -lim.speed_up_m_s, lim.speed_down_m_s))
        return out

    def clip_velocity(self, v: Array) -> Array:
        """A feed-forward velocity within the speed limits."""
        return self._clip_speed(np.asarray(v, float))

    def override(self, pos_ned_m: Array) -> None:
        """The setpoint actually sent differs from the limiter's (a safety fallback)."""
        if self.pos is not None:
            self.pos = np.asarray(pos_ned_m, float).copy()
