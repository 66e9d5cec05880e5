"""Multirotor flight mechanics under ArduPilot Copter 4.5's position controller.

Model (per step of ``dt_s``), following AC_PosControl:

1. Shaping (``input_pos_xyz`` / ``input_vel_accel_xy`` / ``input_vel_accel_z``): a
   *desired* trajectory (position, velocity, acceleration, in the estimate's frame) is
   advanced by its own acceleration and then moved toward the target by the jerk-limited
   functions of :mod:`.shaping` (control.cpp) at ``WPNAV_ACCEL`` / ``PSC_JERK_XY``
   horizontally and ``WPNAV_ACCEL_Z`` / ``PSC_JERK_Z`` vertically; speeds limited to
   ``WPNAV_SPEED`` and ``WPNAV_SPEED_UP``/``_DN`` (along the line to a position target,
   ``kinematic_limit``).
2. Position → velocity (``update_xy_controller`` / ``update_z_controller``): the desired
   velocity plus a square-root correction of the position error (``PSC_POSXY_P``,
   ``PSC_POSZ_P``) limited by the correction speed and acceleration; an error larger
   than that controller can brake from drags the desired position with the vehicle.
3. Velocity → acceleration: the desired acceleration (feed-forward) plus a PID on the
   velocity error (``PSC_VELXY_P``/``_I``/``_D`` with ``_IMAX`` and 5 Hz filters
   ``_FLTE``/``_FLTD``; ``PSC_VELZ_P`` vertically), limited to the lean angle
   ``ANGLE_MAX``.
4. Acceleration → lean angle → achieved acceleration: first-order lag with the
   attitude controller's input time constant ``ATC_INPUT_TC`` (0.15 s; its input
   shaping is a square-root controller of gain 1/TC, and the rate loop and motors are
   faster), the lag the thesis calls part of the tracking problem (§3.1).
5. Drag: linear in air-relative velocity (``DRAG_PER_S``), with wind from SIM_WIND_*;
   nothing in the controller knows it (the velocity loop's I term carries it, as on
   ArduPilot).
6. Yaw: P on yaw error (``ATC_ANG_YAW_P``), rate limited to ``ATC_SLEW_YAW``.

Take-off (takeoff.cpp ``_AutoTakeoff::run``): the motors spool up for
``MOT_SPOOL_TIME``, then the throttle ramps from zero at 1/``TKOFF_SLEW_TIME`` per
second; the vehicle is "landed" until its climb acceleration reaches half
``WPNAV_ACCEL_Z`` (thrust ∝ throttle, hover at ``MOT_THST_HOVER``) or the throttle
reaches ``TKOFF_THR_MAX``; then the controller starts from the measured state and the
shaping climbs to the take-off altitude.

Roll and pitch are the lean angles that produce the achieved horizontal acceleration.
Nothing here reads a clock or a global RNG.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chasecam.sim.vehicle.shaping import (
    inv_sqrt_controller,
    kinematic_limit,
    shape_pos_vel_accel,
    shape_pos_vel_accel_xy,
    shape_vel_accel,
    shape_vel_accel_xy,
    sqrt_controller,
    sqrt_controller_xy,
)

GRAVITY_M_S2 = 9.80665
DRAG_PER_S = 0.15
_TWO_PI = 2.0 * math.pi


@dataclass
class Target:
    """What the controller is asked to do.

    ``pos_ned_m`` None means no position part (velocity control); ``vel_ned_m_s`` is a
    velocity target or feed-forward; ``yaw_rad`` None keeps the current heading unless
    ``yaw_rate_rad_s`` is given, or ``face_travel`` (WP_YAW_BEHAVIOR) turns the nose into
    the commanded horizontal velocity once it exceeds 1 m/s. Positions are in the frame
    of the autopilot's estimate.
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


@dataclass
class _Takeoff:
    """Progress of a take-off while still landed: time since the command, throttle (0–1)."""

    t_s: float = 0.0
    throttle: float = 0.0


def _alpha(dt_s: float, hz: float) -> float:
    """Smoothing factor of ArduPilot's first-order low-pass at ``hz`` (0 Hz: no filter)."""
    if hz <= 0.0:
        return 1.0
    return dt_s / (dt_s + 1.0 / (_TWO_PI * hz))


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
        # AC_PosControl's desired trajectory (estimate frame, NED): _pos_target,
        # _vel_desired, _accel_desired
        self._pos_des = [0.0, 0.0, 0.0]
        self._vel_des = [0.0, 0.0, 0.0]
        self._acc_des = [0.0, 0.0, 0.0]
        # AC_PID_2D state of the horizontal velocity loop: filtered error, derivative, I
        self._vel_err = [0.0, 0.0]
        self._vel_der = [0.0, 0.0]
        self._vel_i = [0.0, 0.0]
        self._takeoff: _Takeoff | None = None
        self.on_ground = True
        self.yaw_rate_max_rad_s: float | None = None  # CONDITION_YAW's rate, if given
        # ground height above home (up, m) at (n, e); None: flat at home's height
        self.ground_fn: Callable[[float, float], float] | None = None

    @property
    def vel_desired_ned_m_s(self) -> tuple[float, float, float]:
        """The shaped (desired) velocity the controller is tracking (m/s, NED)."""
        return (self._vel_des[0], self._vel_des[1], self._vel_des[2])

    @property
    def taking_off(self) -> bool:
        """Whether a take-off has been commanded and the vehicle is still landed."""
        return self._takeoff is not None

    def begin_takeoff(self) -> None:
        """NAV_TAKEOFF accepted: spool up and ramp the throttle until airborne."""
        self._takeoff = _Takeoff()

    def abort_takeoff(self) -> None:
        """Disarmed or another mode before lift-off: the take-off is forgotten."""
        self._takeoff = None

    def handle_ekf_reset(self, shift_ned_m: NDArray[np.float64]) -> None:
        """The estimate jumped by ``shift_ned_m``: move the desired trajectory with it.

        AC_PosControl handle_ekf_xy_reset / handle_ekf_z_reset: the position error is kept,
        so the jump does not become a real movement (a target given in the estimate's
        frame still is flown to, along the shaped path).
        """
        for k in range(3):
            self._pos_des[k] += float(shift_ned_m[k])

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

    def _relax(self, pos: list[float], vel: list[float], acc_z: float = 0.0) -> None:
        """init_xy/z_controller: the desired trajectory starts from the measured state."""
        self._pos_des = list(pos)
        self._vel_des = list(vel)
        self._acc_des = [0.0, 0.0, acc_z]
        self._vel_err = [0.0, 0.0]
        self._vel_der = [0.0, 0.0]
        self._vel_i = [0.0, 0.0]

    def _shape(self, target: Target, dt_s: float) -> None:
        """Advance the desired trajectory and shape it toward ``target`` (AC_PosControl input_*)."""
        p = self.params
        speed_xy, speed_up, speed_dn, accel_xy, accel_z = self.limits()
        jerk_xy = p["PSC_JERK_XY"]
        jerk_z = p["PSC_JERK_Z"]
        pd, vd, ad = self._pos_des, self._vel_des, self._acc_des
        h = 0.5 * dt_s * dt_s
        # update_pos_vel_accel: the desired state moves on by its own acceleration
        for k in range(3):
            pd[k] += vd[k] * dt_s + ad[k] * h
            vd[k] += ad[k] * dt_s
        vel_in = target.vel_ned_m_s
        vx = vy = vz = 0.0
        if vel_in is not None:
            vx, vy, vz = float(vel_in[0]), float(vel_in[1]), float(vel_in[2])
        if target.pos_ned_m is not None:
            # input_pos_xyz / input_pos_vel_accel_xy
            tp = target.pos_ned_m
            px, py, pz = float(tp[0]), float(tp[1]), float(tp[2])
            if vel_in is None:
                # speed limits that keep the path a straight line to the destination
                dx, dy, dz = px - pd[0], py - pd[1], pz - pd[2]
                v_max = kinematic_limit(dx, dy, dz, speed_xy, speed_up, speed_dn)
                n = math.sqrt(dx * dx + dy * dy + dz * dz)
                vmax_xy = v_max * math.hypot(dx, dy) / n if n > 0.0 else speed_xy
                vmax_z = v_max * abs(dz) / n if n > 0.0 else 0.0
                vz_min, vz_max = -vmax_z, vmax_z
            else:
                vmax_xy, vz_min, vz_max = speed_xy, -speed_up, speed_dn
            ax, ay = shape_pos_vel_accel_xy(
                (px, py), (vx, vy), (0.0, 0.0), (pd[0], pd[1]), (vd[0], vd[1]),
                (ad[0], ad[1]), vmax_xy, accel_xy, jerk_xy, dt_s, False,
            )  # fmt: skip
            az = shape_pos_vel_accel(
                pz, vz, 0.0, pd[2], vd[2], ad[2], vz_min, vz_max, -accel_z, accel_z,
                jerk_z, dt_s, False,
            )  # fmt: skip
        else:
            # input_vel_accel_xy / input_vel_accel_z
            n = math.hypot(vx, vy)
            if n > speed_xy:
                vx, vy = vx * speed_xy / n, vy * speed_xy / n
            vz = min(max(vz, -speed_up), speed_dn)
            ax, ay = shape_vel_accel_xy(
                (vx, vy), (0.0, 0.0), (vd[0], vd[1]), (ad[0], ad[1]), accel_xy, jerk_xy,
                dt_s, False,
            )  # fmt: skip
            az = shape_vel_accel(vz, 0.0, vd[2], ad[2], -accel_z, accel_z, jerk_z, dt_s, False)
        self._acc_des = [ax, ay, az]

    def _control(self, pos: list[float], vel: list[float], dt_s: float) -> list[float]:
        """update_xy/z_controller: the acceleration command (NED m/s²) for the measured state."""
        p = self.params
        speed_xy, speed_up, speed_dn, accel_xy, accel_z = self.limits()
        pd, vd, ad = self._pos_des, self._vel_des, self._acc_des
        # position → velocity: AC_P_2D sqrt controller; the error is limited to what it can
        # brake from at the correction limits, dragging the desired position along
        kp = p["PSC_POSXY_P"]
        ex, ey = pd[0] - pos[0], pd[1] - pos[1]
        e_max = inv_sqrt_controller(speed_xy, kp, accel_xy)
        n = math.hypot(ex, ey)
        if n > e_max > 0.0:
            ex, ey = ex * e_max / n, ey * e_max / n
            pd[0], pd[1] = pos[0] + ex, pos[1] + ey
        cx, cy = sqrt_controller_xy(ex, ey, kp, accel_xy, dt_s)
        kpz = p["PSC_POSZ_P"]
        ez = pd[2] - pos[2]
        ez_lim = inv_sqrt_controller(speed_dn if ez > 0.0 else speed_up, kpz, accel_z)
        if abs(ez) > ez_lim > 0.0:
            ez = math.copysign(ez_lim, ez)
            pd[2] = pos[2] + ez
        cz = sqrt_controller(ez, kpz, accel_z, dt_s)
        # velocity → acceleration: AC_PID_2D (filtered error and derivative) + feed-forward
        a_e = _alpha(dt_s, p["PSC_VELXY_FLTE"])
        a_d = _alpha(dt_s, p["PSC_VELXY_FLTD"])
        kvp, kvi, kvd = p["PSC_VELXY_P"], p["PSC_VELXY_I"], p["PSC_VELXY_D"]
        imax = p["PSC_VELXY_IMAX"] / 100.0
        err, der, vi = self._vel_err, self._vel_der, self._vel_i
        e_new = [
            err[0] + a_e * (vd[0] + cx - vel[0] - err[0]),
            err[1] + a_e * (vd[1] + cy - vel[1] - err[1]),
        ]
        der = [
            der[0] + a_d * ((e_new[0] - err[0]) / dt_s - der[0]),
            der[1] + a_d * ((e_new[1] - err[1]) / dt_s - der[1]),
        ]
        vi = [vi[0] + kvi * e_new[0] * dt_s, vi[1] + kvi * e_new[1] * dt_s]
        n = math.hypot(vi[0], vi[1])
        if n > imax > 0.0:
            vi = [vi[0] * imax / n, vi[1] * imax / n]
        self._vel_err, self._vel_der, self._vel_i = e_new, der, vi
        ax = ad[0] + kvp * e_new[0] + vi[0] + kvd * der[0]
        ay = ad[1] + kvp * e_new[1] + vi[1] + kvd * der[1]
        az = ad[2] + p["PSC_VELZ_P"] * (vd[2] + cz - vel[2])
        a_max = GRAVITY_M_S2 * math.tan(math.radians(p["ANGLE_MAX"] / 100.0))
        n = math.hypot(ax, ay)
        if n > a_max:
            ax *= a_max / n
            ay *= a_max / n
        az = min(max(az, -2.0 * accel_z - 2.0), 2.0 * accel_z + 2.0)
        return [ax, ay, az]

    def _takeoff_step(self, tk: _Takeoff, dt_s: float) -> float | None:
        """Spool and throttle ramp while landed; the climb acceleration (m/s²) at lift-off."""
        p = self.params
        tk.t_s += dt_s
        if tk.t_s <= p["MOT_SPOOL_TIME"]:
            return None
        tk.throttle = min(tk.throttle + dt_s / max(p["TKOFF_SLEW_TIME"], dt_s), 1.0)
        hover = min(max(p["MOT_THST_HOVER"], 0.125), 0.6875)
        a_up = GRAVITY_M_S2 * (tk.throttle / hover - 1.0)
        accel_z = p["WPNAV_ACCEL_Z"] / 100.0
        if a_up >= 0.5 * accel_z or tk.throttle >= min(p["TKOFF_THR_MAX"], 0.9):
            return max(a_up, 0.0)
        return None

    def step(
        self,
        target: Target,
        dt_s: float,
        wind_ned_m_s: NDArray[np.float64],
        est_err_ned_m: NDArray[np.float64] | None = None,
        est_vel_ned_m_s: NDArray[np.float64] | None = None,
    ) -> None:
        """Advance the airframe by ``dt_s`` seconds toward ``target``.

        ``est_err_ned_m`` is the autopilot's estimate minus the true position and
        ``est_vel_ned_m_s`` its velocity estimate: the controller flies the estimate
        (targets are in its frame), as ArduPilot's flies the EKF's. Scalar arithmetic
        throughout (no small-array numpy calls): this runs at 100 Hz in every lockstep
        simulation.
        """
        s = self.state
        p = self.params
        vel = [float(s.vel_ned_m_s[0]), float(s.vel_ned_m_s[1]), float(s.vel_ned_m_s[2])]
        pos = [float(s.pos_ned_m[0]), float(s.pos_ned_m[1]), float(s.pos_ned_m[2])]
        meas = list(pos)
        if est_err_ned_m is not None:
            meas = [pos[k] + float(est_err_ned_m[k]) for k in range(3)]
        vel_meas = vel
        if est_vel_ned_m_s is not None:
            vel_meas = [
                float(est_vel_ned_m_s[0]),
                float(est_vel_ned_m_s[1]),
                float(est_vel_ned_m_s[2]),
            ]
        wind = [float(wind_ned_m_s[0]), float(wind_ned_m_s[1]), float(wind_ned_m_s[2])]
        resting = False
        if self.on_ground:
            # landed: the controllers are relaxed onto the measured state at rest
            # (is_disarmed_or_landed), so estimate noise alone never lifts it
            self._relax(meas, [0.0, 0.0, 0.0])
            vel_meas = [0.0, 0.0, 0.0]
            tk = self._takeoff
            if tk is not None:
                a_up = self._takeoff_step(tk, dt_s)
                if a_up is None:
                    resting = True
                else:  # lift-off: the climb starts from the measured acceleration
                    self._takeoff = None
                    self.on_ground = False
                    self._relax(meas, [0.0, 0.0, 0.0], -min(a_up, p["WPNAV_ACCEL_Z"] / 100.0))
                    s.acc_ned_m_s2 = np.array([0.0, 0.0, -a_up])
        acc = [float(s.acc_ned_m_s2[0]), float(s.acc_ned_m_s2[1]), float(s.acc_ned_m_s2[2])]
        drag = [DRAG_PER_S * (vel[k] - wind[k]) for k in range(3)]
        a = [0.0, 0.0, 0.0]
        if not resting:
            self._shape(target, dt_s)
            cmd = self._control(meas, vel_meas, dt_s)
            # attitude/thrust lag (exact discretisation of a first-order lag)
            alpha = 1.0 - math.exp(-dt_s / max(p["ATC_INPUT_TC"], 0.01))
            acc = [acc[k] + alpha * (cmd[k] - acc[k]) for k in range(3)]
            a = [acc[k] - drag[k] for k in range(3)]
            # resting on the ground unless something lifts it: no sinking, no sliding
            resting = self.on_ground and a[2] >= 0.0
        if resting:
            s.vel_ned_m_s = np.zeros(3)
            s.acc_ned_m_s2 = np.zeros(3)
        else:
            h = 0.5 * dt_s * dt_s
            pn = [pos[k] + vel[k] * dt_s + a[k] * h for k in range(3)]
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
        self._yaw(target, dt_s)

    def _yaw(self, target: Target, dt_s: float) -> None:
        """Yaw toward the target's heading; roll and pitch from the achieved acceleration."""
        s = self.state
        p = self.params
        vd = self._vel_des
        slew = math.radians(p["ATC_SLEW_YAW"] / 100.0)
        if self.yaw_rate_max_rad_s is not None:
            slew = min(slew, self.yaw_rate_max_rad_s)
        if target.yaw_rad is not None:
            err = (target.yaw_rad - s.yaw_rad + math.pi) % (2 * math.pi) - math.pi
            rate = p["ATC_ANG_YAW_P"] * err
        elif target.yaw_rate_rad_s is not None:
            rate = target.yaw_rate_rad_s
        elif target.face_travel and math.hypot(vd[0], vd[1]) > 1.0:
            err = (math.atan2(vd[1], vd[0]) - s.yaw_rad + math.pi) % (2 * math.pi) - math.pi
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
