"""FOLLOW mode: ArduPilot's AP_Follow estimator and ModeFollow controller.

The law itself (projection, offsets, the closing velocity with the lead's velocity as
baseline, yaw) is :mod:`chasecam.follow_law`, shared with the companion's ``beacon``
mode. This module is the vehicle's side of AP_Follow: which sender is the lead — the
sender of GLOBAL_POSITION_INT or FOLLOW_TARGET with sysid FOLL_SYSID (0 latches the first
other sender, forgotten after 10 s of silence); its own sysid and lat = lon = 0 are
ignored; FOLLOW_TARGET without the position bit is ignored and without the velocity bit
has zero velocity — and the altitude frame (FOLL_ALT_TYPE 1: GLOBAL_POSITION_INT's
relative altitude). Offsets FOLL_OFS_X/Y/Z are read on mode entry (all zero: captured).

FOLL_OPTIONS bit 0 (mount follows the lead on entry, mode_follow.cpp ``init`` →
``AP_Mount::set_target_sysid``): the mount is pointed at the lead's last
GLOBAL_POSITION_INT (AP_Mount handles no FOLLOW_TARGET), unprojected, until another
mount command; the vehicle holds that target sysid after FOLLOW ends, as AP_Mount does.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pymap3d

from chasecam.follow_law import (
    OPTION_MOUNT_FOLLOW_ON_ENTER,
    SYSID_TIMEOUT_S,
    TIMEOUT_S,
    FollowParams,
    LeadTracker,
)
from chasecam.sim.vehicle.dynamics import Target

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

__all__ = ["TIMEOUT_S", "Follow", "follow_params"]
DT_S = 0.0025  # ArduCopter's 400 Hz main loop: the slow-down's one-step limit


def follow_params(v: SimVehicle) -> FollowParams:
    """The vehicle's FOLL_* parameters and position-controller limits, in SI units."""
    p = v.params
    speed_xy, speed_up, speed_dn, accel_xy, accel_z = v.body.limits()
    return FollowParams(
        pos_p=p["FOLL_POS_P"],
        dist_max_m=p["FOLL_DIST_MAX"],
        ofs_ned_m=(p["FOLL_OFS_X"], p["FOLL_OFS_Y"], p["FOLL_OFS_Z"]),
        ofs_type=int(p["FOLL_OFS_TYPE"]),
        yaw_behave=int(p["FOLL_YAW_BEHAVE"]),
        speed_xy_m_s=speed_xy,
        speed_up_m_s=speed_up,
        speed_dn_m_s=speed_dn,
        accel_xy_m_s2=accel_xy,
        accel_z_m_s2=accel_z,
        psc_posxy_p=p["PSC_POSXY_P"],
        psc_posz_p=p["PSC_POSZ_P"],
    )


class Follow:
    """AP_Follow on the vehicle: which vehicle to follow, where it is, where to fly."""

    def __init__(self) -> None:
        self.sysid: int | None = None
        self.last_t_s: float | None = None
        self.lead = LeadTracker(FollowParams())
        self.mount_sysid: int | None = None  # AP_Mount's SYSID_TARGET, once set
        self._mount_target: tuple[int, np.ndarray] | None = None

    @property
    def mount_target_ned_m(self) -> np.ndarray | None:
        """Where AP_Mount's SYSID_TARGET points the mount (the lead's last report), or None."""
        mt = self._mount_target
        if self.mount_sysid is None or mt is None or mt[0] != self.mount_sysid:
            return None
        return mt[1]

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
        if (
            not all(math.isfinite(x) for x in (lat, lon, alt_amsl, *vel))
            or not (-90 <= lat <= 90 and -180 <= lon <= 180)
            or (lat == 0 and lon == 0)
        ):
            return
        h = v.home
        if not follow_target and src_sysid != v.sysid:
            # AP_Mount keeps every sender's GLOBAL_POSITION_INT (alt AMSL, up) for its
            # SYSID_TARGET mode; only the last one of the target matters here
            n, e, d = pymap3d.geodetic2ned(lat, lon, alt_amsl, h.lat_deg, h.lon_deg, h.alt_amsl_m)
            self._mount_target = (src_sysid, np.array([n, e, d]))
        p = v.params
        if not p["FOLL_ENABLE"] or src_sysid == v.sysid or np.any(np.abs(vel) > 200):
            return
        want = int(p["FOLL_SYSID"])
        if want:
            if src_sysid != want:
                return
            self.sysid = want
        else:
            if (
                self.sysid is not None
                and self.last_t_s is not None
                and v.t_s - self.last_t_s > SYSID_TIMEOUT_S
            ):
                self.sysid = None
            if self.sysid is None:
                self.sysid = src_sysid
            elif src_sysid != self.sysid:
                return
        alt = alt_amsl
        if p["FOLL_ALT_TYPE"] == 1 and rel_alt is not None:
            alt = rel_alt + h.alt_amsl_m
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, h.lat_deg, h.lon_deg, h.alt_amsl_m)
        self.last_t_s = v.t_s
        self.lead.on_report(v.t_s, np.array([n, e, d]), vel.astype(float), heading_rad)

    def enter(self, v: SimVehicle) -> None:
        """FOLLOW engages: parameters read, offsets captured afresh, the mount told."""
        self.lead.params = follow_params(v)
        self.lead.reset_offset()
        if int(v.params["FOLL_OPTIONS"]) & OPTION_MOUNT_FOLLOW_ON_ENTER and v.has_mount:
            self.mount_sysid = int(v.params["FOLL_SYSID"]) or self.sysid

    def target(self, v: SimVehicle) -> Target | None:
        """The guided velocity target of ModeFollow::run, or None to hold."""
        if not v.params["FOLL_ENABLE"]:
            return None
        own, _, att = v.estimate()
        out = self.lead.command(v.t_s, own, DT_S)
        if out is None:
            return None
        vel, yaw, _ = out
        return Target(None, vel, att[2] if yaw is None else yaw, None)
