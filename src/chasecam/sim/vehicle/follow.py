"""FOLLOW mode: ArduPilot's AP_Follow estimator and ModeFollow controller.

Estimate (AP_Follow): the lead is the sender of GLOBAL_POSITION_INT or FOLLOW_TARGET with
sysid FOLL_SYSID (0 latches the first other sender, forgotten after 10 s of silence);
FOLLOW_TARGET takes precedence once heard. Its own sysid and lat = lon = 0 are ignored.
The lead's position is projected forward by its velocity over the message age; no
update for 3 s → no estimate (the vehicle holds). Estimates farther than FOLL_DIST_MAX
are rejected. Offsets FOLL_OFS_X/Y/Z (m; FOLL_OFS_TYPE 0 NED, 1 rotated by the lead's
heading); all zero → captured on entry so the vehicle keeps its present geometry.

Control (mode_follow.cpp): a closing velocity FOLL_POS_P × (distance error including
offset), slowed near the offset point (sqrt controller at half the nav acceleration,
along the closing velocity), plus the lead's velocity as feed-forward, horizontally
limited to WPNAV_SPEED and vertically to the climb limits, flown through the guided
velocity controller (jerk-limited shaping). Slowing the lead's velocity as well would
leave a steady lag of about v / PSC_POSXY_P behind the offset point. Yaw by
FOLL_YAW_BEHAVE: 0 none, 1 face the lead (beyond 1 m), 2 the lead's heading, 3 direction
of flight (beyond 1 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pymap3d

from chasecam.sim.vehicle.dynamics import Target
from chasecam.sim.vehicle.shaping import sqrt_controller

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

TIMEOUT_S = 3.0
SYSID_TIMEOUT_S = 10.0


@dataclass
class LeadFix:
    """One report of the lead: NED position (m, about home), velocity (m/s), heading."""

    t_s: float
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    heading_rad: float | None


class Follow:
    """AP_Follow: which vehicle to follow and where it is now."""

    def __init__(self) -> None:
        self.sysid: int | None = None
        self.last: LeadFix | None = None
        self.using_follow_target = False
        self.offset_ned_m: np.ndarray | None = None

    def handle(
        self,
        v: SimVehicle,
        src_sysid: int,
        lat: float,
        lon: float,
        alt_amsl: float,
        rel_alt: float | None,
        vel: np.ndarray,
        heading_rad: float | None,
        follow_target: bool,
    ) -> None:
        """A position report from ``src_sysid`` (GLOBAL_POSITION_INT or FOLLOW_TARGET)."""
        p = v.params
        if not p["FOLL_ENABLE"] or src_sysid == v.sysid or (lat == 0 and lon == 0):
            return
        if (
            not all(math.isfinite(x) for x in (lat, lon, alt_amsl, *vel))
            or not (-90 <= lat <= 90 and -180 <= lon <= 180)
            or np.any(np.abs(vel) > 200)
        ):
            return
        want = int(p["FOLL_SYSID"])
        if want:
            if src_sysid != want:
                return
            self.sysid = want
        else:
            if (
                self.sysid is not None
                and self.last is not None
                and (v.t_s - self.last.t_s > SYSID_TIMEOUT_S)
            ):
                self.sysid = None
            if self.sysid is None:
                self.sysid = src_sysid
            elif src_sysid != self.sysid:
                return
        if follow_target:
            self.using_follow_target = True
        elif self.using_follow_target:
            return
        h = v.home
        alt = alt_amsl
        if p["FOLL_ALT_TYPE"] == 1 and rel_alt is not None:
            alt = rel_alt + h.alt_amsl_m
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, h.lat_deg, h.lon_deg, h.alt_amsl_m)
        self.last = LeadFix(v.t_s, np.array([n, e, d]), vel.astype(float), heading_rad)

    def estimate(self, v: SimVehicle) -> LeadFix | None:
        """The lead now (projected by its velocity), or None without a valid estimate."""
        if self.last is None or v.t_s - self.last.t_s > TIMEOUT_S:
            return None
        dt = v.t_s - self.last.t_s
        pos = self.last.pos_ned_m + self.last.vel_ned_m_s * dt
        own, _, _ = v.estimate()
        if float(np.linalg.norm(pos - own)) > v.params["FOLL_DIST_MAX"]:
            return None
        return LeadFix(v.t_s, pos, self.last.vel_ned_m_s, self.last.heading_rad)

    def _offset(self, v: SimVehicle, lead: LeadFix) -> np.ndarray:
        p = v.params
        ofs = np.array([p["FOLL_OFS_X"], p["FOLL_OFS_Y"], p["FOLL_OFS_Z"]])
        if not np.any(ofs):
            if self.offset_ned_m is None:
                own, _, _ = v.estimate()
                self.offset_ned_m = own - lead.pos_ned_m  # captured on entry, NED
            return self.offset_ned_m
        if p["FOLL_OFS_TYPE"] == 1 and lead.heading_rad is not None:
            c, s = math.cos(lead.heading_rad), math.sin(lead.heading_rad)
            return np.array([c * ofs[0] - s * ofs[1], s * ofs[0] + c * ofs[1], ofs[2]])
        return ofs

    def enter(self) -> None:
        """Called when FOLLOW engages: offsets are captured afresh."""
        self.offset_ned_m = None

    def target(self, v: SimVehicle) -> Target | None:
        """The guided velocity target of ModeFollow::run, or None to hold."""
        lead = self.estimate(v)
        if lead is None:
            return None
        p = v.params
        own, _, att = v.estimate()
        dist_vec = lead.pos_ned_m - own
        err = dist_vec + self._offset(v, lead)
        kp = p["FOLL_POS_P"]
        speed_xy, speed_up, speed_dn, accel_xy, accel_z = v.body.limits()
        # the closing velocity, P on the offset error, slowed near the offset point along
        # its own direction (AC_Avoid::limit_velocity_2D at half the nav acceleration)
        rel = kp * err
        d_xy = math.hypot(err[0], err[1])
        n = math.hypot(rel[0], rel[1])
        if n > 1e-9:
            u = rel[:2] / n
            vmax = sqrt_controller(d_xy, p["PSC_POSXY_P"], accel_xy * 0.5, 0.0)
            if n > vmax:
                rel[:2] -= (n - vmax) * u
        vz_max = sqrt_controller(abs(err[2]), p["PSC_POSZ_P"], accel_z * 0.5, 0.0)
        rel[2] = min(max(rel[2], -vz_max), vz_max)
        # then the lead's own velocity as feed-forward, within the speed limits
        vel = lead.vel_ned_m_s + rel
        n = math.hypot(vel[0], vel[1])
        if n > speed_xy:
            vel[:2] *= speed_xy / n
        vel[2] = min(max(vel[2], -speed_up), speed_dn)
        behave = int(p["FOLL_YAW_BEHAVE"])
        yaw: float | None = att[2]
        if behave == 1 and math.hypot(dist_vec[0], dist_vec[1]) > 1.0:
            yaw = math.atan2(dist_vec[1], dist_vec[0])
        elif behave == 2 and lead.heading_rad is not None:
            yaw = lead.heading_rad
        elif behave == 3 and math.hypot(vel[0], vel[1]) > 1.0:
            yaw = math.atan2(vel[1], vel[0])
        return Target(None, vel, yaw, None)
