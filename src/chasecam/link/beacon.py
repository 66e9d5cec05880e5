"""The subject's phone on MAVLink: FOLLOW_TARGET / GLOBAL_POSITION_INT → BeaconFix.

The subject's phone (a beacon) is another MAVLink system on the same radio, sending its
GPS fix as FOLLOW_TARGET or GLOBAL_POSITION_INT as a follow-me app does for ArduPilot's
FOLLOW mode. Its system id is ``beacon_sysid`` (0: any system other than the vehicle's,
as FOLL_SYSID 0); lat = lon = 0 is ignored, as AP_Follow does. Each fix is published as a
:class:`BeaconFix` on ``sensors/beacon`` with the accuracies the phone reports in
FOLLOW_TARGET's ``position_cov`` (eph, epv in m, as the MAVLink field says) or, for
GLOBAL_POSITION_INT (which carries none), ``beacon_h_acc_m`` and 1.5 × that vertically.
The velocity rides along when the device reports one (GLOBAL_POSITION_INT's vx/vy/vz,
FOLLOW_TARGET's ``vel`` with the VEL capability bit), and GLOBAL_POSITION_INT's heading
unless it is unknown (65535): AP_Follow flies by both, and so does the ``beacon`` mode.
The device's own time stamp of the fix (FOLLOW_TARGET ``timestamp``, GLOBAL_POSITION_INT
``time_boot_ms``) rides along as ``device_time_s``.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs import BeaconFix


def decode_beacon(
    msg: mavlink.MAVLink_message, stamp_s: float, default_h_acc_m: float
) -> BeaconFix | None:
    """The fix in ``msg`` (received at ``stamp_s``), or None when it carries none."""
    t = msg.get_type()
    if t == "FOLLOW_TARGET":
        if not int(msg.est_capabilities) & 1:
            return None  # no position in it
        lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, float(msg.alt)
        cov = list(msg.position_cov)
        h = float(cov[0]) if cov[0] > 0 else default_h_acc_m
        v = float(cov[1]) if cov[1] > 0 else 1.5 * h
        vel = tuple(float(x) for x in msg.vel) if int(msg.est_capabilities) & 2 else None
        head = None
        dev_s = float(msg.timestamp) * 1e-3  # ms since the phone's boot, when the fix was taken
    elif t == "GLOBAL_POSITION_INT":
        lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3
        h, v = default_h_acc_m, 1.5 * default_h_acc_m
        vel = (msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01)
        head = math.radians(msg.hdg * 0.01) if msg.hdg <= 36000 else None
        dev_s = float(msg.time_boot_ms) * 1e-3
    else:
        return None
    if vel is not None and not (
        all(math.isfinite(x) for x in vel) and max(abs(x) for x in vel) < 200.0
    ):
        vel = None
    if (lat == 0 and lon == 0) or not all(math.isfinite(x) for x in (lat, lon, alt, h, v)):
        return None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and h > 0 and v > 0):
        return None
    if not dev_s > 0.0:
        dev_s = math.nan  # a sender that stamps nothing
    return BeaconFix(
        stamp_s,
        lat,
        lon,
        alt,
        h,
        v,
        f"beacon:{msg.get_srcSystem()}",
        vel,
        head,  # type: ignore[arg-type]
        dev_s,
    )
