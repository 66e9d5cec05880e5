"""The companion's end of MAVLink: the only code that imports pymavlink (DESIGN §4).

``MavLinkCore`` is byte-in/byte-out and clock-driven, so the same object runs over an
in-memory pipe in lockstep simulation and over a real socket or serial port (see
:mod:`chasecam.link.transport`). It identifies as an onboard computer (compid 191,
MAV_TYPE_ONBOARD_CONTROLLER), sends a heartbeat at 1 Hz, requests the streams it needs
with SET_MESSAGE_INTERVAL until each is acknowledged, turns telemetry into
VehicleState / GimbalState, and turns Setpoint / GimbalCommand / CommandRequest messages
into MAVLink with COMMAND_ACK handling and retries. Every outgoing field is checked:
nothing non-finite or out of range leaves.

EKF_STATUS_REPORT's flags and horizontal position variance ratio ride on VehicleState
(``ekf_flags``, ``ekf_pos_var``), so the supervisor can tell when the vehicle's position
is not to be trusted (GPS_GLITCHING, variance > 0.8).

The subject's phone (a beacon) is decoded by :mod:`chasecam.link.beacon`.

Live flight adds (all off by default in lockstep, where the link has no latency):

- ``target_sysid=0``: the autopilot is the first system whose HEARTBEAT comes from an
  autopilot (autopilot ≠ INVALID, not a ground station or another companion); the
  companion then takes that system id as its own.
- ``timesync=True``: TIMESYNC requests once a second; the reply with the shortest round
  trip maps the vehicle's boot time to pipeline time (``time_offset_s``), bounded by the
  earliest-arrival estimate (a message never arrives before it was sent). Without it the
  earliest-arrival estimate alone is used. The vehicle's own TIMESYNC requests are answered.
- ``allowed``: the command kinds the deployment config consents to. Anything else is
  refused here, before it reaches the wire ("not allowed by the deployment config").
- Telemetry that cannot be true (latitude beyond ±90°, NaN, time running backwards or
  jumping) is dropped and counted in ``rx_bad``; a vehicle whose boot time restarts for
  good (a reboot) is re-synchronised after ``REBOOT_SAMPLES`` consistent samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.geometry import R_from_quat, euler_from_R_NB
from chasecam.link.beacon import decode_beacon
from chasecam.link.camera_protocol import CAMERA_COMPID, CameraProtocol
from chasecam.msgs import (
    CommandRequest,
    CommandResult,
    Event,
    GimbalCommand,
    GimbalState,
    Setpoint,
    VehicleState,
)
from chasecam.msgs import topics as T

COMPANION_COMPID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
GUIDED = 4
# Streams the companion needs, as (msgid, interval s).
STREAMS: tuple[tuple[int, float], ...] = (
    (mavlink.MAVLINK_MSG_ID_ATTITUDE, 0.02),
    (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 0.04),
    (mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, 0.04),
    (mavlink.MAVLINK_MSG_ID_GPS_RAW_INT, 0.2),
    (mavlink.MAVLINK_MSG_ID_SYS_STATUS, 0.5),
    (mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 0.5),
    (mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT, 0.2),
)
RETRY_S = 1.0
MAX_TRIES = 5
TIMESYNC_PERIOD_S = 1.0
TIMESYNC_MAX_RTT_S = 0.2
TIME_JUMP_S = 0.5  # a sample whose clock offset moved this much at once is not believed
REBOOT_SAMPLES = 20
ALL_COMMANDS = frozenset({"set_mode", "arm", "disarm", "takeoff", "land", "rtl"})
NOT_AN_AUTOPILOT = (
    mavlink.MAV_TYPE_GCS,
    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    mavlink.MAV_TYPE_GIMBAL,
    mavlink.MAV_TYPE_CAMERA,
    mavlink.MAV_TYPE_ADSB,
)
ATT_SIGMA_RAD = math.radians(1.0)
GIMBAL_SIGMA_RAD = math.radians(1.0)


class _Sink:
    """File-like object pymavlink writes into: one packet per write."""

    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.packets.append(bytes(data))


@dataclass
class _Pending:
    kind: str
    msg: mavlink.MAVLink_message
    tries: int
    next_s: float
    on_done: Callable[[int | None], None] | None


class MavLinkCore:
    """Companion-side MAVLink protocol engine.

    Parameters
    ----------
    bus : Bus
        Where telemetry is published and setpoints/commands are read from.
    clock : Clock
        Pipeline time source.
    target_sysid : int
        The vehicle's system id (the companion shares it).
    beacon_sysid : int
        System id of the subject's phone; 0 any other system, −1 none.
    beacon_h_acc_m : float
        Horizontal accuracy assumed for fixes that report none, m (1σ).
    timesync : bool
        Map the vehicle's clock with TIMESYNC (live links).
    allowed : iterable of str, optional
        Command kinds that may be sent (default: all of :data:`ALL_COMMANDS`).
    signing_key : bytes, optional
        MAVLink2 signing key (32 bytes): outgoing packets are signed, unsigned or badly
        signed incoming ones dropped.
    """

    def __init__(
        self,
        bus: Bus,
        clock: Clock,
        target_sysid: int = 1,
        beacon_sysid: int = 0,
        beacon_h_acc_m: float = 5.0,
        timesync: bool = False,
        allowed: frozenset[str] | set[str] | None = None,
        signing_key: bytes | None = None,
    ) -> None:
        self.bus = bus
        self.beacon_sysid = beacon_sysid
        self.beacon_h_acc_m = beacon_h_acc_m
        self.beacon_fixes = 0
        self._ekf_flags = -1
        self._ekf_pos_var = 0.0
        self.clock = clock
        self.sysid = target_sysid
        self._sink = _Sink()
        self.mav = mavlink.MAVLink(
            self._sink, srcSystem=target_sysid, srcComponent=COMPANION_COMPID
        )
        self.rx = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
        self.rx.robust_parsing = True
        self.allowed = frozenset(ALL_COMMANDS if allowed is None else allowed)
        self.gimbal_protocol = "v2"  # v2, mount_control or none
        self.timesync = timesync
        self._ts_next_s = 0.0
        self._ts_sent: dict[int, float] = {}
        self._ts_best_rtt_s = math.inf
        self._ts_offset_s: float | None = None
        self.link_rtt_s: float | None = None
        self._jumps = 0
        if signing_key is not None:
            if len(signing_key) != 32:
                raise ValueError("MAVLink2 signing key must be 32 bytes")
            for m in (self.mav, self.rx):
                m.signing.secret_key = signing_key
                m.signing.link_id = 0
                m.signing.timestamp = 0
            self.mav.signing.sign_outgoing = True
            self.rx.signing.allow_unsigned_callback = lambda _mav, _msgid: False
        self.home: tuple[float, float, float] | None = None
        self.time_offset_s: float | None = None
        self._pending: dict[int, _Pending] = {}
        self._streams_ok: set[int] = set()
        self._stream_next_s = 0.0
        self._next_hb_s = 0.0
        self._home_next_s = 0.0
        self._att: tuple[float, float, float, float] | None = None
        self._pos: tuple[float, ...] | None = None
        self._pos_std_m = (1.0, 1.5)
        self._custom_mode = -1
        self._armed = False
        self._landed = True
        self._landed_state = 0
        self._fix = 0
        self._sats = -1
        self._battery_pct = -1.0
        self.heartbeat_seen_s: float | None = None
        self.system_status = 0
        self.rx_bad = 0
        self.sent_setpoints = 0
        self.refused_setpoints = 0
        self.camera: CameraProtocol | None = None
        bus.subscribe(T.SETPOINT, self.send_setpoint)
        bus.subscribe(T.GIMBAL_COMMAND, self.send_gimbal)
        bus.subscribe(T.COMMAND_REQUEST, self.request)

    def enable_camera(self, **kwargs: Any) -> CameraProtocol:
        """Answer as a MAVLink camera component (compid 100) too: see
        :class:`chasecam.link.camera_protocol.CameraProtocol` for the arguments."""
        mav = mavlink.MAVLink(self._sink, srcSystem=self.sysid, srcComponent=CAMERA_COMPID)
        mav.signing = self.mav.signing
        self.camera = CameraProtocol(mav, **kwargs)
        return self.camera

    # ------------------------------------------------------------- bytes
    def drain(self) -> bytes:
        """Bytes to send to the flight controller since the last call."""
        return b"".join(self.drain_packets())

    def drain_packets(self) -> list[bytes]:
        """The same, one MAVLink packet per item (for links that lose whole packets)."""
        out = self._sink.packets
        self._sink.packets = []
        return out

    def receive(self, data: bytes) -> None:
        """Parse bytes from the flight controller; malformed packets are counted and dropped."""
        try:
            msgs = self.rx.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - never let a parser fault escape the link
            self.rx_bad += 1
            return
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.rx_bad += 1
                continue
            src = msg.get_srcSystem()
            try:
                if self.sysid == 0 and not self._discover(msg):
                    continue
                if self.camera is not None and self.camera.handle(msg, self.clock.now_s()):
                    continue
                if src != self.sysid:
                    if self.beacon_sysid == 0 or src == self.beacon_sysid:
                        self._handle_beacon(msg)
                    continue
                self._handle(msg)
            except (ValueError, OverflowError, TypeError):
                self.rx_bad += 1

    def _discover(self, msg: mavlink.MAVLink_message) -> bool:
        """Latch the first autopilot's system id; True once one is known."""
        if (
            msg.get_type() == "HEARTBEAT"
            and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
            and msg.type not in NOT_AN_AUTOPILOT
            and 0 < msg.get_srcSystem() < 255
        ):
            self.sysid = msg.get_srcSystem()
            self.mav.srcSystem = self.sysid
            if self.camera is not None:
                self.camera.mav.srcSystem = self.sysid
            self.bus.publish(
                T.EVENT,
                Event(
                    self.clock.now_s(),
                    "link",
                    f"autopilot found: system {self.sysid}, component {msg.get_srcComponent()}",
                    "info",
                ),
            )
            return True
        return False

    def send_statustext(self, text: str, severity: str = "info") -> None:
        """STATUSTEXT to the ground station (at most 50 characters, as MAVLink carries)."""
        sev = {
            "error": mavlink.MAV_SEVERITY_ERROR,
            "warning": mavlink.MAV_SEVERITY_WARNING,
        }.get(severity, mavlink.MAV_SEVERITY_INFO)
        data = text.encode("ascii", errors="replace")[:50]
        self.mav.statustext_send(sev, data)

    # ----------------------------------------------------------- periodic
    def tick(self, now_s: float) -> None:
        """Heartbeat, stream requests, home request and command retries (call ≥ 10 Hz)."""
        if self.sysid == 0:
            return  # nothing to say before the autopilot is known
        if now_s >= self._next_hb_s:
            self.mav.heartbeat_send(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                mavlink.MAV_AUTOPILOT_INVALID,
                0,
                0,
                mavlink.MAV_STATE_ACTIVE,
            )
            self._next_hb_s = now_s + 1.0
        if self.camera is not None:
            self.camera.tick(now_s)
        if self.heartbeat_seen_s is None:
            return
        if self.timesync and now_s >= self._ts_next_s:
            ns = int(now_s * 1e9)
            self._ts_sent[ns] = now_s
            if len(self._ts_sent) > 8:
                self._ts_sent.pop(next(iter(self._ts_sent)))
            self.mav.timesync_send(0, ns)
            self._ts_next_s = now_s + TIMESYNC_PERIOD_S
        missing = [(m, i) for m, i in STREAMS if m not in self._streams_ok]
        if now_s >= self._stream_next_s and missing:
            for mid, interval in missing:
                self._command_long(
                    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [mid, interval * 1e6, 0, 0, 0, 0, 0]
                )
            self._stream_next_s = now_s + RETRY_S
        if self.home is None and now_s >= self._home_next_s:
            self._command_long(
                mavlink.MAV_CMD_REQUEST_MESSAGE,
                [mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0],
            )
            self._home_next_s = now_s + RETRY_S
        for cmd, p in list(self._pending.items()):
            if now_s >= p.next_s:
                if p.tries >= MAX_TRIES:
                    del self._pending[cmd]
                    self._result(p, None)
                    continue
                p.tries += 1
                p.next_s = now_s + RETRY_S
                self.mav.send(p.msg)

    # ------------------------------------------------------------ commands
    def _command_long(
        self, cmd: int, params: list[float], confirmation: int = 0
    ) -> mavlink.MAVLink_message:
        msg = mavlink.MAVLink_command_long_message(self.sysid, 1, cmd, confirmation, *params)
        self.mav.send(msg)
        return msg

    def request(self, req: CommandRequest) -> None:
        """Send a command for ``req`` and publish its CommandResult when acknowledged."""
        kinds: dict[str, tuple[int, list[float]]] = {
            "set_mode": (
                mavlink.MAV_CMD_DO_SET_MODE,
                [mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, req.value, 0, 0, 0, 0, 0],
            ),
            "arm": (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [1, 0, 0, 0, 0, 0, 0]),
            "disarm": (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [0, 0, 0, 0, 0, 0, 0]),
            "takeoff": (mavlink.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, 0, 0, 0, req.value]),
            "land": (mavlink.MAV_CMD_NAV_LAND, [0] * 7),
            "rtl": (mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, [0] * 7),
        }
        if req.kind not in kinds or not math.isfinite(req.value):
            self.bus.publish(
                T.COMMAND_RESULT,
                CommandResult(
                    self.clock.now_s(), req.kind, False, None, f"invalid command request {req}"
                ),
            )
            return
        if req.kind == "takeoff" and not 0.5 <= req.value <= 500.0:
            self.bus.publish(
                T.COMMAND_RESULT,
                CommandResult(
                    self.clock.now_s(), req.kind, False, None, "takeoff altitude out of range"
                ),
            )
            return
        if req.kind not in self.allowed:
            self.bus.publish(
                T.COMMAND_RESULT,
                CommandResult(
                    self.clock.now_s(),
                    req.kind,
                    False,
                    None,
                    f"{req.kind} not allowed by the deployment config (consent)",
                ),
            )
            return
        cmd, params = kinds[req.kind]
        msg = self._command_long(cmd, params)
        self._pending[cmd] = _Pending(req.kind, msg, 1, self.clock.now_s() + RETRY_S, None)

    def _result(self, p: _Pending, result: int | None) -> None:
        ok = result == mavlink.MAV_RESULT_ACCEPTED
        text = (
            "no COMMAND_ACK after retries"
            if result is None
            else (
                mavlink.enums["MAV_RESULT"][result].name
                if result in mavlink.enums["MAV_RESULT"]
                else str(result)
            )
        )
        self.bus.publish(
            T.COMMAND_RESULT, CommandResult(self.clock.now_s(), p.kind, ok, result, text)
        )

    # ------------------------------------------------------------ setpoints
    def send_setpoint(self, sp: Setpoint) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT (relative altitude), position + yaw, range-checked."""
        if self.home is None:
            self.refused_setpoints += 1
            return
        lat0, lon0, alt0 = self.home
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
            self.refused_setpoints += 1
            self.bus.publish(
                T.EVENT,
                Event(
                    self.clock.now_s(),
                    "setpoint_refused",
                    f"refused out-of-range setpoint {values}",
                    "error",
                ),
            )
            return
        # Position + yaw (2552): velocity, acceleration and yaw-rate groups ignored; with a
        # velocity feed-forward, pos+vel+yaw (2496: guided PosVel, expires after GUID_TIMEOUT).
        vel = sp.vel_ned_m_s
        ff = vel is not None and bool(np.all(np.abs(vel) < 100.0))
        vx, vy, vz = (float(x) for x in vel) if vel is not None and ff else (0.0, 0.0, 0.0)
        mask = (2496 if ff else 2552) | (1024 if sp.yaw_rad is None else 0)
        self.mav.set_position_target_global_int_send(
            self._boot_ms(sp.source_stamp_s),
            self.sysid,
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
        self.sent_setpoints += 1

    def send_gimbal(self, cmd: GimbalCommand) -> None:
        """The gimbal's target by ``gimbal_protocol``: ``v2`` DO_GIMBAL_MANAGER_PITCHYAW,
        ``mount_control`` the older DO_MOUNT_CONTROL (mode 2, MAVLink targeting), ``none``
        nothing (a fixed camera: the vehicle's yaw does the framing). Degrees."""
        pitch = max(-90.0, min(30.0, math.degrees(cmd.pitch_rad)))
        yaw = max(-180.0, min(180.0, math.degrees(cmd.yaw_rad)))
        if self.gimbal_protocol == "none":
            return
        if self.gimbal_protocol == "mount_control":
            self._command_long(
                mavlink.MAV_CMD_DO_MOUNT_CONTROL,
                [pitch, 0, yaw, 0, 0, 0, mavlink.MAV_MOUNT_MODE_MAVLINK_TARGETING],
            )
            return
        # Fire-and-forget at the control rate: a lost command is superseded by the next one.
        self._command_long(
            mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [pitch, yaw, math.nan, math.nan, 0, 0, 0]
        )

    # ------------------------------------------------------------ telemetry
    def _boot_ms(self, stamp_s: float | None) -> int:
        """Pipeline time ``stamp_s`` on the vehicle's boot clock, ms (0 if unknown)."""
        off = self._offset()
        if stamp_s is None or off is None:
            return 0
        return max(0, min(2**32 - 1, int(round((stamp_s - off) * 1e3))))

    def _offset(self) -> float | None:
        """Pipeline time minus vehicle boot time, s: TIMESYNC's, never above the
        earliest-arrival bound."""
        if self._ts_offset_s is None:
            return self.time_offset_s
        if self.time_offset_s is None:
            return self._ts_offset_s
        return min(self._ts_offset_s, self.time_offset_s)

    def _stamp(self, time_boot_ms: int) -> float:
        """Map the vehicle's boot time to pipeline time (earliest-arrival offset estimate,
        refined by TIMESYNC); ValueError for a sample whose clock jumped (dropped)."""
        now = self.clock.now_s()
        off = now - time_boot_ms * 1e-3
        if self.time_offset_s is not None and abs(off - self.time_offset_s) > TIME_JUMP_S:
            # Its clock stepped: hostile or garbled, or the vehicle rebooted. Believe it
            # only when it keeps doing so (a reboot), re-synchronising from scratch.
            self._jumps += 1
            if self._jumps < REBOOT_SAMPLES:
                raise ValueError("vehicle time jumped")
            self.time_offset_s = None
            self._ts_offset_s = None
            self._ts_best_rtt_s = math.inf
        self._jumps = 0
        if self.time_offset_s is None or off < self.time_offset_s:
            self.time_offset_s = off
        stamp = time_boot_ms * 1e-3 + (self._offset() or self.time_offset_s)
        return min(stamp, now)

    def _on_timesync(self, msg: mavlink.MAVLink_message) -> None:
        now = self.clock.now_s()
        if msg.tc1 == 0:  # the vehicle asks: answer with our time
            self.mav.timesync_send(int(now * 1e9), int(msg.ts1))
            return
        sent = self._ts_sent.pop(int(msg.ts1), None)
        if sent is None or not 0 <= msg.tc1 < 2**62:
            return
        rtt = now - sent
        if not 0.0 <= rtt <= TIMESYNC_MAX_RTT_S:
            return
        self.link_rtt_s = rtt
        if rtt <= self._ts_best_rtt_s * 1.5 or self._ts_offset_s is None:
            self._ts_best_rtt_s = min(rtt, self._ts_best_rtt_s)
            self._ts_offset_s = sent + 0.5 * rtt - msg.tc1 * 1e-9

    def _handle(self, msg: mavlink.MAVLink_message) -> None:
        t = msg.get_type()
        self._streams_ok.add(msg.get_msgId())
        if t == "HEARTBEAT":
            if msg.get_srcComponent() != 1:
                return
            self.heartbeat_seen_s = self.clock.now_s()
            self._custom_mode = int(msg.custom_mode)
            self._armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.system_status = int(msg.system_status)
        elif t == "ATTITUDE":
            vals = (msg.roll, msg.pitch, msg.yaw)
            if not all(math.isfinite(v) and abs(v) <= 2 * math.pi for v in vals):
                raise ValueError("ATTITUDE not finite or out of range")
            self._att = (self._stamp(msg.time_boot_ms), *vals)
            self._publish_state()
        elif t == "GLOBAL_POSITION_INT":
            if not (
                -900_000_000 <= msg.lat <= 900_000_000
                and -1_800_000_000 <= msg.lon <= 1_800_000_000
                and -1_000_000 <= msg.alt <= 20_000_000
                and (msg.lat, msg.lon) != (0, 0)
            ):
                raise ValueError("GLOBAL_POSITION_INT out of range")
            self._pos = (
                self._stamp(msg.time_boot_ms),
                msg.lat * 1e-7,
                msg.lon * 1e-7,
                msg.alt * 1e-3,
                msg.vx * 0.01,
                msg.vy * 0.01,
                msg.vz * 0.01,
            )
            self._publish_state()
        elif t == "GPS_RAW_INT":
            self._fix = int(msg.fix_type)
            self._sats = -1 if msg.satellites_visible == 255 else int(msg.satellites_visible)
            h = getattr(msg, "h_acc", 0) * 1e-3
            v = getattr(msg, "v_acc", 0) * 1e-3
            if h > 0:
                self._pos_std_m = (h, v if v > 0 else 1.5 * h)
        elif t == "EXTENDED_SYS_STATE":
            self._landed_state = int(msg.landed_state)
            self._landed = self._landed_state in (0, mavlink.MAV_LANDED_STATE_ON_GROUND)
        elif t == "SYS_STATUS":
            self._battery_pct = float(msg.battery_remaining)
        elif t == "EKF_STATUS_REPORT":
            if math.isfinite(msg.pos_horiz_variance):
                self._ekf_flags = int(msg.flags)
                self._ekf_pos_var = max(0.0, float(msg.pos_horiz_variance))
        elif t == "HOME_POSITION":
            if not (
                -900_000_000 <= msg.latitude <= 900_000_000
                and -1_800_000_000 <= msg.longitude <= 1_800_000_000
                and -1_000_000 <= msg.altitude <= 20_000_000
            ):
                raise ValueError("HOME_POSITION out of range")
            self.home = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)
        elif t == "TIMESYNC":
            self._on_timesync(msg)
        elif t == "COMMAND_ACK":
            if msg.command in (
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                mavlink.MAV_CMD_REQUEST_MESSAGE,
            ):
                return  # streams count as set up once their messages arrive
            p = self._pending.pop(int(msg.command), None)
            if p is not None and msg.result != mavlink.MAV_RESULT_IN_PROGRESS:
                self._result(p, int(msg.result))
            elif p is not None:
                self._pending[int(msg.command)] = p
        elif t == "GIMBAL_DEVICE_ATTITUDE_STATUS":
            q = list(msg.q)
            if all(math.isfinite(v) for v in q) and any(abs(v) > 0 for v in q):
                roll, pitch, yaw = euler_from_R_NB(R_from_quat(q))
                self.bus.publish(
                    T.GIMBAL_STATE,
                    GimbalState(
                        self._stamp(msg.time_boot_ms),
                        pitch,
                        roll,
                        yaw,
                        bool(msg.flags & 32) or not bool(msg.flags & 16),
                        GIMBAL_SIGMA_RAD,
                    ),
                )
        elif t == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            sev = (
                "error"
                if msg.severity <= mavlink.MAV_SEVERITY_ERROR
                else ("warning" if msg.severity <= mavlink.MAV_SEVERITY_WARNING else "info")
            )
            self.bus.publish(T.EVENT, Event(self.clock.now_s(), "statustext", text, sev))

    def _publish_state(self) -> None:
        if self._att is None or self._pos is None or self.home is None:
            return
        t_att, roll, pitch, yaw = self._att
        t_pos, lat, lon, alt, vn, ve, vd = self._pos
        lat0, lon0, alt0 = self.home
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, lat0, lon0, alt0)
        sh, sv = self._pos_std_m
        self.bus.publish(
            T.VEHICLE_STATE,
            VehicleState(
                stamp_s=max(t_att, t_pos),
                pos_stamp_s=t_pos,
                att_stamp_s=t_att,
                lat_deg=lat,
                lon_deg=lon,
                alt_amsl_m=alt,
                pos_ned_m=np.array([n, e, d]),
                vel_ned_m_s=np.array([vn, ve, vd]),
                pos_cov_ned_m2=np.diag([sh * sh, sh * sh, sv * sv]),
                roll_rad=roll,
                pitch_rad=pitch,
                yaw_rad=yaw,
                att_sigma_rad=ATT_SIGMA_RAD,
                custom_mode=self._custom_mode,
                armed=self._armed,
                landed=self._landed,
                gps_fix_type=self._fix,
                battery_remaining_pct=self._battery_pct,
                system_status=self.system_status,
                ekf_flags=self._ekf_flags,
                ekf_pos_var=self._ekf_pos_var,
                landed_state=self._landed_state,
                gps_satellites=self._sats,
            ),
        )

    def _handle_beacon(self, msg: mavlink.MAVLink_message) -> None:
        """A position report from another system: the subject's phone, if it is one."""
        if self.beacon_sysid < 0:
            return
        fix = decode_beacon(msg, self.clock.now_s(), self.beacon_h_acc_m)
        if fix is not None:
            self.beacon_fixes += 1
            self.bus.publish(T.BEACON, fix)
