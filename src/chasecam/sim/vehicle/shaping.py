"""ArduPilot's jerk-limited kinematic shaping (libraries/AC_Math/control.cpp, Copter 4.5).

AC_PosControl does not fly a setpoint directly: each ``input_*`` call moves a *desired*
trajectory (position, velocity, acceleration) toward the input with these functions, and
the position/velocity loops then track that trajectory with its velocity and
acceleration as feed-forward. The shaping is what sets the step responses: a velocity
step accelerates at the acceleration limit reached at the jerk limit and eases into the
new speed (``shape_vel_accel``, gain jerk/accel on the velocity error through a
square-root controller); a position step brakes at half the acceleration limit
(``shape_pos_vel_accel``: ``KPv = ½ jerk/accel``, ``accel_tc_max = ½ accel``).

Scalar arithmetic only (tuples, no numpy): this runs at 100 Hz in every lockstep
simulation. Names and argument order follow control.cpp; NED here, where ArduPilot's
vertical axis is up (the limits below are passed already flipped by the caller).
"""

from __future__ import annotations

import math

from chasecam.follow_law import sqrt_controller  # ArduPilot's control.cpp, one copy

Vec2 = tuple[float, float]
CORNER_ACCELERATION_RATIO = 1.0 / math.sqrt(2.0)


def sqrt_controller_xy(ex: float, ey: float, p: float, second_ord_lim: float, dt: float) -> Vec2:
    """2-D sqrt_controller: the scalar one on the error's length, along the error."""
    n = math.hypot(ex, ey)
    if n <= 0.0:
        return 0.0, 0.0
    k = sqrt_controller(n, p, second_ord_lim, dt) / n
    return ex * k, ey * k


def inv_sqrt_controller(output: float, p: float, d_max: float) -> float:
    """The error that makes sqrt_controller give ``output`` (its stopping distance)."""
    if d_max > 0.0 and p == 0.0:
        return output * output / (2.0 * d_max)
    if d_max <= 0.0:
        return output / p if p != 0.0 else 0.0
    if abs(output) < d_max / p:
        return output / p
    dist = d_max / (p * p) * 0.5 + output * output / (2.0 * d_max)
    return math.copysign(dist, output)


def _limit_xy(x: float, y: float, lim: float) -> Vec2:
    n = math.hypot(x, y)
    if n > lim > 0.0:
        return x * lim / n, y * lim / n
    return x, y


def shape_accel(accel_in: float, accel: float, jerk_max: float, dt: float) -> float:
    """Move ``accel`` toward ``accel_in`` no faster than ``jerk_max``."""
    d = accel_in - accel
    lim = jerk_max * dt
    return accel + min(max(d, -lim), lim)


def shape_accel_xy(
    ax_in: float, ay_in: float, ax: float, ay: float, jerk_max: float, dt: float
) -> Vec2:
    """2-D shape_accel: the change of acceleration limited in length."""
    dx, dy = _limit_xy(ax_in - ax, ay_in - ay, jerk_max * dt)
    return ax + dx, ay + dy


def shape_vel_accel(
    vel_in: float,
    accel_in: float,
    vel: float,
    accel: float,
    accel_min: float,
    accel_max: float,
    jerk_max: float,
    dt: float,
    limit_total: bool,
) -> float:
    """The next acceleration of a jerk-limited path from (vel, accel) to ``vel_in``."""
    vel_error = vel_in - vel
    kpa = jerk_max / accel_max if vel_error > 0.0 else jerk_max / -accel_min
    a = sqrt_controller(vel_error, kpa, jerk_max, dt)
    a = min(max(a, accel_min), accel_max) + accel_in
    if limit_total:
        a = min(max(a, accel_min), accel_max)
    return shape_accel(a, accel, jerk_max, dt)


def shape_vel_accel_xy(
    vel_in: Vec2,
    accel_in: Vec2,
    vel: Vec2,
    accel: Vec2,
    accel_max: float,
    jerk_max: float,
    dt: float,
    limit_total: bool,
) -> Vec2:
    """2-D shape_vel_accel; keeps 1/√2 of ``accel_max`` for the cross-track correction."""
    kpa = jerk_max / accel_max
    ax, ay = sqrt_controller_xy(vel_in[0] - vel[0], vel_in[1] - vel[1], kpa, jerk_max, dt)
    vn = math.hypot(vel_in[0], vel_in[1])
    if vn <= 0.0:
        ax, ay = _limit_xy(ax, ay, accel_max)
    else:
        ux, uy = vel_in[0] / vn, vel_in[1] / vn
        a_dir = ux * ax + uy * ay
        cx, cy = ax - ux * a_dir, ay - uy * a_dir
        if a_dir * a_dir <= cx * cx + cy * cy:
            ax, ay = _limit_xy(ax, ay, accel_max)
        else:
            cx, cy = _limit_xy(cx, cy, CORNER_ACCELERATION_RATIO * accel_max)
            a_dir_max = math.sqrt(max(accel_max * accel_max - cx * cx - cy * cy, 0.0))
            a_dir = min(max(a_dir, -a_dir_max), a_dir_max)
            ax, ay = cx + ux * a_dir, cy + uy * a_dir
    ax += accel_in[0]
    ay += accel_in[1]
    if limit_total:
        ax, ay = _limit_xy(ax, ay, accel_max)
    return shape_accel_xy(ax, ay, accel[0], accel[1], jerk_max, dt)


def shape_pos_vel_accel(
    pos_in: float,
    vel_in: float,
    accel_in: float,
    pos: float,
    vel: float,
    accel: float,
    vel_min: float,
    vel_max: float,
    accel_min: float,
    accel_max: float,
    jerk_max: float,
    dt: float,
    limit_total: bool,
) -> float:
    """The next acceleration of a jerk-limited path from (pos, vel, accel) to ``pos_in``.

    Brakes at half the acceleration limit opposite the error (``accel_tc_max``), with
    ``KPv = ½ jerk / accel``: the square-root controller manages the approach.
    """
    pos_error = pos_in - pos
    if pos_error > 0.0:
        accel_tc_max = -0.5 * accel_min
        kpv = 0.5 * jerk_max / -accel_min
    else:
        accel_tc_max = 0.5 * accel_max
        kpv = 0.5 * jerk_max / accel_max
    v = sqrt_controller(pos_error, kpv, accel_tc_max, dt)
    if vel_min < 0.0 or vel_max > 0.0:
        v = min(max(v, vel_min), vel_max)
    v += vel_in
    if limit_total:
        v = min(max(v, vel_min), vel_max)
    return shape_vel_accel(v, accel_in, vel, accel, accel_min, accel_max, jerk_max, dt, limit_total)


def shape_pos_vel_accel_xy(
    pos_in: Vec2,
    vel_in: Vec2,
    accel_in: Vec2,
    pos: Vec2,
    vel: Vec2,
    accel: Vec2,
    vel_max: float,
    accel_max: float,
    jerk_max: float,
    dt: float,
    limit_total: bool,
) -> Vec2:
    """2-D shape_pos_vel_accel (braking at half ``accel_max`` so corners do not overshoot)."""
    kpv = 0.5 * jerk_max / accel_max
    vx, vy = sqrt_controller_xy(pos_in[0] - pos[0], pos_in[1] - pos[1], kpv, 0.5 * accel_max, dt)
    if vel_max > 0.0:
        vx, vy = _limit_xy(vx, vy, vel_max)
    vx += vel_in[0]
    vy += vel_in[1]
    if limit_total:
        vx, vy = _limit_xy(vx, vy, vel_max)
    return shape_vel_accel_xy((vx, vy), accel_in, vel, accel, accel_max, jerk_max, dt, limit_total)


def kinematic_limit(
    dx: float, dy: float, dz: float, max_xy: float, max_up: float, max_dn: float
) -> float:
    """Largest speed (or acceleration) along (dx, dy, dz) NED within the axis limits."""
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n <= 0.0 or max_xy <= 0.0 or max_up <= 0.0 or max_dn <= 0.0:
        return 0.0
    xy = math.hypot(dx, dy) / n
    z = dz / n  # down positive
    lim_z = max_dn if z > 0.0 else max_up
    if xy <= 0.0:
        return lim_z
    if z == 0.0:
        return max_xy
    slope = abs(z) / xy
    if slope < lim_z / max_xy:
        return max_xy / xy
    return lim_z / abs(z)
