"""Telemetry of the simulated Copter: message encoders, stream groups and intervals.

Encoders build each message from the vehicle's published estimate (never the truth),
in ArduPilot's units (see shared/ARDUPILOT.md "Telemetry") — except SIMSTATE (164) and
SIM_STATE (108), which ArduPilot's SITL sends with the simulator's true state
(SIM_Aircraft.cpp ``simstate_send`` / ``sim_state_send``). SIMSTATE streams with ATTITUDE
in EXTRA1 (Copter's ``STREAM_EXTRA1_msgs``: ATTITUDE, SIMSTATE, AHRS2, PID_TUNING);
SIM_STATE is in no group and is sent only when asked for by interval or REQUEST_MESSAGE.
:class:`Streams` keeps the interval of every message, set by SET_MESSAGE_INTERVAL or
REQUEST_DATA_STREAM groups, and emits the due ones each step; every channel of the
vehicle (:mod:`.channels`) has its own. As in ArduPilot only
HEARTBEAT is sent by default.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.geometry import R_NB_from_euler, quat_from_R
from chasecam.sim.vehicle import modes as M
from chasecam.sim.vehicle.dynamics import GRAVITY_M_S2

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

MSG = mavlink.MAVLink_message
NAN = float("nan")
# REQUEST_DATA_STREAM groups (ArduPilot GCS_Mavlink.cpp STREAM_*), by MAV_DATA_STREAM id.
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (1, 24, 62, 162, 87, 241),
    mavlink.MAV_DATA_STREAM_POSITION: (33, 32),
    mavlink.MAV_DATA_STREAM_EXTRA1: (30, 164),
    mavlink.MAV_DATA_STREAM_EXTRA2: (74,),
    mavlink.MAV_DATA_STREAM_EXTRA3: (2, 147, 285, 193, 241, 168),
}
# SRn_* parameter (serial port n's channel) → the MAV_DATA_STREAM group it sets
SR_PORTS = 3  # SERIAL0..2: the SITL's TCP ports 5760/5762/5763 (ArduPilot has SR0..SR6)
SR_GROUPS: dict[str, int] = {
    f"SR{n}_{g}": sid
    for n in range(SR_PORTS)
    for g, sid in (
        ("EXT_STAT", mavlink.MAV_DATA_STREAM_EXTENDED_STATUS),
        ("POSITION", mavlink.MAV_DATA_STREAM_POSITION),
        ("EXTRA1", mavlink.MAV_DATA_STREAM_EXTRA1),
        ("EXTRA2", mavlink.MAV_DATA_STREAM_EXTRA2),
        ("EXTRA3", mavlink.MAV_DATA_STREAM_EXTRA3),
    )
}
VERSION = (4, 5, 7)  # ArduCopter version reported in AUTOPILOT_VERSION
# SYS_STATUS sensor bits: gyro, accel, mag, baro, GPS, motor outputs, AHRS, battery, prearm
SENSORS = 0x1 | 0x2 | 0x4 | 0x8 | 0x20 | 0x8000 | 0x200000 | 0x2000000 | 0x10000000
GEOFENCE = 0x100000  # present always; enabled with FENCE_ENABLE; healthy unless breached


class Streams:
    """Message intervals (s) and when each is next due, on the vehicle's clock."""

    def __init__(self) -> None:
        self.intervals_s: dict[int, float] = {0: 1.0}
        self._next_s: dict[int, float] = {0: 0.0}

    def set(self, mid: int, interval_s: float, now_s: float) -> None:
        """Set ``mid``'s interval; ≤ 0 stops it."""
        if interval_s <= 0:
            self.intervals_s.pop(mid, None)
            return
        self.intervals_s[mid] = max(interval_s, 0.002)
        self._next_s[mid] = now_s

    def due(self, now_s: float) -> list[int]:
        """Message ids due at ``now_s`` (and schedule their next time)."""
        out = []
        for mid, interval in self.intervals_s.items():
            nxt = self._next_s.get(mid, 0.0)
            if now_s + 1e-9 >= nxt:
                out.append(mid)
                nxt += interval
                self._next_s[mid] = nxt if nxt > now_s else now_s + interval
        return out


def heartbeat(v: SimVehicle) -> MSG:
    base = (
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    )
    if v.mode in M.POSITION_CONTROLLED:
        base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    if v.armed:
        base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    if v.failsafe.any_active():
        status = mavlink.MAV_STATE_CRITICAL
    elif v.armed and not v.body.on_ground:
        status = mavlink.MAV_STATE_ACTIVE
    else:
        status = mavlink.MAV_STATE_STANDBY
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, v.mode, status, 3
    )


def global_position_int(v: SimVehicle) -> MSG:
    pos, vel, att = v.estimate()
    lat, lon, alt = v.geodetic(pos)
    hdg = int(math.degrees(att[2]) % 360 * 100)
    return mavlink.MAVLink_global_position_int_message(
        v.time_boot_ms,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        int(round(-pos[2] * 1000)),
        int(round(vel[0] * 100)),
        int(round(vel[1] * 100)),
        int(round(vel[2] * 100)),
        hdg,
    )


def local_position_ned(v: SimVehicle) -> MSG | None:
    if not v.sensors.has_position:
        return None  # ArduPilot sends no local position without an estimate
    pos, vel, _ = v.estimate()
    return mavlink.MAVLink_local_position_ned_message(
        v.time_boot_ms,
        float(pos[0]),
        float(pos[1]),
        float(pos[2]),
        float(vel[0]),
        float(vel[1]),
        float(vel[2]),
    )


def attitude(v: SimVehicle) -> MSG:
    _, _, att = v.estimate()
    s = v.body.state
    return mavlink.MAVLink_attitude_message(
        v.time_boot_ms, att[0], att[1], att[2], 0.0, 0.0, s.yaw_rate_rad_s
    )


def attitude_quaternion(v: SimVehicle) -> MSG:
    _, _, att = v.estimate()
    q = quat_from_R(R_NB_from_euler(*att))
    return mavlink.MAVLink_attitude_quaternion_message(
        v.time_boot_ms, *(float(x) for x in q), 0.0, 0.0, v.body.state.yaw_rate_rad_s, [0.0] * 4
    )


def gps_raw_int(v: SimVehicle) -> MSG:
    sn = v.sensors
    gp = sn.gps_pos_ned_m if sn.gps_pos_ned_m is not None else v.body.state.pos_ned_m
    lat, lon, alt = v.geodetic(gp)
    gv = sn.gps_vel_ned_m_s
    fix = sn.fix_type
    sigma = max(v.params["SIM_GPS1_NOISE"], 0.05)
    h_acc = int(sigma * 1000)  # mm: one sigma of the fix (the estimate follows it)
    sats = int(v.params["SIM_GPS1_NUMSATS"]) if fix >= 3 else 0
    return mavlink.MAVLink_gps_raw_int_message(
        int(v.t_s * 1e6),
        fix,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        121 if fix >= 3 else 9999,
        200 if fix >= 3 else 9999,
        int(math.hypot(gv[0], gv[1]) * 100),
        int(math.degrees(math.atan2(gv[1], gv[0])) % 360 * 100),
        sats,
        int(round(alt * 1000)),
        h_acc,
        int(h_acc * 1.5),
        300,
        1000,
        0,
    )


def sys_status(v: SimVehicle) -> MSG:
    health = SENSORS
    if v.sensors.fix_type < 3:
        health &= ~0x20
    if not v.prearm_ok():
        health &= ~0x10000000
    if v.failsafe.battery_level > 0:
        health &= ~0x2000000
    present = enabled = SENSORS | GEOFENCE
    if not v.params["FENCE_ENABLE"]:
        enabled &= ~GEOFENCE
    if not v.failsafe.fence_breach:
        health |= GEOFENCE
    return mavlink.MAVLink_sys_status_message(
        present,
        enabled,
        health,
        200,
        int(v.sensors.voltage_v * 1000),
        int(v.sensors.current_a * 100),
        v.sensors.remaining_pct,
        0,
        0,
        0,
        0,
        0,
        0,
    )


def extended_sys_state(v: SimVehicle) -> MSG:
    if v.body.on_ground:
        landed = mavlink.MAV_LANDED_STATE_ON_GROUND
    elif v.mode == M.LAND:
        landed = mavlink.MAV_LANDED_STATE_LANDING
    elif v.taking_off:  # GCS_MAVLINK_Copter::landed_state(): flightmode->is_taking_off()
        landed = mavlink.MAV_LANDED_STATE_TAKEOFF
    else:
        landed = mavlink.MAV_LANDED_STATE_IN_AIR
    return mavlink.MAVLink_extended_sys_state_message(0, landed)


def home_position(v: SimVehicle) -> MSG:
    h = v.home
    return mavlink.MAVLink_home_position_message(
        int(round(h.lat_deg * 1e7)),
        int(round(h.lon_deg * 1e7)),
        int(round(h.alt_amsl_m * 1000)),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        int(v.t_s * 1e6),
    )


def gimbal_status(v: SimVehicle) -> MSG | None:
    if not v.has_mount:
        return None  # AP_Mount has no backend: nothing to report (MNT1_TYPE 0)
    g = v.gimbal
    q = quat_from_R(R_NB_from_euler(g.roll_rad, g.pitch_rad, g.yaw_rad))
    flags = 4 | 8 | 32  # ROLL_LOCK | PITCH_LOCK | YAW_IN_VEHICLE_FRAME
    return mavlink.MAVLink_gimbal_device_attitude_status_message(
        0, 0, v.time_boot_ms, flags, [float(x) for x in q], NAN, NAN, NAN, 0, 0.0, 0.0, 0
    )


def _true_imu(v: SimVehicle) -> tuple[np.ndarray, tuple[float, float, float]]:
    """True specific force (body FRD, m/s², −g·z at rest) and body rates (rad/s).

    The airframe model keeps no roll/pitch rates, so the body rates are those of the yaw
    rate alone (SIM::convert_body_frame with zero roll and pitch rates).
    """
    s = v.body.state
    R_NB = R_NB_from_euler(s.roll_rad, s.pitch_rad, s.yaw_rad)
    f_b = R_NB.T @ (np.asarray(s.acc_ned_m_s2, float) - np.array([0.0, 0.0, GRAVITY_M_S2]))
    r = s.yaw_rate_rad_s
    gyro = (
        -r * math.sin(s.pitch_rad),
        math.sin(s.roll_rad) * r * math.cos(s.pitch_rad),
        math.cos(s.roll_rad) * math.cos(s.pitch_rad) * r,
    )
    return f_b, gyro


def simstate(v: SimVehicle) -> MSG:
    """SIMSTATE (ardupilotmega 164): true attitude, IMU and position, no altitude."""
    s = v.body.state
    lat, lon, _ = v.geodetic(s.pos_ned_m)
    f_b, gyro = _true_imu(v)
    yaw = (s.yaw_rad + math.pi) % (2 * math.pi) - math.pi  # ±180° as ArduPilot's DCM
    return mavlink.MAVLink_simstate_message(
        s.roll_rad,
        s.pitch_rad,
        yaw,
        float(f_b[0]),
        float(f_b[1]),
        float(f_b[2]),
        *gyro,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
    )


def sim_state(v: SimVehicle) -> MSG:
    """SIM_STATE (common 108): the full true state, with altitude AMSL and NED velocity."""
    s = v.body.state
    lat, lon, alt = v.geodetic(s.pos_ned_m)
    f_b, gyro = _true_imu(v)
    yaw = (s.yaw_rad + math.pi) % (2 * math.pi) - math.pi
    q = quat_from_R(R_NB_from_euler(s.roll_rad, s.pitch_rad, yaw))
    vel = s.vel_ned_m_s
    return mavlink.MAVLink_sim_state_message(
        *(float(x) for x in q),
        s.roll_rad,
        s.pitch_rad,
        yaw,
        float(f_b[0]),
        float(f_b[1]),
        float(f_b[2]),
        *gyro,
        lat,
        lon,
        alt,
        0.0,
        0.0,
        float(vel[0]),
        float(vel[1]),
        float(vel[2]),
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
    )


def vfr_hud(v: SimVehicle) -> MSG:
    pos, vel, att = v.estimate()
    spd = math.hypot(vel[0], vel[1])
    _, _, alt = v.geodetic(pos)
    thr = 50 if v.armed and not v.body.on_ground else 0
    return mavlink.MAVLink_vfr_hud_message(
        spd, spd, int(math.degrees(att[2]) % 360), thr, alt, -vel[2]
    )


def system_time(v: SimVehicle) -> MSG:
    return mavlink.MAVLink_system_time_message(0, v.time_boot_ms)


def autopilot_version(v: SimVehicle) -> MSG:
    R = mavlink
    caps = (
        R.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | R.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | R.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | R.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | R.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | R.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | R.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | R.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | R.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    )
    major, minor, patch = VERSION
    ver = (major << 24) | (minor << 16) | (patch << 8) | 255  # FIRMWARE_VERSION_TYPE_OFFICIAL
    return R.MAVLink_autopilot_version_message(
        caps, ver, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x1209, 0x5740, 1, [0] * 18
    )


def nav_controller_output(v: SimVehicle) -> MSG:
    s = v.body.state
    t = v.target.pos_ned_m
    dist = 0 if t is None else int(math.hypot(t[0] - s.pos_ned_m[0], t[1] - s.pos_ned_m[1]))
    alt_err = 0.0 if t is None else float(s.pos_ned_m[2] - t[2])
    brg = (
        0
        if t is None
        else int(math.degrees(math.atan2(t[1] - s.pos_ned_m[1], t[0] - s.pos_ned_m[0])))
    )
    return mavlink.MAVLink_nav_controller_output_message(
        math.degrees(s.roll_rad),
        math.degrees(s.pitch_rad),
        int(math.degrees(s.yaw_rad)),
        brg,
        min(dist, 65535),
        alt_err,
        0.0,
        0.0,
    )


def position_target_global_int(v: SimVehicle) -> MSG | None:
    t = v.target.pos_ned_m
    if v.mode != M.GUIDED or t is None:
        return None
    lat, lon, _ = v.geodetic(t)
    return mavlink.MAVLink_position_target_global_int_message(
        v.time_boot_ms,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        0xFF8,
        int(lat * 1e7),
        int(lon * 1e7),
        float(-t[2]),
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    )


def fence_status(v: SimVehicle) -> MSG | None:
    if not v.params["FENCE_ENABLE"]:
        return None
    f = v.failsafe
    return mavlink.MAVLink_fence_status_message(
        1 if f.fence_breach else 0,
        f.fence_breach_count,
        f.fence_breach_type,
        int(f.fence_breach_t_s * 1000),
        0,
    )


def battery_status(v: SimVehicle) -> MSG:
    sn = v.sensors
    cell = min(int(sn.voltage_v * 1000 / 3), 65534)
    return mavlink.MAVLink_battery_status_message(
        0,
        mavlink.MAV_BATTERY_FUNCTION_UNKNOWN,
        mavlink.MAV_BATTERY_TYPE_LIPO,
        32767,
        [cell, cell, cell] + [65535] * 7,
        int(sn.current_a * 100),
        int(sn.consumed_mah),
        -1,
        sn.remaining_pct,
    )


def ekf_status_report(v: SimVehicle) -> MSG:
    sn = v.sensors
    flags = 0
    if sn.est_valid:
        flags = 1 | 2 | 4 | 8 | 16 | 32 | 128 | 256 | 512
    if sn.glitching:
        flags |= 32768
    return mavlink.MAVLink_ekf_status_report_message(
        flags, sn.vel_var, sn.pos_var, sn.hgt_var, 0.05, 0.0, 0.0
    )


def vibration(v: SimVehicle) -> MSG:
    return mavlink.MAVLink_vibration_message(int(v.t_s * 1e6), 0.5, 0.5, 0.5, 0, 0, 0)


def wind(v: SimVehicle) -> MSG:
    w = v.sensors.wind_ned_m_s
    spd = math.hypot(w[0], w[1])
    frm = math.degrees(math.atan2(-w[1], -w[0])) % 360  # direction the wind comes from
    return mavlink.MAVLink_wind_message(frm, spd, -float(w[2]))


ENCODERS: dict[int, Callable[[SimVehicle], MSG | None]] = {
    0: heartbeat,
    1: sys_status,
    2: system_time,
    24: gps_raw_int,
    30: attitude,
    31: attitude_quaternion,
    32: local_position_ned,
    33: global_position_int,
    62: nav_controller_output,
    74: vfr_hud,
    87: position_target_global_int,
    108: sim_state,
    147: battery_status,
    148: autopilot_version,
    162: fence_status,
    164: simstate,
    168: wind,
    193: ekf_status_report,
    241: vibration,
    242: home_position,
    245: extended_sys_state,
    285: gimbal_status,
}
DEFAULT_INTERVAL_S: dict[int, float] = {0: 1.0}
