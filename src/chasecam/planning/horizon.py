"""Short-horizon guided targets: how far a dead companion's last target carries the vehicle.

ArduPilot flies a guided position + velocity target by moving the position on with the
velocity (``posvelaccel_control_run``) until ``GUID_TIMEOUT`` (3 s) after the last
message. A companion that dies mid-chase therefore leaves the vehicle running on at the
subject's speed for 3 s: 4.5 m at a walk, 15 m at a run. Sending only a share ``α`` of
the velocity as feed-forward, and the rest as a position lead, keeps the chase the same
while the companion lives and cuts that run-on to ``α`` of it.

Why the lead is what it is: AC_PosControl shapes its desired trajectory toward the
target with ``shape_pos_vel_accel_xy`` (AC_Math/control.cpp): the velocity it adds to
close a position error ``e`` is ``sqrt_controller(e, KPv, ½·accel)`` with
``KPv = ½·jerk/accel``, plus the target's own velocity. For the desired trajectory to
run at the full speed ``v`` with only ``α·v`` fed forward, the target must lie ahead by
the error whose correction is ``(1 − α)·v``: the inverse of the square-root controller,
``e = u/KPv`` while ``u ≤ ½·accel/KPv`` and ``e = u²/accel + accel/(4·KPv²)`` beyond
(its parabolic section).

The lead stays within the square-root controller's linear section (``e ≤ ½·accel/KPv²``:
1.25 m at ArduPilot's defaults, 10 m at WPNAV_ACCEL 5 m/s²); beyond it the shaper treats
the target as a place to brake at, not a point moving ahead, so any speed the lead cannot
carry there is fed forward instead. Only the horizontal part is split: the vertical
feed-forward is small (it follows the terrain under the vantage) and ArduPilot's vertical
shaping has its own limits.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def shaping_lead_m(speed_m_s: float, jerk_m_s3: float, accel_m_s2: float) -> float:
    """The position error (m) whose correction by ``shape_pos_vel_accel_xy`` is ``speed_m_s``.

    Parameters
    ----------
    speed_m_s : float
        The correcting speed wanted (≥ 0), m/s.
    jerk_m_s3, accel_m_s2 : float
        The flight controller's horizontal jerk (PSC_JERK_XY, m/s³) and acceleration
        (WPNAV_ACCEL, m/s²) limits.
    """
    kpv = 0.5 * jerk_m_s3 / accel_m_s2
    lim = 0.5 * accel_m_s2  # the shaper brakes at half the acceleration limit
    linear_m_s = lim / kpv  # sqrt_controller is linear up to this correction
    if speed_m_s <= linear_m_s:
        return speed_m_s / kpv
    # sqrt_controller's parabolic section: u = sqrt(2·lim·(e − lim/(2·kpv²)))
    return speed_m_s * speed_m_s / (2.0 * lim) + lim / (2.0 * kpv * kpv)


def split_feedforward(
    pos_ned_m: NDArray[np.float64],
    vel_ned_m_s: NDArray[np.float64],
    share: float,
    jerk_m_s3: float,
    accel_m_s2: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A pos + vel target with ``share`` of the horizontal velocity fed forward and the
    rest turned into a position lead along it.

    Parameters
    ----------
    pos_ned_m, vel_ned_m_s : (3,) arrays
        The target's position (NED, m) and velocity (NED, m/s).
    share : float
        The share ``α`` in [0, 1] of the horizontal velocity sent as feed-forward.
    jerk_m_s3, accel_m_s2 : float
        The flight controller's horizontal shaping limits (see :func:`shaping_lead_m`).

    Returns
    -------
    (pos, vel) : the led position (NED, m) and the velocity to send (NED, m/s).
    """
    pos = np.array(pos_ned_m, dtype=float)
    vel = np.array(vel_ned_m_s, dtype=float)
    speed = math.hypot(float(vel[0]), float(vel[1]))
    if share >= 1.0 or speed <= 0.0:
        return pos, vel
    kpv = 0.5 * jerk_m_s3 / accel_m_s2
    led_m_s = min((1.0 - share) * speed, 0.5 * accel_m_s2 / kpv)  # the linear section
    lead = shaping_lead_m(led_m_s, jerk_m_s3, accel_m_s2)
    pos[:2] += vel[:2] * (lead / speed)
    vel[:2] *= 1.0 - led_m_s / speed
    return pos, vel
