"""Setpoints and gimbal targets onto the wire, each field range-checked (DESIGN §6:
nothing non-finite or out of range leaves the link)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs import GimbalCommand, Setpoint

# type_mask (bits set = ignored): position + yaw (velocity, acceleration, yaw rate
# ignored), and with a velocity feed-forward position + velocity + yaw (guided PosVel,
# which expires after GUID_TIMEOUT); bit 1024 ignores the yaw too.
MASK_POS_YAW = 2552
MASK_POS_VEL_YAW = 2496
MASK_VEL_YAW = 2503  # velocity + yaw (guided velocity control, as ModeFollow flies)
MASK_NO_YAW = 1024
GIMBAL_PROTOCOLS = ("v2", "mount_control", "none")


def send_setpoint(
    mav: mavlink.MAVLink,
    sysid: int,
    home: tuple[float, float, float],
    sp: Setpoint,
    time_boot_ms: int,
) -> str:
    """SET_POSITION_TARGET_GLOBAL_INT (relative altitude) for ``sp``; '' if sent, else why
    it was refused (nothing is sent)."""
    lat0, lon0, alt0 = home
    n, e, d = (float(x) for x in sp.pos_ned_m)
    lat, lon, alt = pymap3d.ned2geodetic(n, e, d, lat0, lon0, alt0)
    rel_alt = float(alt) - alt0
    yaw = 0.0 if sp.yaw_rad is None else math.remainder(sp.yaw_rad, 2 * math.pi)
    values = [lat, lon, rel_alt, yaw]
    if (
        not all(math.isfinite(v) for v in values)
        or not (-90 <= lat <= 90)
        or not (-180 <= lon <= 180)
        or not (-500 <= rel_alt <= 10000)
    ):
        return f"refused out-of-range setpoint {values}"
    vel = sp.vel_ned_m_s
    ff = vel is not None and bool(np.all(np.abs(vel) < 100.0))
    if sp.velocity_only and not ff:
        return f"refused velocity-only setpoint without a sane velocity {vel}"
    vx, vy, vz = (float(x) for x in vel) if vel is not None and ff else (0.0, 0.0, 0.0)
    mask = MASK_VEL_YAW if sp.velocity_only else MASK_POS_VEL_YAW if ff else MASK_POS_YAW
    mask |= MASK_NO_YAW if sp.yaw_rad is None else 0
    mav.set_position_target_global_int_send(
        time_boot_ms,
        sysid,
        1,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mask,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        rel_alt,
        vx,
        vy,
        vz,
        0,
        0,
        0,
        yaw,
        0,
    )
    return ""


def send_gimbal(
    send_long: Callable[[int, list[float]], object], protocol: str, cmd: GimbalCommand
) -> None:
    """The gimbal's target by ``protocol``: ``v2`` DO_GIMBAL_MANAGER_PITCHYAW,
    ``mount_control`` the older DO_MOUNT_CONTROL (mode 2, MAVLink targeting), ``none``
    nothing (a fixed camera: the vehicle's yaw does the framing). Degrees, clamped."""
    pitch = max(-90.0, min(30.0, math.degrees(cmd.pitch_rad)))
    yaw = max(-180.0, min(180.0, math.degrees(cmd.yaw_rad)))
    if protocol == "none":
        return
    if protocol == "mount_control":
        send_long(
            mavlink.MAV_CMD_DO_MOUNT_CONTROL,
            [pitch, 0, yaw, 0, 0, 0, mavlink.MAV_MOUNT_MODE_MAVLINK_TARGETING],
        )
        return
    # Fire-and-forget at the control rate: a lost command is superseded by the next one.
    send_long(mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [pitch, yaw, math.nan, math.nan, 0, 0, 0])
