"""GUIDED targets: SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT as ArduPilot decodes them.

type_mask bits set mean "ignore": X 1, Y 2, Z 4, VX 8, VY 16, VZ 32, AX 64, AY 128,
AZ 256, FORCE 512, YAW 1024, YAW_RATE 2048; a group counts only if all three of its bits
are clear. Dispatch (mode_guided.cpp / GCS_Mavlink.cpp): pos+vel(+acc), vel(+acc), acc,
pos; anything else, or FORCE with the acceleration used, → hold. Frames: LOCAL_NED,
LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED (body frames rotate by yaw only), GLOBAL(_INT) AMSL,
GLOBAL_RELATIVE_ALT(_INT) and terrain (flat ground here: same as relative); any other
frame → hold. NaN or |v| > 1000 m/s in a used velocity → hold; a position outside the
fence is rejected (the last target stays). Messages are never ACKed and are silently
ignored outside GUIDED. Velocity / acceleration / pos+vel targets expire after
GUID_TIMEOUT; position targets never do.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs.truth import SetpointReceived
from chasecam.sim.vehicle import modes as M
from chasecam.sim.vehicle.dynamics import Target

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

_GLOBAL_AMSL = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)
_GLOBAL_REL = (
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
)


def global_to_ned(
    v: SimVehicle, lat: float, lon: float, alt: float, frame: int
) -> np.ndarray | None:
    """Local NED (m) of a geodetic point in a MAV_FRAME; None for a frame or value not allowed."""
    h = v.home
    if not all(math.isfinite(x) for x in (lat, lon, alt)) or abs(alt) > 1e5:
        return None
    if frame in _GLOBAL_AMSL:
        alt_amsl = alt
    elif frame in _GLOBAL_REL:
        alt_amsl = alt + h.alt_amsl_m
    else:
        return None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180) or (lat == 0 and lon == 0):
        return None
    n, e, d = pymap3d.geodetic2ned(lat, lon, alt_amsl, h.lat_deg, h.lon_deg, h.alt_amsl_m)
    return np.array([n, e, d], dtype=float)


def local_to_ned(
    v: SimVehicle, xyz: np.ndarray, frame: int, offset: bool = True
) -> np.ndarray | None:
    """Local NED of a LOCAL_*/BODY_* position (``offset``) or direction (velocity)."""
    s = v.body.state
    if frame == mavlink.MAV_FRAME_LOCAL_NED:
        return xyz
    if frame == mavlink.MAV_FRAME_LOCAL_OFFSET_NED:
        return s.pos_ned_m + xyz if offset else xyz
    if frame in (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED):
        c, sn = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        rot = np.array([c * xyz[0] - sn * xyz[1], sn * xyz[0] + c * xyz[1], xyz[2]])
        if not offset:
            return rot
        base = s.pos_ned_m if frame == mavlink.MAV_FRAME_BODY_OFFSET_NED else s.pos_ned_m
        return base + rot
    return None


def outside_fence(v: SimVehicle, pos: np.ndarray) -> bool:
    """Whether ``pos`` (NED m) lies outside the enabled fence (alt max, circle, polygons)."""
    p = v.params
    if not p["FENCE_ENABLE"]:
        return False
    ftype = int(p["FENCE_TYPE"])
    if ftype & 1 and -pos[2] > p["FENCE_ALT_MAX"]:
        return True
    if ftype & 4 and v.fence_store.breached(pos):
        return True
    return bool(ftype & 2 and math.hypot(pos[0], pos[1]) > p["FENCE_RADIUS"])


def position_target(v: SimVehicle, msg: mavlink.MAVLink_message, glob: bool) -> None:
    """Apply one SET_POSITION_TARGET_* message to the vehicle."""
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    use_pos = (mask & 0b111) == 0
    use_vel = (mask & 0b111000) == 0
    use_acc = (mask & 0b111000000) == 0
    vel = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
    pos: np.ndarray | None = None
    fields = [msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz, msg.yaw, msg.yaw_rate]
    frame_ok = True
    if glob:
        fields.append(msg.alt)
        frame_ok = frame in _GLOBAL_AMSL + _GLOBAL_REL
        if use_pos and frame_ok:
            pos = global_to_ned(v, msg.lat_int * 1e-7, msg.lon_int * 1e-7, msg.alt, frame)
    else:
        fields += [msg.x, msg.y, msg.z]
        frame_ok = frame in (1, 7, 8, 9)
        if use_pos and frame_ok and math.isfinite(msg.x + msg.y + msg.z):
            pos = local_to_ned(v, np.array([msg.x, msg.y, msg.z], dtype=float), frame)
        if use_vel and frame_ok and np.all(np.isfinite(vel)):
            vel = local_to_ned(v, vel, frame, offset=False)
    finite = all(math.isfinite(float(f)) for f in fields)
    if v.on_setpoint is not None:
        v.on_setpoint(SetpointReceived(v.t_s, msg.get_type(), finite, pos))
    if v.mode != M.GUIDED:
        return
    yaw = None if mask & 1024 else float(msg.yaw)
    yaw_rate = None if mask & 2048 else float(msg.yaw_rate)
    if yaw is not None and not math.isfinite(yaw):
        yaw = None
    if yaw_rate is not None and not (math.isfinite(yaw_rate) and abs(yaw_rate) < 100.0):
        yaw_rate = None
    if yaw is not None:
        yaw_rate = None
    # FORCE with the acceleration used: ArduPilot's "force inputs are not supported" → stop
    # (GCS_MAVLink_Copter.cpp); with the acceleration ignored the bit changes nothing
    if not frame_ok or (mask & 512 and use_acc) or (use_pos and pos is None):
        v.hold_here()
        return
    if use_vel and (not np.all(np.isfinite(vel)) or np.any(np.abs(vel) > 1000.0)):
        v.hold_here()
        return
    if use_pos and pos is not None and outside_fence(v, pos):
        return
    face = yaw is None and yaw_rate is None and v.params["WP_YAW_BEHAVIOR"] != 0
    hold_yaw = v.body.state.yaw_rad if (yaw is None and yaw_rate is None and not face) else yaw
    if use_pos and pos is not None:
        v.target = Target(pos, vel if use_vel else None, hold_yaw, yaw_rate, face)
        v.target_expires = use_vel
        v.taking_off = False  # a new target ends the take-off sub-mode
    elif use_vel or use_acc:
        v.target = Target(None, vel if use_vel else np.zeros(3), hold_yaw, yaw_rate, face)
        v.target_expires = True
        v.taking_off = False
    else:
        v.hold_here()
        return
    v.target_t_s = v.t_s


def guided_waypoint(v: SimVehicle, lat: float, lon: float, alt: float, frame: int) -> bool:
    """MAVProxy's ``guided`` (MISSION_ITEM with current = 2) or DO_REPOSITION: fly to a point."""
    pos = global_to_ned(v, lat, lon, alt, frame)
    if pos is None or outside_fence(v, pos):
        return False
    v.target = Target(pos, None, None, None, v.params["WP_YAW_BEHAVIOR"] != 0)
    v.target_expires = False
    v.target_t_s = v.t_s
    return True
