"""Multirotor flight mechanics with an ArduPilot-like cascaded controller.

Model (per step of ``dt_s``):

1. Position → velocity: ArduPilot's square-root controller (AC_PosControl
   ``sqrt_controller``): linear with gain ``PSC_POSXY_P`` near the target and
   ``v = sqrt(2·a·d)`` far from it, planned at ``BRAKE_MARGIN`` (0.6) × ``WPNAV_ACCEL``
   so that the attitude lag does not make it overshoot (10 m step: 0.5 m); limited to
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
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

GRAVITY_M_S2 = 9.80665
ATTITUDE_TAU_S = 0.25
DRAG_PER_S = 0.15
VEL_I_LIMIT_M_S2 = 2.0
# Share of WPNAV_ACCEL the position loop plans to brake with; the rest absorbs the
# attitude lag, so arrivals do not overshoot (AC_PosControl shapes with jerk limits).
BRAKE_MARGIN = 0.6


def sqrt_controller(error: float, p: float, accel_max: float) -> float:
    """ArduPilot's sqrt_controller: the speed that brakes to ``error`` at ``accel_max``."""
    if accel_max <= 0 or p <= 0:
        return error * p
    linear_dist = accel_max / (p * p)
    if abs(error) <= linear_dist:
        return error * p
    return math.copysign(math.sqrt(2.0 * accel_max * (abs(error) - linear_dist / 2.0)), error)


def stopping_distance(speed: float, p: float, accel_max: float) -> float:
    """Distance (m) the sqrt controller needs to stop from ``speed`` (AC_PosControl)."""
    speed = abs(speed)
    if p <= 0 or accel_max <= 0:
        return 0.0
    linear_speed = accel_max / p
    if speed <= linear_speed:
        return speed / p
    return accel_max / (2.0 * p * p) + speed * speed / (2.0 * accel_max)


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
        self._vel_cmd = [0.0, 0.0, 0.0]
        self._vel_i = [0.0, 0.0, 0.0]
        self.on_ground = True
        self.yaw_rate_max_rad_s: float | None = None  # CONDITION_YAW's rate, if given
        # ground height above home (up, m) at (n, e); None: flat at home's height
        self.ground_fn: Callable[[float, float], float] | None = None

    @property
    def vel_cmd_ned_m_s(self) -> tuple[float, float, float]:
        """The shaped velocity command the velocity loop is tracking (m/s, NED)."""
        return (self._vel_cmd[0], self._vel_cmd[1], self._vel_cmd[2])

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

    def _desired_velocity(self, target: Target) -> list[float]:
        s = self.state
        speed_xy, speed_up, speed_dn, accel_xy, accel_z = self.limits()
        if target.vel_ned_m_s is None:
            v = [0.0, 0.0, 0.0]
        else:
            v = [
                float(target.vel_ned_m_s[0]),
                float(target.vel_ned_m_s[1]),
                float(target.vel_ned_m_s[2]),
            ]
        if target.pos_ned_m is not None:
            tp, pp = target.pos_ned_m, s.pos_ned_m
            ex, ey, ez = float(tp[0] - pp[0]), float(tp[1] - pp[1]), float(tp[2] - pp[2])
            d_xy = math.hypot(ex, ey)
            if d_xy > 1e-6:
                brake = BRAKE_MARGIN * accel_xy
                sp = sqrt_controller(d_xy, self.params["PSC_POSXY_P"], brake) / d_xy
                v[0] += ex * sp
                v[1] += ey * sp
            v[2] += sqrt_controller(ez, self.params["PSC_POSZ_P"], accel_z)
        n_xy = math.hypot(v[0], v[1])
        if n_xy > speed_xy:
            v[0] *= speed_xy / n_xy
            v[1] *= speed_xy / n_xy
        v[2] = min(max(v[2], -speed_up), speed_dn)
        return v

    def step(self, target: Target, dt_s: float, wind_ned_m_s: NDArray[np.float64]) -> None:
        """Advance the airframe by ``dt_s`` seconds toward ``target``.

        Scalar arithmetic throughout (no small-array numpy calls): this runs at 100 Hz in
        every lockstep simulation.
        """
        s = self.state
        p = self.params
        _, _, _, accel_xy, accel_z = self.limits()
        vd = self._desired_velocity(target)
        vc = self._vel_cmd
        # 2. slew the velocity command (input shaping at the navigation accelerations)
        dx, dy, dz = vd[0] - vc[0], vd[1] - vc[1], vd[2] - vc[2]
        dxy = math.hypot(dx, dy)
        max_dxy = accel_xy * dt_s
        if dxy > max_dxy:
            dx *= max_dxy / dxy
            dy *= max_dxy / dxy
        dz = min(max(dz, -accel_z * dt_s), accel_z * dt_s)
        vc = [vc[0] + dx, vc[1] + dy, vc[2] + dz]
        self._vel_cmd = vc
        # 3. PI velocity loop with drag feed-forward, limited by the lean angle
        vel = [float(s.vel_ned_m_s[0]), float(s.vel_ned_m_s[1]), float(s.vel_ned_m_s[2])]
        wind = [float(wind_ned_m_s[0]), float(wind_ned_m_s[1]), float(wind_ned_m_s[2])]
        kxy, kz, ki = p["PSC_VELXY_P"], p["PSC_VELZ_P"], p["PSC_VELXY_I"]
        vi = self._vel_i
        ex, ey, ez = vc[0] - vel[0], vc[1] - vel[1], vc[2] - vel[2]
        lim = VEL_I_LIMIT_M_S2
        vi = [
            min(max(vi[0] + ki * ex * dt_s, -lim), lim),
            min(max(vi[1] + ki * ey * dt_s, -lim), lim),
            0.0,
        ]
        self._vel_i = vi
        drag = [DRAG_PER_S * (vel[k] - wind[k]) for k in range(3)]
        ax = kxy * ex + vi[0] + drag[0]
        ay = kxy * ey + vi[1] + drag[1]
        az = kz * ez + drag[2]
        a_max = GRAVITY_M_S2 * math.tan(math.radians(p["ANGLE_MAX"] / 100.0))
        n = math.hypot(ax, ay)
        if n > a_max:
            ax *= a_max / n
            ay *= a_max / n
        az = min(max(az, -2.0 * accel_z - 2.0), 2.0 * accel_z + 2.0)
        # 4. attitude/thrust lag (exact discretisation of a first-order lag)
        alpha = 1.0 - math.exp(-dt_s / ATTITUDE_TAU_S)
        acc = s.acc_ned_m_s2
        acc = [
            acc[0] + alpha * (ax - acc[0]),
            acc[1] + alpha * (ay - acc[1]),
            acc[2] + alpha * (az - acc[2]),
        ]
        # 5. drag on the achieved motion
        a = [acc[k] - drag[k] for k in range(3)]
        if self.on_ground and a[2] >= 0.0:
            # Resting on the ground: no sinking, no sliding.
            s.vel_ned_m_s = np.zeros(3)
            s.acc_ned_m_s2 = np.zeros(3)
            self._vel_i = [0.0, 0.0, 0.0]
            self._vel_cmd = [0.0, 0.0, 0.0]
        else:
            pos = s.pos_ned_m
            h = 0.5 * dt_s * dt_s
            pn = [float(pos[k]) + vel[k] * dt_s + a[k] * h for k in range(3)]
            vn = [vel[k] + a[k] * dt_s for k in range(3)]
            floor = 0.0 if self.ground_fn is None else -self.ground_fn(pn[0], pn[1])
            if pn[2] >= floor:
                pn[2] = floor
                vn = [0.0, 0.0, 0.0]
                self.on_ground = True
            elif pn[2] < floor - 0.05:
                self.on_ground = False
            s.pos_ned_m = np.array(pn)
            s.vel_ned_m_s = np.array(vn)
            s.acc_ned_m_s2 = np.array(acc)
        # 6. yaw
        slew = math.radians(p["ATC_SLEW_YAW"] / 100.0)
        if self.yaw_rate_max_rad_s is not None:
            slew = min(slew, self.yaw_rate_max_rad_s)
        if target.yaw_rad is not None:
            err = (target.yaw_rad - s.yaw_rad + math.pi) % (2 * math.pi) - math.pi
            rate = p["ATC_ANG_YAW_P"] * err
        elif target.yaw_rate_rad_s is not None:
            rate = target.yaw_rate_rad_s
        elif target.face_travel and math.hypot(vc[0], vc[1]) > 1.0:
            err = (math.atan2(vc[1], vc[0]) - s.yaw_rad + math.pi) % (2 * math.pi) - math.pi
            rate = p["ATC_ANG_YAW_P"] * err
        else:
            rate = 0.0
        if self.on_ground:
            rate = 0.0
        s.yaw_rate_rad_s = min(max(rate, -slew), slew)
        s.yaw_rad = (s.yaw_rad + s.yaw_rate_rad_s * dt_s + math.pi) % (2 * math.pi) - math.pi
        # lean angles that produce the achieved horizontal acceleration (body axes)
        an, ae = float(s.acc_ned_m_s2[0]), float(s.acc_ned_m_s2[1])
        cy, sy = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        a_fwd = cy * an + sy * ae
        a_right = -sy * an + cy * ae
        s.pitch_rad = -math.atan2(a_fwd, GRAVITY_M_S2)
        s.roll_rad = math.atan2(a_right * math.cos(s.pitch_rad), GRAVITY_M_S2)
