"""A simulated ArduPilot Copter that speaks MAVLink bytes (see shared/ARDUPILOT.md).

The vehicle is a byte-in/byte-out object: :meth:`SimVehicle.receive` takes whatever
arrived on its radio, :meth:`SimVehicle.step` advances physics and autopilot by ``dt``,
and :meth:`SimVehicle.drain` returns the bytes it sent. The same object runs lockstep
inside ``chasecam sim`` (an in-memory byte pipe) and behind real sockets.

Implemented here: identity and heartbeat, SET_MESSAGE_INTERVAL / REQUEST_MESSAGE /
REQUEST_DATA_STREAM, the telemetry the companion needs, arming with a GPS pre-arm check,
modes STABILIZE, GUIDED, LOITER, RTL, LAND, BRAKE, NAV_TAKEOFF, GUIDED position/velocity
targets with type_mask dispatch and GUID_TIMEOUT, CONDITION_YAW, and the gimbal via
DO_GIMBAL_MANAGER_PITCHYAW and DO_MOUNT_CONTROL. Malformed input is dropped, never raised.

Sensors: the published position is the truth plus a GPS error that wanders as a first-order
Gauss–Markov process (σ = SIM_GPS1_NOISE, τ = 20 s) and a 1 σ ≈ 0.2° attitude error, so
the companion never sees the truth.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.geometry import R_NB_from_euler, quat_from_R
from chasecam.msgs.truth import SetpointReceived
from chasecam.sim.vehicle import modes as M
from chasecam.sim.vehicle.dynamics import Multirotor, Target
from chasecam.sim.vehicle.gimbal import Gimbal
from chasecam.sim.vehicle.params import merged

GPS_TAU_S = 20.0
ATT_NOISE_RAD = math.radians(0.2)

# REQUEST_DATA_STREAM groups (ArduPilot GCS_Mavlink.cpp), by MAV_DATA_STREAM id.
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (1, 24, 62),
    mavlink.MAV_DATA_STREAM_POSITION: (33, 32),
    mavlink.MAV_DATA_STREAM_EXTRA1: (30,),
    mavlink.MAV_DATA_STREAM_EXTRA2: (74,),
    mavlink.MAV_DATA_STREAM_EXTRA3: (2, 285, 245),
}


@dataclass(frozen=True)
class Home:
    """Home position: geodetic (WGS84) and heading."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    heading_deg: float = 0.0


class _Sink:
    """File-like object pymavlink writes packed bytes into."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, data: bytes) -> None:
        self.buf.extend(data)


class SimVehicle:
    """Simulated Copter: autopilot modes, MAVLink server, sensors, airframe and gimbal.

    Parameters
    ----------
    home : Home
        Where the vehicle boots; the origin of local NED.
    rng : numpy.random.Generator
        Source of all sensor noise.
    params : dict, optional
        Parameter overrides (ArduPilot names and units).
    on_setpoint : callable, optional
        Called with a :class:`SetpointReceived` for every guided target decoded (truth for
        the scorer; the companion never sees it).
    """

    def __init__(
        self,
        home: Home,
        rng: np.random.Generator,
        params: dict[str, float] | None = None,
        on_setpoint: Callable[[SetpointReceived], None] | None = None,
    ) -> None:
        self.home = home
        self.rng = rng
        self.params = merged(params)
        self.sysid = int(self.params["SYSID_THISMAV"])
        self._sink = _Sink()
        self.mav = mavlink.MAVLink(self._sink, srcSystem=self.sysid, srcComponent=1)
        self.mav.robust_parsing = True
        self.rx = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
        self.rx.robust_parsing = True
        self.body = Multirotor(self.params)
        self.body.state.yaw_rad = math.radians(home.heading_deg)
        self.gimbal = Gimbal(self.params)
        self.t_s = 0.0
        self.mode = M.STABILIZE
        self.armed = False
        self.target = Target()
        self.target_t_s = 0.0
        self.target_expires = False
        self.armed_t_s = 0.0
        self.on_setpoint = on_setpoint
        self.intervals_s: dict[int, float] = {0: 1.0}
        self._next_s: dict[int, float] = {0: 0.0}
        self.gps_err_ned_m = np.zeros(3)
        self.att_err_rad = np.zeros(3)
        self.battery_v = self.params["SIM_BATT_VOLTAGE"]
        self.rx_bad = 0
        self.rx_count = 0
        self.statustexts: list[str] = []
        self._sensor_t_s = 0.0

    # ------------------------------------------------------------------ wire
    def drain(self) -> bytes:
        """Bytes the vehicle sent since the last call."""
        out = bytes(self._sink.buf)
        self._sink.buf.clear()
        return out

    def receive(self, data: bytes) -> None:
        """Feed bytes that arrived on the vehicle's link; bad packets are dropped."""
        try:
            msgs = self.rx.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a parser fault must never stop the vehicle
            self.rx_bad += 1
            return
        for msg in msgs:
            self.rx_count += 1
            if msg.get_type() == "BAD_DATA":
                self.rx_bad += 1
                continue
            try:
                self._handle(msg)
            except Exception:  # noqa: BLE001 - hostile field values: ignore the packet
                self.rx_bad += 1

    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Pack and queue one message from the autopilot (compid 1)."""
        self.mav.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        """Send a STATUSTEXT (≤ 50 characters), as ArduPilot's gcs().send_text."""
        self.statustexts.append(text)
        self.send(mavlink.MAVLink_statustext_message(severity, text[:50].encode()))

    def _ack(self, msg: mavlink.MAVLink_message, command: int, result: int) -> None:
        self.send(
            mavlink.MAVLink_command_ack_message(
                command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )

    def _handle(self, msg: mavlink.MAVLink_message) -> None:
        t = msg.get_type()
        tgt = getattr(msg, "target_system", None)
        if tgt is not None and tgt not in (0, self.sysid):
            return
        if t == "COMMAND_LONG":
            self._command(
                msg,
                msg.command,
                [
                    msg.param1,
                    msg.param2,
                    msg.param3,
                    msg.param4,
                    msg.param5,
                    msg.param6,
                    msg.param7,
                ],
            )
        elif t == "COMMAND_INT":
            self._command(
                msg,
                msg.command,
                [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z],
            )
        elif t == "SET_POSITION_TARGET_GLOBAL_INT":
            self._position_target(msg, glob=True)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            self._position_target(msg, glob=False)
        elif t == "SET_MODE":
            if msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self.set_mode(int(msg.custom_mode))
        elif t == "REQUEST_DATA_STREAM":
            rate = float(msg.req_message_rate)
            ids = STREAM_GROUPS.get(msg.req_stream_id, ())
            if msg.req_stream_id == mavlink.MAV_DATA_STREAM_ALL:
                ids = tuple(i for g in STREAM_GROUPS.values() for i in g)
            for mid in ids:
                self._set_interval(mid, 1.0 / rate if (msg.start_stop and rate > 0) else -1.0)

    # -------------------------------------------------------------- commands
    def _command(self, msg: mavlink.MAVLink_message, cmd: int, p: list[float]) -> None:
        R = mavlink
        if cmd == R.MAV_CMD_COMPONENT_ARM_DISARM:
            self._ack(msg, cmd, self._arm_disarm(p[0], p[1]))
        elif cmd == R.MAV_CMD_DO_SET_MODE:
            if not int(p[0]) & R.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self._ack(msg, cmd, R.MAV_RESULT_DENIED)
            else:
                ok = self.set_mode(int(p[1]))
                self._ack(msg, cmd, R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_FAILED)
        elif cmd == R.MAV_CMD_NAV_TAKEOFF:
            self._ack(msg, cmd, self._takeoff(p[6]))
        elif cmd == R.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            ok = self.set_mode(M.RTL)
            self._ack(msg, cmd, R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_FAILED)
        elif cmd == R.MAV_CMD_NAV_LAND:
            ok = self.set_mode(M.LAND)
            self._ack(msg, cmd, R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_FAILED)
        elif cmd == R.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW:
            self._ack(msg, cmd, self.gimbal.command_pitchyaw(p[0], p[1], p[2], p[3]))
        elif cmd == R.MAV_CMD_DO_MOUNT_CONTROL:
            if int(p[6]) == R.MAV_MOUNT_MODE_MAVLINK_TARGETING:
                self._ack(msg, cmd, self.gimbal.command_pitchyaw(p[0], p[2], math.nan, math.nan))
            else:
                self._ack(msg, cmd, R.MAV_RESULT_ACCEPTED)
        elif cmd == R.MAV_CMD_SET_MESSAGE_INTERVAL:
            self._ack(msg, cmd, self._message_interval(p[0], p[1], p[2]))
        elif cmd == R.MAV_CMD_REQUEST_MESSAGE:
            sent = self._send_one(int(p[0]))
            self._ack(msg, cmd, R.MAV_RESULT_ACCEPTED if sent else R.MAV_RESULT_FAILED)
        elif cmd == R.MAV_CMD_CONDITION_YAW:
            self._ack(msg, cmd, self._condition_yaw(p[0], p[2], p[3]))
        elif cmd == R.MAV_CMD_DO_CHANGE_SPEED:
            if not (p[1] > 0 and math.isfinite(p[1])):
                self._ack(msg, cmd, R.MAV_RESULT_DENIED)
            else:
                key = {
                    0: "WPNAV_SPEED",
                    1: "WPNAV_SPEED",
                    2: "WPNAV_SPEED_UP",
                    3: "WPNAV_SPEED_DN",
                }.get(int(p[0]))
                if key is None:
                    self._ack(msg, cmd, R.MAV_RESULT_DENIED)
                else:
                    self.params[key] = p[1] * 100.0
                    self._ack(msg, cmd, R.MAV_RESULT_ACCEPTED)
        else:
            self._ack(msg, cmd, R.MAV_RESULT_UNSUPPORTED)

    def _arm_disarm(self, p1: float, p2: float) -> int:
        R = mavlink
        if p1 == 1.0:
            if self.armed:
                return R.MAV_RESULT_ACCEPTED
            if self.params["SIM_GPS1_ENABLE"] == 0:
                self.statustext(R.MAV_SEVERITY_CRITICAL, "PreArm: GPS 1: Bad fix")
                return R.MAV_RESULT_FAILED
            if self.mode not in M.ARMABLE:
                self.statustext(R.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
                return R.MAV_RESULT_FAILED
            self.armed = True
            self.armed_t_s = self.t_s
            self.hold_here()
            return R.MAV_RESULT_ACCEPTED
        if p1 == 0.0:
            if not self.armed:
                return R.MAV_RESULT_ACCEPTED
            if not self.body.on_ground and int(p2) != 21196:
                return R.MAV_RESULT_FAILED
            self.armed = False
            return R.MAV_RESULT_ACCEPTED
        return R.MAV_RESULT_DENIED

    def _takeoff(self, alt_m: float) -> int:
        R = mavlink
        if not (self.mode == M.GUIDED and self.armed and self.body.on_ground):
            return R.MAV_RESULT_FAILED
        if not (math.isfinite(alt_m) and 0.0 < alt_m < 1000.0):
            return R.MAV_RESULT_DENIED
        pos = self.body.state.pos_ned_m
        self.target = Target(pos_ned_m=np.array([pos[0], pos[1], -alt_m]))
        self.target_expires = False
        self.body.on_ground = False
        self.body.state.pos_ned_m = pos + np.array([0.0, 0.0, -0.06])
        return R.MAV_RESULT_ACCEPTED

    def _condition_yaw(self, angle_deg: float, direction: float, relative: float) -> int:
        if self.mode != M.GUIDED or not math.isfinite(angle_deg):
            return mavlink.MAV_RESULT_FAILED
        yaw = math.radians(angle_deg)
        if relative:
            yaw = self.body.state.yaw_rad + (yaw if direction >= 0 else -yaw)
        self.target.yaw_rad = yaw
        self.target.yaw_rate_rad_s = None
        return mavlink.MAV_RESULT_ACCEPTED

    def set_mode(self, mode: int) -> bool:
        """Change flight mode as ArduPilot would; False when the mode is refused."""
        if mode not in M.NAMES:
            return False
        if mode in M.NEEDS_POSITION and self.params["SIM_GPS1_ENABLE"] == 0:
            return False
        self.mode = mode
        self.target_expires = False
        if mode in (M.GUIDED, M.LOITER, M.BRAKE):
            self.hold_here()
        return True

    def hold_here(self) -> None:
        """Hold the current position and heading (brake to a stop)."""
        s = self.body.state
        self.target = Target(pos_ned_m=s.pos_ned_m.copy(), yaw_rad=s.yaw_rad)
        self.target_expires = False

    def _message_interval(self, msgid: float, interval_us: float, p3: float) -> int:
        R = mavlink
        if p3 != 0 or not math.isfinite(interval_us) or not math.isfinite(msgid):
            return R.MAV_RESULT_DENIED
        mid = int(msgid)
        if mid not in _ENCODERS:
            return R.MAV_RESULT_DENIED
        if interval_us < -1:
            return R.MAV_RESULT_DENIED
        self._set_interval(
            mid,
            -1.0
            if interval_us == -1
            else (_DEFAULT_INTERVAL_S.get(mid, -1.0) if interval_us == 0 else interval_us * 1e-6),
        )
        return R.MAV_RESULT_ACCEPTED

    def _set_interval(self, mid: int, interval_s: float) -> None:
        if interval_s <= 0:
            self.intervals_s.pop(mid, None)
            return
        self.intervals_s[mid] = max(interval_s, 0.002)
        self._next_s[mid] = self.t_s

    # -------------------------------------------------------------- targets
    def _position_target(self, msg: mavlink.MAVLink_message, glob: bool) -> None:
        mask = int(msg.type_mask)
        use_pos = (mask & 0b111) == 0
        use_vel = (mask & 0b111000) == 0
        use_acc = (mask & 0b111000000) == 0
        vel = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        pos: np.ndarray | None = None
        fields = [msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz, msg.yaw, msg.yaw_rate]
        if glob:
            fields += [msg.alt]
            if use_pos and math.isfinite(msg.alt):
                pos = self._global_to_ned(
                    msg.lat_int * 1e-7, msg.lon_int * 1e-7, msg.alt, int(msg.coordinate_frame)
                )
        else:
            fields += [msg.x, msg.y, msg.z]
            if use_pos and math.isfinite(msg.x + msg.y + msg.z):
                pos = self._local_to_ned(np.array([msg.x, msg.y, msg.z]), int(msg.coordinate_frame))
        finite = all(math.isfinite(float(f)) for f in fields)
        if self.on_setpoint is not None:
            self.on_setpoint(SetpointReceived(self.t_s, msg.get_type(), finite, pos))
        if self.mode != M.GUIDED:
            return  # silently ignored outside GUIDED
        yaw = None if mask & 1024 else float(msg.yaw)
        yaw_rate = None if mask & 2048 else float(msg.yaw_rate)
        if (yaw is not None and not math.isfinite(yaw)) or (
            yaw_rate is not None and not math.isfinite(yaw_rate)
        ):
            yaw, yaw_rate = None, None
        if mask & 512 or (use_pos and pos is None and not use_vel):
            self.hold_here()
            return
        vel_bad = not np.all(np.isfinite(vel)) or np.any(np.abs(vel) > 1000.0)
        if use_vel and vel_bad:
            self.hold_here()
            return
        if use_pos and pos is not None and self._outside_fence(pos):
            return  # ArduPilot rejects position targets outside the fence
        hold_yaw = self.body.state.yaw_rad if yaw is None and yaw_rate is None else None
        if use_pos and pos is not None:
            self.target = Target(
                pos, vel if use_vel else None, yaw if yaw is not None else hold_yaw, yaw_rate
            )
            self.target_expires = use_vel
        elif use_vel or use_acc:
            self.target = Target(
                None,
                vel if use_vel else np.zeros(3),
                yaw if yaw is not None else hold_yaw,
                yaw_rate,
            )
            self.target_expires = True
        else:
            self.hold_here()
            return
        self.target_t_s = self.t_s

    def _global_to_ned(self, lat: float, lon: float, alt: float, frame: int) -> np.ndarray | None:
        h = self.home
        if frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT):
            alt_amsl = alt
        elif frame in (
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
            mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        ):
            alt_amsl = alt + h.alt_amsl_m
        else:
            return None
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            return None
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt_amsl, h.lat_deg, h.lon_deg, h.alt_amsl_m)
        return np.array([n, e, d], dtype=float)

    def _local_to_ned(self, xyz: np.ndarray, frame: int) -> np.ndarray | None:
        s = self.body.state
        if frame == mavlink.MAV_FRAME_LOCAL_NED:
            return xyz
        if frame == mavlink.MAV_FRAME_LOCAL_OFFSET_NED:
            return s.pos_ned_m + xyz
        if frame in (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED):
            c, sn = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
            rot = np.array([c * xyz[0] - sn * xyz[1], sn * xyz[0] + c * xyz[1], xyz[2]])
            return s.pos_ned_m + rot
        return None

    def _outside_fence(self, pos: np.ndarray) -> bool:
        p = self.params
        if not p["FENCE_ENABLE"]:
            return False
        ftype = int(p["FENCE_TYPE"])
        if ftype & 1 and -pos[2] > p["FENCE_ALT_MAX"]:
            return True
        return bool(ftype & 2 and math.hypot(pos[0], pos[1]) > p["FENCE_RADIUS"])

    # ------------------------------------------------------------- dynamics
    def step(self, dt_s: float) -> None:
        """Advance autopilot, airframe, gimbal, sensors and telemetry by ``dt_s``."""
        self.t_s += dt_s
        self._mode_logic()
        wind = self._wind()
        target = self.target if self.armed else Target()
        if not self.armed:
            self.body.on_ground = self.body.state.pos_ned_m[2] >= -0.05 or self.body.on_ground
        self.body.step(target, dt_s, wind)
        self.gimbal.step(dt_s)
        self._sensors(dt_s)
        self._telemetry()

    def _wind(self) -> np.ndarray:
        spd = self.params["SIM_WIND_SPD"]
        frm = math.radians(self.params["SIM_WIND_DIR"])
        return np.array([-spd * math.cos(frm), -spd * math.sin(frm), 0.0])

    def _mode_logic(self) -> None:
        s = self.body.state
        if (
            self.armed
            and self.body.on_ground
            and self.mode in (M.LAND, M.RTL)
            and (self.t_s - self.armed_t_s > 1.0)
        ):
            self.armed = False
            return
        if (
            self.armed
            and self.body.on_ground
            and self.target.pos_ned_m is not None
            and self.target.pos_ned_m[2] > -0.5
            and self.t_s - self.armed_t_s > self.params["DISARM_DELAY"]
        ):
            self.armed = False  # auto-disarm on the ground, as DISARM_DELAY
            return
        if (
            self.mode == M.GUIDED
            and self.target_expires
            and (self.t_s - self.target_t_s > self.params["GUID_TIMEOUT"])
        ):
            self.target = Target(None, np.zeros(3), s.yaw_rad, None)
            self.target_expires = False
        elif self.mode == M.LAND:
            speed = self.params["LAND_SPEED"] / 100.0
            xy = self.target.pos_ned_m if self.target.pos_ned_m is not None else s.pos_ned_m
            self.target = Target(None, np.array([0.0, 0.0, speed]), s.yaw_rad)
            self.target.vel_ned_m_s = np.array(
                [0.5 * (xy[0] - s.pos_ned_m[0]), 0.5 * (xy[1] - s.pos_ned_m[1]), speed]
            )
        elif self.mode == M.RTL:
            rtl_alt = max(self.params["RTL_ALT"] / 100.0, -s.pos_ned_m[2])
            if math.hypot(s.pos_ned_m[0], s.pos_ned_m[1]) > 1.0:
                self.target = Target(np.array([0.0, 0.0, -rtl_alt]), None, None)
            else:
                self.mode = M.LAND
                self.target = Target(np.array([0.0, 0.0, s.pos_ned_m[2]]))

    def _sensors(self, dt_s: float) -> None:
        # First-order Gauss–Markov GPS error: stationary σ = SIM_GPS1_NOISE.
        sigma = self.params["SIM_GPS1_NOISE"]
        a = math.exp(-dt_s / GPS_TAU_S)
        self.gps_err_ned_m = a * self.gps_err_ned_m + sigma * math.sqrt(1 - a * a) * (
            self.rng.standard_normal(3) * np.array([1.0, 1.0, 1.5])
        )
        b = math.exp(-dt_s / 2.0)
        self.att_err_rad = b * self.att_err_rad + ATT_NOISE_RAD * math.sqrt(1 - b * b) * (
            self.rng.standard_normal(3)
        )
        if self.armed and not self.body.on_ground:
            self.battery_v = max(9.0, self.battery_v - 0.0015 * dt_s)

    def estimate(self) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
        """What the autopilot's EKF publishes: (pos NED, vel NED, (roll, pitch, yaw))."""
        s = self.body.state
        pos = s.pos_ned_m + self.gps_err_ned_m
        att = (
            s.roll_rad + self.att_err_rad[0],
            s.pitch_rad + self.att_err_rad[1],
            s.yaw_rad + self.att_err_rad[2],
        )
        return pos, s.vel_ned_m_s.copy(), att

    # ------------------------------------------------------------ telemetry
    def _telemetry(self) -> None:
        for mid, interval in list(self.intervals_s.items()):
            if self.t_s + 1e-9 >= self._next_s.get(mid, 0.0):
                self._send_one(mid)
                nxt = self._next_s.get(mid, 0.0) + interval
                self._next_s[mid] = nxt if nxt > self.t_s else self.t_s + interval

    def _send_one(self, mid: int) -> bool:
        enc = _ENCODERS.get(mid)
        if enc is None:
            return False
        self.send(enc(self))
        return True

    @property
    def time_boot_ms(self) -> int:
        """Milliseconds since boot, as in MAVLink time_boot_ms fields."""
        return int(self.t_s * 1000.0)

    def geodetic(self, pos_ned: np.ndarray) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt AMSL m) of a local NED position."""
        h = self.home
        lat, lon, alt = pymap3d.ned2geodetic(
            pos_ned[0], pos_ned[1], pos_ned[2], h.lat_deg, h.lon_deg, h.alt_amsl_m
        )
        return float(lat), float(lon), float(alt)


def _heartbeat(v: SimVehicle) -> mavlink.MAVLink_message:
    base = (
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    )
    if v.mode in M.POSITION_CONTROLLED:
        base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    if v.armed:
        base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    status = (
        mavlink.MAV_STATE_ACTIVE
        if v.armed and not v.body.on_ground
        else (mavlink.MAV_STATE_STANDBY)
    )
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, v.mode, status, 3
    )


def _global_position_int(v: SimVehicle) -> mavlink.MAVLink_message:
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


def _local_position_ned(v: SimVehicle) -> mavlink.MAVLink_message:
    pos, vel, _ = v.estimate()
    return mavlink.MAVLink_local_position_ned_message(
        v.time_boot_ms, *map(float, pos), *map(float, vel)
    )


def _attitude(v: SimVehicle) -> mavlink.MAVLink_message:
    _, _, att = v.estimate()
    s = v.body.state
    return mavlink.MAVLink_attitude_message(
        v.time_boot_ms, att[0], att[1], att[2], 0.0, 0.0, s.yaw_rate_rad_s
    )


def _gps_raw_int(v: SimVehicle) -> mavlink.MAVLink_message:
    pos, vel, _ = v.estimate()
    lat, lon, alt = v.geodetic(pos)
    enabled = v.params["SIM_GPS1_ENABLE"] != 0
    sigma_mm = int(v.params["SIM_GPS1_NOISE"] * 1000)
    return mavlink.MAVLink_gps_raw_int_message(
        int(v.t_s * 1e6),
        3 if enabled else 0,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        80,
        120,
        int(math.hypot(vel[0], vel[1]) * 100),
        int(math.degrees(math.atan2(vel[1], vel[0])) % 360 * 100),
        14 if enabled else 0,
        0,
        sigma_mm,
        int(sigma_mm * 1.5),
        300,
        1000,
        0,
    )


def _sys_status(v: SimVehicle) -> mavlink.MAVLink_message:
    present = 0x1 | 0x2 | 0x4 | 0x8 | 0x20 | 0x10000000
    pct = int(max(0.0, min(100.0, (v.battery_v - 10.5) / (12.6 - 10.5) * 100)))
    return mavlink.MAVLink_sys_status_message(
        present, present, present, 200, int(v.battery_v * 1000), 1500, pct, 0, 0, 0, 0, 0, 0
    )


def _extended_sys_state(v: SimVehicle) -> mavlink.MAVLink_message:
    landed = (
        mavlink.MAV_LANDED_STATE_ON_GROUND if v.body.on_ground else mavlink.MAV_LANDED_STATE_IN_AIR
    )
    return mavlink.MAVLink_extended_sys_state_message(0, landed)


def _home_position(v: SimVehicle) -> mavlink.MAVLink_message:
    h = v.home
    q = [1.0, 0.0, 0.0, 0.0]
    return mavlink.MAVLink_home_position_message(
        int(round(h.lat_deg * 1e7)),
        int(round(h.lon_deg * 1e7)),
        int(round(h.alt_amsl_m * 1000)),
        0.0,
        0.0,
        0.0,
        q,
        0.0,
        0.0,
        0.0,
        int(v.t_s * 1e6),
    )


def _gimbal_status(v: SimVehicle) -> mavlink.MAVLink_message:
    g = v.gimbal
    q = quat_from_R(R_NB_from_euler(g.roll_rad, g.pitch_rad, g.yaw_rad))
    flags = 4 | 8 | 32  # ROLL_LOCK | PITCH_LOCK | YAW_IN_VEHICLE_FRAME
    nan = float("nan")
    return mavlink.MAVLink_gimbal_device_attitude_status_message(
        0, 0, v.time_boot_ms, flags, [float(x) for x in q], nan, nan, nan, 0, 0.0, 0.0, 0
    )


def _vfr_hud(v: SimVehicle) -> mavlink.MAVLink_message:
    pos, vel, att = v.estimate()
    spd = math.hypot(vel[0], vel[1])
    _, _, alt = v.geodetic(pos)
    return mavlink.MAVLink_vfr_hud_message(
        spd, spd, int(math.degrees(att[2]) % 360), 50 if v.armed else 0, alt, -vel[2]
    )


def _system_time(v: SimVehicle) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_system_time_message(0, v.time_boot_ms)


def _autopilot_version(v: SimVehicle) -> mavlink.MAVLink_message:
    caps = (
        mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    )
    ver = (4 << 24) | (5 << 16) | (7 << 8) | 255
    return mavlink.MAVLink_autopilot_version_message(
        caps, ver, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x1209, 0x5740, 1, [0] * 18
    )


_ENCODERS: dict[int, Callable[[SimVehicle], mavlink.MAVLink_message]] = {
    0: _heartbeat,
    1: _sys_status,
    2: _system_time,
    24: _gps_raw_int,
    30: _attitude,
    32: _local_position_ned,
    33: _global_position_int,
    74: _vfr_hud,
    148: _autopilot_version,
    242: _home_position,
    245: _extended_sys_state,
    285: _gimbal_status,
}
_DEFAULT_INTERVAL_S: dict[int, float] = {0: 1.0}
