"""ArduPilot Copter 4.5's follow law (AP_Follow + ModeFollow), in one place.

Both the simulated vehicle's FOLLOW mode (:mod:`chasecam.sim.vehicle.follow`) and the
companion's ``beacon`` mode (:mod:`chasecam.control.follow_modes`) fly a lead by these
functions, so the GPS follow-me baseline is written once. Pure: no clock, no I/O; NED
metres and m/s throughout (ArduPilot's NEU centimetres converted at the edges).

Estimate (libraries/AP_Follow/AP_Follow.cpp, ``get_target_position_and_velocity``): the
lead's last reported position projected by its reported velocity over the report's age;
no report for ``TIMEOUT_S`` → no estimate; an estimate farther than FOLL_DIST_MAX from
the vehicle is refused (``get_target_dist_and_vel_ned``). Offsets
(``init_offsets_if_required`` / ``get_offsets_ned``): FOLL_OFS_X/Y/Z all zero → the
vehicle's present offset from the lead is captured (NED; relative to the lead's heading
with FOLL_OFS_TYPE 1 and a known heading); type 1 offsets are rotated by the heading.

Control (ArduCopter/mode_follow.cpp, ``ModeFollow::run``): a closing velocity FOLL_POS_P ×
(distance to the lead + offset), slowed near the offset point along its own direction
(AC_Avoid::limit_velocity_2D at half the position controller's acceleration, gain
PSC_POSXY_P; vertically AC_Avoid::get_max_speed with PSC_POSZ_P), *then* the lead's
velocity added, horizontally limited to WPNAV_SPEED and vertically to the climb/descent
limits; flown by the guided velocity controller. Yaw by FOLL_YAW_BEHAVE: 0 none, 1 face
the lead (beyond 1 m), 2 the lead's heading, 3 direction of flight (beyond 1 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

TIMEOUT_S = 3.0  # AP_FOLLOW_TIMEOUT_MS
SYSID_TIMEOUT_S = 10.0  # AP_FOLLOW_SYSID_TIMEOUT_MS
OFS_NED, OFS_RELATIVE = 0, 1
YAW_NONE, YAW_FACE_LEAD, YAW_SAME_AS_LEAD, YAW_DIR_OF_FLIGHT = 0, 1, 2, 3
OPTION_MOUNT_FOLLOW_ON_ENTER = 1  # FOLL_OPTIONS bit 0


@dataclass(frozen=True)
class FollowParams:
    """The FOLL_* parameters and the position-controller limits the law reads (SI units).

    Defaults are ArduPilot Copter 4.5's (FOLL_POS_P 0.1, FOLL_DIST_MAX 100 m,
    FOLL_YAW_BEHAVE 1, WPNAV_SPEED 10 m/s, WPNAV_SPEED_UP 2.5, WPNAV_SPEED_DN 1.5,
    WPNAV_ACCEL 2.5 m/s², WPNAV_ACCEL_Z 1, PSC_POSXY_P 1, PSC_POSZ_P 1). A horizontal
    speed limit of 0 is none.
    """

    pos_p: float = 0.1
    dist_max_m: float = 100.0
    ofs_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ofs_type: int = OFS_NED
    yaw_behave: int = YAW_FACE_LEAD
    speed_xy_m_s: float = 10.0
    speed_up_m_s: float = 2.5
    speed_dn_m_s: float = 1.5
    accel_xy_m_s2: float = 2.5
    accel_z_m_s2: float = 1.0
    psc_posxy_p: float = 1.0
    psc_posz_p: float = 1.0


def sqrt_controller(error: float, p: float, second_ord_lim: float, dt: float) -> float:
    """P controller with square-root sections limiting the second derivative (control.cpp)."""
    if second_ord_lim <= 0.0:
        rate = error * p
    elif p == 0.0:
        rate = math.copysign(math.sqrt(2.0 * second_ord_lim * abs(error)), error)
    else:
        linear_dist = second_ord_lim / (p * p)
        if error > linear_dist:
            rate = math.sqrt(2.0 * second_ord_lim * (error - linear_dist / 2.0))
        elif error < -linear_dist:
            rate = -math.sqrt(2.0 * second_ord_lim * (-error - linear_dist / 2.0))
        else:
            rate = error * p
    if dt > 0.0:
        # never overshoot the error within one step
        lim = abs(error) / dt
        return min(max(rate, -lim), lim)
    return rate


def max_speed(kp: float, accel: float, distance_m: float, dt: float) -> float:
    """AC_Avoid::get_max_speed: the speed that can still stop within ``distance_m``."""
    if kp == 0.0:
        return math.sqrt(max(2.0 * distance_m * accel, 0.0))
    return sqrt_controller(distance_m, kp, accel, dt)


def project(
    pos_ned_m: NDArray[np.float64], vel_ned_m_s: NDArray[np.float64], age_s: float
) -> NDArray[np.float64] | None:
    """The lead now: its last report moved on by its velocity; None once it is stale."""
    if age_s > TIMEOUT_S:
        return None
    return np.asarray(pos_ned_m, float) + np.asarray(vel_ned_m_s, float) * max(age_s, 0.0)


def _rotate(v: NDArray[np.float64], heading_rad: float) -> NDArray[np.float64]:
    """Rotate the horizontal part clockwise (seen from above) by ``heading_rad``."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def capture_offset(
    dist_vec_ned_m: NDArray[np.float64], ofs_type: int, heading_rad: float | None
) -> tuple[NDArray[np.float64], int]:
    """init_offsets_if_required: (offset, offset type) that keeps the present geometry.

    ``dist_vec_ned_m`` is lead minus vehicle. Relative to the lead's heading only with
    FOLL_OFS_TYPE 1 and a known heading; otherwise NED (and the type becomes NED).
    """
    d = -np.asarray(dist_vec_ned_m, float)
    if ofs_type == OFS_RELATIVE and heading_rad is not None:
        return _rotate(d, -heading_rad), OFS_RELATIVE
    return d, OFS_NED


def offset_ned(
    ofs: NDArray[np.float64], ofs_type: int, heading_rad: float | None
) -> NDArray[np.float64] | None:
    """get_offsets_ned: the offset in NED; None for a relative offset without a heading."""
    o = np.asarray(ofs, float)
    if not np.any(o) or ofs_type == OFS_NED:
        return o.copy()
    if heading_rad is None:
        return None
    return _rotate(o, heading_rad)


def follow_velocity(
    dist_with_offs_ned_m: NDArray[np.float64],
    lead_vel_ned_m_s: NDArray[np.float64],
    p: FollowParams,
    dt_s: float,
) -> NDArray[np.float64]:
    """ModeFollow::run's desired velocity (NED m/s) for the vehicle's guided controller."""
    err = np.asarray(dist_with_offs_ned_m, float)
    rel = p.pos_p * err
    # slow the relative velocity near the offset point, along its own direction
    n = math.hypot(rel[0], rel[1])
    if n > 0.0:
        ux, uy = rel[0] / n, rel[1] / n
        vmax = max_speed(p.psc_posxy_p, 0.5 * p.accel_xy_m_s2, math.hypot(err[0], err[1]), dt_s)
        if n > vmax:
            rel[0] += (vmax - n) * ux
            rel[1] += (vmax - n) * uy
    vz_max = max_speed(p.psc_posz_p, 0.5 * p.accel_z_m_s2, abs(err[2]), dt_s)
    rel[2] = min(max(rel[2], -vz_max), vz_max)
    # then the lead's velocity as the baseline, within the speed limits
    vel = rel + np.asarray(lead_vel_ned_m_s, float)
    n = math.hypot(vel[0], vel[1])
    if n > p.speed_xy_m_s > 0.0:
        vel[:2] *= p.speed_xy_m_s / n
    vel[2] = min(max(vel[2], -p.speed_up_m_s), p.speed_dn_m_s)
    return vel


def follow_yaw(
    behave: int,
    dist_vec_ned_m: NDArray[np.float64],
    vel_cmd_ned_m_s: NDArray[np.float64],
    lead_heading_rad: float | None,
) -> float | None:
    """FOLL_YAW_BEHAVE's heading (rad), or None to keep the current one."""
    if behave == YAW_FACE_LEAD and math.hypot(dist_vec_ned_m[0], dist_vec_ned_m[1]) > 1.0:
        return math.atan2(dist_vec_ned_m[1], dist_vec_ned_m[0])
    if behave == YAW_SAME_AS_LEAD and lead_heading_rad is not None:
        return lead_heading_rad
    if behave == YAW_DIR_OF_FLIGHT and math.hypot(vel_cmd_ned_m_s[0], vel_cmd_ned_m_s[1]) > 1.0:
        return math.atan2(vel_cmd_ned_m_s[1], vel_cmd_ned_m_s[0])
    return None


class LeadTracker:
    """AP_Follow's state: the last report, the offset in use; no clock of its own.

    Parameters
    ----------
    params : FollowParams
        FOLL_* and the limits.
    """

    def __init__(self, params: FollowParams) -> None:
        self.params = params
        self.report: tuple[float, NDArray[np.float64], NDArray[np.float64], float | None] | None
        self.report = None
        self.offset: NDArray[np.float64] | None = None
        self.ofs_type = params.ofs_type

    def on_report(
        self,
        t_s: float,
        pos_ned_m: NDArray[np.float64],
        vel_ned_m_s: NDArray[np.float64] | None,
        heading_rad: float | None,
    ) -> None:
        """A report of the lead at ``t_s`` (no velocity: zero, as AP_Follow assumes)."""
        vel = np.zeros(3) if vel_ned_m_s is None else np.asarray(vel_ned_m_s, float)
        head = heading_rad
        if head is None and self.report is not None:
            head = self.report[3]
        self.report = (t_s, np.asarray(pos_ned_m, float).copy(), vel.copy(), head)

    def reset_offset(self) -> None:
        """Mode entry with FOLL_OFS_* zero: capture the offset afresh on the next step."""
        self.offset = None
        self.ofs_type = self.params.ofs_type

    def estimate(self, t_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """(lead position, velocity) now, or None without a fresh report."""
        if self.report is None:
            return None
        t0, pos, vel, _ = self.report
        now = project(pos, vel, t_s - t0)
        return None if now is None else (now, vel)

    def command(
        self, t_s: float, own_ned_m: NDArray[np.float64], dt_s: float
    ) -> tuple[NDArray[np.float64], float | None, NDArray[np.float64]] | None:
        """(velocity, yaw or None, lead position) for the vehicle at ``own_ned_m``; None: hold."""
        est = self.estimate(t_s)
        if est is None:
            return None
        lead, vel = est
        p = self.params
        dist = lead - np.asarray(own_ned_m, float)
        if p.dist_max_m > 0.0 and float(np.linalg.norm(dist)) > p.dist_max_m:
            return None
        head = self.report[3] if self.report is not None else None
        if self.offset is None:
            if any(p.ofs_ned_m):
                self.offset = np.array(p.ofs_ned_m, float)
            else:
                self.offset, self.ofs_type = capture_offset(dist, p.ofs_type, head)
        ofs = offset_ned(self.offset, self.ofs_type, head)
        if ofs is None:
            return None
        cmd = follow_velocity(dist + ofs, vel, p, dt_s)
        return cmd, follow_yaw(p.yaw_behave, dist, cmd, head), lead
