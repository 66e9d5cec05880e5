"""COMMAND_LONG / COMMAND_INT handling with ArduPilot's COMMAND_ACK results.

Every command is answered with a COMMAND_ACK addressed to its sender; an unknown command
is UNSUPPORTED. COMMAND_INT carries x/y as degE7 and its frame; COMMAND_LONG carries
degrees in p5/p6 (see shared/ARDUPILOT.md "Commands").
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import guided
from chasecam.sim.vehicle import modes as M
from chasecam.sim.vehicle.dynamics import Target
from chasecam.sim.vehicle.telemetry import DEFAULT_INTERVAL_S, ENCODERS

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

R = mavlink
ARM_FORCE_MAGIC = 21196


def handle(
    v: SimVehicle,
    msg: mavlink.MAVLink_message,
    cmd: int,
    p: list[float],
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
) -> None:
    """Execute one command and send its COMMAND_ACK."""
    result = _dispatch(v, msg, cmd, p, frame)
    v.send(
        mavlink.MAVLink_command_ack_message(
            cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
    )


def _dispatch(
    v: SimVehicle, msg: mavlink.MAVLink_message, cmd: int, p: list[float], frame: int
) -> int:
    if cmd == R.MAV_CMD_COMPONENT_ARM_DISARM:
        return arm_disarm(v, p[0], p[1])
    if cmd == R.MAV_CMD_DO_SET_MODE:
        if not math.isfinite(p[0]) or not int(p[0]) & R.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return R.MAV_RESULT_DENIED
        ok = math.isfinite(p[1]) and v.set_mode(int(p[1]))
        return R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_FAILED
    if cmd == R.MAV_CMD_NAV_TAKEOFF:
        return takeoff(v, p[6])
    if cmd == R.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return R.MAV_RESULT_ACCEPTED if v.set_mode(M.RTL) else R.MAV_RESULT_FAILED
    if cmd == R.MAV_CMD_NAV_LAND:
        return R.MAV_RESULT_ACCEPTED if v.set_mode(M.LAND) else R.MAV_RESULT_FAILED
    if (
        cmd in (R.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, R.MAV_CMD_DO_MOUNT_CONTROL)
        and not v.has_mount
    ):
        # AP_Mount::handle_command_do_*: no primary backend (MNT1_TYPE 0) → FAILED
        return R.MAV_RESULT_FAILED
    if cmd in (R.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, R.MAV_CMD_DO_MOUNT_CONTROL):
        v.follow.mount_sysid = None  # another mount target replaces SYSID_TARGET
    if cmd == R.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW:
        v.roi_ned_m = None
        return v.gimbal.command_pitchyaw(
            p[0], p[1], p[2], p[3], int(p[4]) if math.isfinite(p[4]) else 0
        )
    if cmd == R.MAV_CMD_DO_MOUNT_CONTROL:
        if not math.isfinite(p[6]):
            return R.MAV_RESULT_DENIED
        if int(p[6]) == R.MAV_MOUNT_MODE_MAVLINK_TARGETING:
            v.roi_ned_m = None
            return v.gimbal.command_angles(p[0], p[1], p[2])
        if int(p[6]) in (R.MAV_MOUNT_MODE_RETRACT, R.MAV_MOUNT_MODE_NEUTRAL):
            v.gimbal.command_angles(0.0, 0.0, 0.0)
        return R.MAV_RESULT_ACCEPTED
    if cmd == R.MAV_CMD_SET_MESSAGE_INTERVAL:
        return message_interval(v, p[0], p[1], p[2])
    if cmd == R.MAV_CMD_GET_MESSAGE_INTERVAL:
        if not math.isfinite(p[0]) or int(p[0]) not in ENCODERS:
            return R.MAV_RESULT_DENIED
        mid = int(p[0])
        iv = v.streams.intervals_s.get(mid)
        v.send(R.MAVLink_message_interval_message(mid, -1 if iv is None else int(round(iv * 1e6))))
        return R.MAV_RESULT_ACCEPTED
    if cmd == R.MAV_CMD_REQUEST_MESSAGE:
        if not math.isfinite(p[0]) or int(p[0]) not in ENCODERS:
            return R.MAV_RESULT_FAILED
        return R.MAV_RESULT_ACCEPTED if v.request_once(int(p[0])) else R.MAV_RESULT_FAILED
    if cmd == R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        v.request_once(R.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        return R.MAV_RESULT_ACCEPTED
    if cmd == R.MAV_CMD_CONDITION_YAW:
        return condition_yaw(v, p[0], p[1], p[2], p[3])
    if cmd == R.MAV_CMD_DO_CHANGE_SPEED:
        return change_speed(v, p[0], p[1])
    if cmd == R.MAV_CMD_DO_REPOSITION:
        return reposition(v, msg, p, frame)
    if cmd == R.MAV_CMD_DO_SET_ROI_LOCATION:
        return set_roi(v, p[4], p[5], p[6], frame)
    if cmd == R.MAV_CMD_DO_SET_ROI_NONE:
        v.roi_ned_m = None
        v.follow.mount_sysid = None
        return R.MAV_RESULT_ACCEPTED
    if cmd == R.MAV_CMD_DO_FENCE_ENABLE:
        if not math.isfinite(p[0]) or int(p[0]) not in (0, 1, 2):
            return R.MAV_RESULT_DENIED
        v.params["FENCE_ENABLE"] = 1.0 if int(p[0]) == 1 else 0.0
        return R.MAV_RESULT_ACCEPTED
    return R.MAV_RESULT_UNSUPPORTED


def arm_disarm(v: SimVehicle, p1: float, p2: float) -> int:
    """MAV_CMD_COMPONENT_ARM_DISARM: pre-arm checks, forced arming, no disarm in flight."""
    force = p2 == ARM_FORCE_MAGIC
    if p1 == 1.0:
        if v.armed:
            return R.MAV_RESULT_ACCEPTED
        if not force:
            failure = v.prearm_failure()
            if failure is not None:
                v.statustext(R.MAV_SEVERITY_CRITICAL, failure)
                return R.MAV_RESULT_FAILED
            if v.mode not in M.ARMABLE:
                v.statustext(R.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
                return R.MAV_RESULT_FAILED
        v.arm()
        return R.MAV_RESULT_ACCEPTED
    if p1 == 0.0:
        if not v.armed:
            return R.MAV_RESULT_ACCEPTED
        if not v.body.on_ground and not force:
            v.statustext(R.MAV_SEVERITY_CRITICAL, "Disarm: Not landed")
            return R.MAV_RESULT_FAILED
        v.disarm("command")
        return R.MAV_RESULT_ACCEPTED
    return R.MAV_RESULT_DENIED


def takeoff(v: SimVehicle, alt_m: float) -> int:
    """MAV_CMD_NAV_TAKEOFF: GUIDED, armed and landed; p7 is metres above home."""
    if not (v.mode == M.GUIDED and v.armed and v.body.on_ground):
        return R.MAV_RESULT_FAILED
    if not (math.isfinite(alt_m) and 0.0 < alt_m < 1000.0):
        return R.MAV_RESULT_DENIED
    est, _, _ = v.estimate()
    v.target = Target(pos_ned_m=np.array([est[0], est[1], -alt_m]), yaw_rad=v.body.state.yaw_rad)
    v.target_expires = False
    v.takeoff_alt_m = alt_m
    v.taking_off = True
    v.body.begin_takeoff()  # spool up, ramp the throttle, then climb (takeoff.cpp)
    return R.MAV_RESULT_ACCEPTED


def condition_yaw(
    v: SimVehicle, angle_deg: float, rate_deg_s: float, direction: float, relative: float
) -> int:
    """MAV_CMD_CONDITION_YAW: absolute or relative heading, optional rate, in GUIDED."""
    if not all(math.isfinite(x) for x in (angle_deg, rate_deg_s, direction, relative)):
        return R.MAV_RESULT_DENIED
    if v.mode != M.GUIDED:
        return R.MAV_RESULT_FAILED
    yaw = math.radians(angle_deg)
    if relative:
        yaw = v.body.state.yaw_rad + (-yaw if direction < 0 else yaw)
    v.target.yaw_rad = (yaw + math.pi) % (2 * math.pi) - math.pi
    v.target.yaw_rate_rad_s = None
    v.target.face_travel = False
    v.body.yaw_rate_max_rad_s = math.radians(rate_deg_s) if rate_deg_s > 0 else None
    return R.MAV_RESULT_ACCEPTED


def change_speed(v: SimVehicle, kind: float, speed: float) -> int:
    """MAV_CMD_DO_CHANGE_SPEED: p1 0/1 ground speed, 2 climb, 3 descent; p2 m/s > 0."""
    if not (math.isfinite(speed) and speed > 0 and math.isfinite(kind)):
        return R.MAV_RESULT_DENIED
    key = {0: "WPNAV_SPEED", 1: "WPNAV_SPEED", 2: "WPNAV_SPEED_UP", 3: "WPNAV_SPEED_DN"}.get(
        int(kind)
    )
    if key is None:
        return R.MAV_RESULT_DENIED
    v.params[key] = min(speed, 20.0 if key == "WPNAV_SPEED" else 10.0) * 100.0
    return R.MAV_RESULT_ACCEPTED


def reposition(v: SimVehicle, msg: mavlink.MAVLink_message, p: list[float], frame: int) -> int:
    """MAV_CMD_DO_REPOSITION: GUIDED only unless p2 has MAV_DO_REPOSITION_FLAGS_CHANGE_MODE."""
    lat, lon, alt = p[4], p[5], p[6]
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return R.MAV_RESULT_DENIED
    if not math.isfinite(alt):
        alt = -v.body.state.pos_ned_m[2]
        frame = R.MAV_FRAME_GLOBAL_RELATIVE_ALT
    if msg.get_type() == "COMMAND_LONG":
        frame = R.MAV_FRAME_GLOBAL  # COMMAND_LONG altitudes are AMSL
    if v.mode != M.GUIDED:
        if not (math.isfinite(p[1]) and int(p[1]) & 1) or not v.set_mode(M.GUIDED):
            return R.MAV_RESULT_FAILED
    if not v.armed or v.body.on_ground:
        return R.MAV_RESULT_FAILED
    ok = guided.guided_waypoint(v, lat, lon, alt, frame)
    return R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_FAILED


def set_roi(v: SimVehicle, lat: float, lon: float, alt: float, frame: int) -> int:
    """MAV_CMD_DO_SET_ROI_LOCATION: point the mount at a location (and the nose: no pan axis)."""
    pos = guided.global_to_ned(v, lat, lon, alt if math.isfinite(alt) else 0.0, frame)
    if pos is None:
        return R.MAV_RESULT_FAILED
    v.roi_ned_m = pos
    return R.MAV_RESULT_ACCEPTED


def message_interval(v: SimVehicle, msgid: float, interval_us: float, p3: float) -> int:
    """MAV_CMD_SET_MESSAGE_INTERVAL: 0 default, −1 stop, < −1 DENIED, p3 ≠ 0 DENIED."""
    if p3 != 0 or not math.isfinite(interval_us) or not math.isfinite(msgid):
        return R.MAV_RESULT_DENIED
    mid = int(msgid)
    if mid not in ENCODERS or interval_us < -1 or interval_us > 1e9:
        return R.MAV_RESULT_DENIED
    if interval_us == -1:
        interval_s = -1.0
    elif interval_us == 0:
        interval_s = DEFAULT_INTERVAL_S.get(mid, -1.0)
    else:
        interval_s = interval_us * 1e-6
    v.streams.set(mid, interval_s, v.t_s)
    return R.MAV_RESULT_ACCEPTED
