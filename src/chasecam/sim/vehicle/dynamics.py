"""Multirotor flight mechanics with an ArduPilot-like cascaded controller.

Model (per step of ``dt_s``):

1. Position → velocity: ArduPilot's square-root controller (AC_PosControl
   ``sqrt_controller``): linear with gain ``PSC_POSXY_P`` near the target and
   ``v = sqrt(2·a·d)`` far from it, so the vehicle brakes at ``WPNAV_ACCEL``; limited to
   ``WPNAV_SPEED`` horizontally and ``WPNAV_SPEED_UP``/``_DN`` vertically. Plus any
   velocity feed-forward from the target.
2. The desired velocity is slewed at ``WPNAV_ACCEL`` (horizontal) / ``WPNAV_ACCEL_Z``.
3. Velocity → acceleration: PI on velocity error (``PSC_VELXY_P``/``_I``, ``PSC_VELZ_P``)
   plus drag compensation, limited to the lean angle ``ANGLE_MAX``.
4. Acceleration → lean angle → achieved acceleration: first-order lag with
   ``ATTITUDE_TAU_S`` (0.25 s: attitude response and thrust change), the lag the thesis
   calls part of the tracking problem (§3.1).
5. Drag: linear in air-relative velocity (``DRAG_PER_S``), with wind from SIM_WIND_*.
6. Yaw: P on yaw error (``ATC_ANG_YAW_P``), rate limited to ``ATC_SLEW_YAW``.

Roll and pitch are the lean angles that produce the achieved horizontal acceleration.
Nothing here reads a clock or a global RNG.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

GRAVITY_M_S2 = 9.80665
ATTITUDE_TAU_S = 0.25
DRAG_PER_S = 0.15
VEL_I_LIMIT_M_S2 = 2.0


def sqrt_controller(error: float, p: float, accel_max: float) -> float:
    """ArduPilot's sqrt_controller: the speed that brakes to ``error`` at ``accel_max``."""
    if accel_max <= 0 or p <= 0:
        return error * p
    linear_dist = accel_max / (p * p)
    if abs(error) <= linear_dist:
        return error * p
    return math.copysign(math.sqrt(2.0 * accel_max * (abs(error) - linear_dist / 2.0)), error)


@dataclass
class Target:
    """What the controller is asked to do.

    ``pos_ned_m`` None means no position part (velocity control); ``vel_ned_m_s`` is a
    velocity target or feed-forward; ``yaw_rad`` None keeps the current heading unless
    ``yaw_rate_rad_s`` is given, or ``face_travel`` (WP_YAW_BEHAVIOR) turns the nose into
    the commanded horizontal velocity once it exceeds 1 m/s.
    """

    pos_ned_m: NDArray[np.float64] | None = None
    vel_ned_m_s: NDArray[np.float64] | None = None
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None
    face_travel: bool = False


@dataclass
class RigidState:
    """True state of the airframe."""

    pos_ned_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    vel_ned_m_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    acc_ned_m_s2: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0


class Multirotor:
    """Airframe plus position/velocity/attitude controllers.

    Parameters
    ----------
    params : dict
        ArduPilot parameters (units as ArduPilot stores them: cm/s, cdeg…).
    """

    def __init__(self, params: dict[str, float]) -> None:
        self.params = params
        self.state = RigidState()
        self._vel_cmd = np.zeros(3)
        self._vel_i = np.zeros(3)
        self.on_ground = True
        self.yaw_rate_max_rad_s: float | None = None  # CONDITION_YAW's rate, if given

    def limits(self) -> tuple[float, float, float, float, float]:
        """(speed_xy, speed_up, speed_dn, accel_xy, accel_z) in SI units."""
        p = self.params
        return (
            p["WPNAV_SPEED"] / 100.0,
            p["WPNAV_SPEED_UP"] / 100.0,
            p["WPNAV_SPEED_DN"] / 100.0,
            p["WPNAV_ACCEL"] / 100.0,
            p["WPNAV_ACCEL_Z"] / 100.0,
        )

    def _desired_velocity(self, target: Target) -> NDArray[np.float64]:
        s = self.state
        speed_xy, speed_up, speed_dn, accel_xy, accel_z = self.limits()
        v = np.zeros(3) if target.vel_ned_m_s is None else np.array(target.vel_ned_m_s, float)
        if target.pos_ned_m is not None:
            err = np.asarray(target.pos_ned_m) - s.pos_ned_m
            d_xy = math.hypot(err[0], err[1])
            if d_xy > 1e-6:
                sp = sqrt_controller(d_xy, self.params["PSC_POSXY_P"], accel_xy)
                v[:2] += err[:2] / d_xy * sp
            v[2] += sqrt_controller(err[2], self.params["PSC_POSZ_P"], accel_z)
        n_xy = math.hypot(v[0], v[1])
        if n_xy > speed_xy:
            v[:2] *= speed_xy / n_xy
        v[2] = min(max(v[2], -speed_up), speed_dn)
        return v

    def step(self, target: Target, dt_s: float, wind_ned_m_s: NDArray[np.float64]) -> None:
        """Advance the airframe by ``dt_s`` seconds toward ``target``."""
        s = self.state
        _, _, _, accel_xy, accel_z = self.limits()
        v_des = self._desired_velocity(target)
        # 2. slew the velocity command (input shaping at the navigation accelerations)
        dv = v_des - self._vel_cmd
        dxy = math.hypot(dv[0], dv[1])
        max_dxy = accel_xy * dt_s
        if dxy > max_dxy:
            dv[:2] *= max_dxy / dxy
        dv[2] = min(max(dv[2], -accel_z * dt_s), accel_z * dt_s)
        self._vel_cmd = self._vel_cmd + dv
        # 3. PI velocity loop with drag feed-forward, limited by the lean angle
        verr = self._vel_cmd - s.vel_ned_m_s
        kp = np.array([self.params["PSC_VELXY_P"]] * 2 + [self.params["PSC_VELZ_P"]])
        ki = np.array([self.params["PSC_VELXY_I"]] * 2 + [0.0])
        self._vel_i = np.clip(self._vel_i + ki * verr * dt_s, -VEL_I_LIMIT_M_S2, VEL_I_LIMIT_M_S2)
        a_cmd = kp * verr + self._vel_i + DRAG_PER_S * (s.vel_ned_m_s - wind_ned_m_s)
        a_cmd_xy_max = GRAVITY_M_S2 * math.tan(math.radians(self.params["ANGLE_MAX"] / 100.0))
        n = math.hypot(a_cmd[0], a_cmd[1])
        if n > a_cmd_xy_max:
            a_cmd[:2] *= a_cmd_xy_max / n
        a_cmd[2] = min(max(a_cmd[2], -2.0 * accel_z - 2.0), 2.0 * accel_z + 2.0)
        # 4. attitude/thrust lag (exact discretisation of a first-order lag)
        alpha = 1.0 - math.exp(-dt_s / ATTITUDE_TAU_S)
        s.acc_ned_m_s2 = s.acc_ned_m_s2 + alpha * (a_cmd - s.acc_ned_m_s2)
        # 5. drag on the achieved motion
        a = s.acc_ned_m_s2 - DRAG_PER_S * (s.vel_ned_m_s - wind_ned_m_s)
        if self.on_ground and a[2] >= 0.0:
            # Resting on the ground: no sinking, no sliding.
            s.vel_ned_m_s = np.zeros(3)
            s.acc_ned_m_s2 = np.zeros(3)
            self._vel_i = np.zeros(3)
            self._vel_cmd = np.zeros(3)
        else:
            s.pos_ned_m = s.pos_ned_m + s.vel_ned_m_s * dt_s + 0.5 * a * dt_s * dt_s
            s.vel_ned_m_s = s.vel_ned_m_s + a * dt_s
            if s.pos_ned_m[2] >= 0.0:
                s.pos_ned_m[2] = 0.0
                s.vel_ned_m_s = np.zeros(3)
                self.on_ground = True
            elif s.pos_ned_m[2] < -0.05:
                self.on_ground = False
        # 6. yaw
        slew = math.radians(self.params["ATC_SLEW_YAW"] / 100.0)
        if self.yaw_rate_max_rad_s is not None:
            slew = min(slew, self.yaw_rate_max_rad_s)
        if target.yaw_rad is not None:
            err = (target.yaw_rad - s.yaw_rad + math.pi) % (2 * math.pi) - math.pi
            rate = self.params["ATC_ANG_YAW_P"] * err
        elif target.yaw_rate_rad_s is not None:
            rate = target.yaw_rate_rad_s
        elif target.face_travel and math.hypot(self._vel_cmd[0], self._vel_cmd[1]) > 1.0:
            err = (math.atan2(self._vel_cmd[1], self._vel_cmd[0]) - s.yaw_rad + math.pi) % (
                2 * math.pi) - math.pi
            rate = self.params["ATC_ANG_YAW_P"] * err
        else:
            rate = 0.0
        if self.on_ground:
            rate = 0.0
        s.yaw_rate_rad_s = min(max(rate, -slew), slew)
        s.yaw_rad = (s.yaw_rad + s.yaw_rate_rad_s * dt_s + math.pi) % (2 * math.pi) - math.pi
        # lean angles that produce the achieved horizontal acceleration (body axes)
        cy, sy = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        a_fwd = cy * s.acc_ned_m_s2[0] + sy * s.acc_ned_m_s2[1]
        a_right = -sy * s.acc_ned_m_s2[0] + cy * s.acc_ned_m_s2[1]
        s.pitch_rad = -math.atan2(a_fwd, GRAVITY_M_S2)
        s.roll_rad = math.atan2(a_right * math.cos(s.pitch_rad), GRAVITY_M_S2)
