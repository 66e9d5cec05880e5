"""A simulated ArduPilot Copter that speaks MAVLink bytes (see shared/ARDUPILOT.md).

The vehicle is a byte-in/byte-out object: :meth:`SimVehicle.receive` takes whatever
arrived on one of its links, :meth:`SimVehicle.step` advances autopilot, airframe,
gimbal, sensors and telemetry by ``dt``, and :meth:`SimVehicle.drain` returns the bytes
it sent (:meth:`drain_packets` the same, one MAVLink packet per item). The same object
runs lockstep inside ``chasecam sim`` (an in-memory pipe) and behind real sockets in
``chasecam sitl``. Malformed input is dropped, never raised.

Each output link is a MAVLink channel of its own (:mod:`.channels`), as ArduPilot's
GCS_MAVLINK per serial port: its own streams, sequence numbers and replies. A link that is
not one of ``links`` (lockstep's phone and tester console) is parsed and obeyed but
nothing is sent on it.

The pieces live in focused modules: :mod:`.telemetry` (encoders, streams),
:mod:`.commands` (COMMAND_LONG/INT), :mod:`.guided` (position targets), :mod:`.modes`
and :mod:`.follow` (flight modes, AP_Follow), :mod:`.failsafe` (GCS/EKF/battery/fence),
:mod:`.protocol` (parameters, missions, TIMESYNC, FTP refusal, signing),
:mod:`.sensors` (GPS, estimate, wind, battery), :mod:`.dynamics` and :mod:`.gimbal`.

The autopilot flies its *estimate*: targets are given in the estimate's frame and the
airframe is steered so that the estimate reaches them, so a GPS error or glitch moves
the real vehicle exactly as on a real Copter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs.truth import SetpointReceived
from chasecam.sim.vehicle import commands, guided, protocol, telemetry
from chasecam.sim.vehicle import modes as M
from chasecam.sim.vehicle.channels import NOT_ACTIVATING, Channel
from chasecam.sim.vehicle.dynamics import Multirotor, Target
from chasecam.sim.vehicle.failsafe import Failsafes
from chasecam.sim.vehicle.fence_store import FenceStore
from chasecam.sim.vehicle.follow import Follow
from chasecam.sim.vehicle.gimbal import Gimbal
from chasecam.sim.vehicle.params import merged
from chasecam.sim.vehicle.sensors import Sensors

STREAM_GROUPS = telemetry.STREAM_GROUPS
MSG = mavlink.MAVLink_message
TAKEOFF_DONE_M = 0.5  # a GUIDED take-off is done this close to its altitude
_GCS_LINK_MSGS = frozenset({"HEARTBEAT", "RC_CHANNELS_OVERRIDE", "MANUAL_CONTROL"})


@dataclass(frozen=True)
class Home:
    """Home position: geodetic (WGS84) and heading."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    heading_deg: float = 0.0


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
    links : sequence of int
        The output links, one MAVLink channel each (default: one, link 0). Link *n* takes
        its stream rates from ``SRn_*``.
    """

    def __init__(
        self,
        home: Home,
        rng: np.random.Generator,
        params: dict[str, float] | None = None,
        on_setpoint: Callable[[SetpointReceived], None] | None = None,
        links: Sequence[int] = (0,),
    ) -> None:
        self.home = home
        self.rng = rng
        self.params = merged(params)
        self.sysid = int(self.params["SYSID_THISMAV"])
        self.channels: dict[int, Channel] = {k: Channel(k, self.sysid) for k in links}
        self._rx: Channel | None = None  # the channel of the packet being handled
        self._rx_link: int | None = None
        self._started = False  # the first telemetry update has run
        self.parsers: dict[int, mavlink.MAVLink] = {}
        self.signing = protocol.Signing()
        self.body = Multirotor(self.params)
        self.body.state.yaw_rad = math.radians(home.heading_deg)
        self.gimbal = Gimbal(self.params)
        self.sensors = Sensors(self.params, rng, (home.lat_deg, home.lon_deg, home.alt_amsl_m))
        self.failsafe = Failsafes()
        self.fence_store = FenceStore()  # fence items (mission_type FENCE)
        self.follow = Follow()
        self.param_server = protocol.ParamServer(self.params)
        self.t_s = 0.0
        self.mode = M.STABILIZE
        self.armed = False
        self.target = Target()
        self.target_t_s = 0.0
        self.target_expires = False
        self.armed_t_s = 0.0
        self.takeoff_alt_m = 0.0
        self.taking_off = False  # a GUIDED NAV_TAKEOFF is climbing (landed_state TAKEOFF)
        self.roi_ned_m: np.ndarray | None = None
        self.on_setpoint = on_setpoint
        self.rx_bad = 0
        self.rx_count = 0
        self.statustexts: list[str] = []
        self._rtl_stage = "climb"
        self._rtl_loiter_s = 0.0
        self._rtl_target_alt = 15.0
        self._land_xy: tuple[float, float] | None = None
        self._est: tuple[np.ndarray, np.ndarray, tuple[float, float, float]] | None = None
        self._lin = _linearise(home)
        for name in telemetry.SR_GROUPS:
            self._apply_stream_rate(name)

    # ------------------------------------------------------------------ wire
    @property
    def streams(self) -> telemetry.Streams:
        """The streams of the channel being answered; outside a request, those of the first
        link; on a link that sends nothing, a scratch set that is thrown away."""
        if self._rx is not None:
            return self._rx.streams
        if self._rx_link is not None:
            return telemetry.Streams()
        return next(iter(self.channels.values())).streams

    @property
    def rx_channel(self) -> Channel | None:
        """The channel whose packet is being handled (None outside a request, or on a link
        that sends nothing)."""
        return self._rx

    @property
    def intervals_s(self) -> dict[int, float]:
        """Message id → interval (s) of every stream being sent on the first link."""
        return next(iter(self.channels.values())).streams.intervals_s

    def drain(self, link: int | None = None) -> bytes:
        """Bytes the vehicle sent since the last call (on ``link``, or on every link)."""
        return b"".join(self.drain_packets(link))

    def drain_packets(self, link: int | None = None) -> list[bytes]:
        """Packets sent since the last call, one MAVLink packet per item: those of channel
        ``link``, or (None) those of every channel, channel by channel."""
        if link is not None:
            ch = self.channels.get(link)
            return [] if ch is None else ch.drain()
        if len(self.channels) == 1:
            return next(iter(self.channels.values())).drain()
        out: list[bytes] = []
        for ch in self.channels.values():
            out.extend(ch.drain())
        return out

    def drain_links(self) -> dict[int, list[bytes]]:
        """Every channel's packets since the last call, by link."""
        return {k: ch.drain() for k, ch in self.channels.items()}

    def _parser(self, link: int) -> mavlink.MAVLink:
        p = self.parsers.get(link)
        if p is None:
            p = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
            p.robust_parsing = True
            self.signing.apply(p, outgoing=False)
            self.parsers[link] = p
        return p

    def receive(self, data: bytes, link: int = 0) -> None:
        """Feed bytes that arrived on link ``link``; bad packets are dropped and counted."""
        try:
            msgs = self._parser(link).parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a parser fault must never stop the vehicle
            self.rx_bad += 1
            self.parsers.pop(link, None)
            return
        ch = self.channels.get(link)
        self._rx, self._rx_link = ch, link
        try:
            for msg in msgs:
                self.rx_count += 1
                t = msg.get_type()
                if t == "BAD_DATA":
                    self.rx_bad += 1
                    continue
                if ch is not None and t not in NOT_ACTIVATING:
                    ch.active = True  # GCS_MAVLINK::packetReceived: mavlink_active
                try:
                    self._handle(msg)
                except Exception:  # noqa: BLE001 - hostile field values: ignore the packet
                    self.rx_bad += 1
        finally:
            self._rx, self._rx_link = None, None

    def send(self, msg: MSG) -> None:
        """Pack and queue one message from the autopilot (compid 1): a reply, to the channel
        whose packet is being handled (nowhere if that link sends nothing); outside a
        request, to every channel."""
        if self._rx_link is not None:
            if self._rx is not None:
                self._rx.mav.send(msg)
            return
        for ch in self.channels.values():
            ch.mav.send(msg)

    def send_to_active_channels(self, msg: MSG) -> None:
        """Send to every channel a packet has arrived on (GCS::send_to_active_channels)."""
        for ch in self.channels.values():
            if ch.active:
                ch.mav.send(msg)

    def send_one(self, mid: int) -> bool:
        """Send one copy of message ``mid`` now (as :meth:`send`); False if it is unknown or
        has no data."""
        enc = telemetry.ENCODERS.get(mid)
        if enc is None:
            return False
        m = enc(self)
        if m is None:
            return False
        self.send(m)
        return True

    def request_once(self, mid: int) -> bool:
        """Queue one copy of ``mid`` on the asking channel for the next step (after the ACK,
        as ArduPilot's send_message)."""
        enc = telemetry.ENCODERS.get(mid)
        if enc is None or enc(self) is None:
            return False
        ch = self._rx
        if ch is not None and mid not in ch.once:
            ch.once.append(mid)
        return True

    def statustext(self, severity: int, text: str) -> None:
        """Send a STATUSTEXT (≤ 50 characters), as ArduPilot's gcs().send_text: to every
        active or streaming channel (to every channel before the first telemetry update)."""
        self.statustexts.append(text)
        msg = mavlink.MAVLink_statustext_message(severity, text[:50].encode())
        for ch in self.channels.values():
            if not self._started or ch.active or ch.streaming:
                ch.mav.send(msg)

    def _handle(self, msg: MSG) -> None:
        t = msg.get_type()
        tgt = getattr(msg, "target_system", None)
        if tgt is not None and tgt not in (0, self.sysid):
            return
        tcomp = getattr(msg, "target_component", None)
        if tcomp is not None and tcomp not in (0, 1) and t != "SET_POSITION_TARGET_GLOBAL_INT":
            return  # addressed to another component on this system
        src = msg.get_srcSystem()
        if t in _GCS_LINK_MSGS and src == int(self.params["SYSID_MYGCS"]):
            self.failsafe.gcs_heartbeat(self.t_s)
        if t == "COMMAND_LONG":
            commands.handle(
                self,
                msg,
                int(msg.command),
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
            commands.handle(
                self,
                msg,
                int(msg.command),
                [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z],
                int(msg.frame),
            )
        elif t == "SET_POSITION_TARGET_GLOBAL_INT":
            guided.position_target(self, msg, glob=True)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            guided.position_target(self, msg, glob=False)
        elif t == "SET_MODE":
            if msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self.set_mode(int(msg.custom_mode))
        elif t == "REQUEST_DATA_STREAM":
            self._request_data_stream(msg)
        elif t in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            self.param_server.handle(self, msg)
        elif t.startswith("MISSION_") and self.fence_store.handle(self, msg):
            pass
        elif t in ("MISSION_REQUEST_LIST", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL"):
            protocol.mission(self, msg)
        elif t == "TIMESYNC":
            protocol.timesync(self, msg)
        elif t == "FILE_TRANSFER_PROTOCOL":
            protocol.ftp_nak(self, msg)
        elif t == "SETUP_SIGNING":
            self.signing.setup(self, bytes(msg.secret_key), int(msg.initial_timestamp))
        elif t == "GIMBAL_MANAGER_SET_PITCHYAW":
            if not self.has_mount:
                return  # no mount: AP_Mount has no backend to hand it to
            self.roi_ned_m = None
            self.follow.mount_sysid = None
            self.gimbal.set_pitchyaw_rad(
                msg.pitch, msg.yaw, msg.pitch_rate, msg.yaw_rate, int(msg.flags)
            )
        elif t == "GLOBAL_POSITION_INT" and src != self.sysid:
            hdg = None if msg.hdg == 65535 else math.radians(msg.hdg * 0.01)
            self.follow.handle(
                self,
                src,
                msg.lat * 1e-7,
                msg.lon * 1e-7,
                msg.alt * 1e-3,
                msg.relative_alt * 1e-3,
                np.array([msg.vx, msg.vy, msg.vz], dtype=float) * 0.01,
                hdg,
                follow_target=False,
            )
        elif t == "FOLLOW_TARGET" and src != self.sysid and int(msg.est_capabilities) & 1:
            # handle_follow_target_message: position required; velocity and attitude
            # (the heading) only with their capability bits
            caps = int(msg.est_capabilities)
            vel = np.array(list(msg.vel), dtype=float) if caps & 2 else np.zeros(3)
            head = None
            if caps & 8:
                w, x, y, z = (float(q) for q in msg.attitude_q)
                head = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            self.follow.handle(
                self,
                src,
                msg.lat * 1e-7,
                msg.lon * 1e-7,
                float(msg.alt),
                None,
                vel,
                head,
                follow_target=True,
            )

    def _request_data_stream(self, msg: MSG) -> None:
        rate = float(msg.req_message_rate)
        sid = int(msg.req_stream_id)
        ids = STREAM_GROUPS.get(sid, ())
        if sid == mavlink.MAV_DATA_STREAM_ALL:
            ids = tuple(i for g in STREAM_GROUPS.values() for i in g)
        ch = self._rx
        if ch is None:
            return  # a link that sends nothing has no streams
        for mid in ids:
            ch.streams.set(mid, 1.0 / rate if (msg.start_stop and rate > 0) else -1.0, self.t_s)

    # ------------------------------------------------------------ parameters
    def set_param(self, name: str, value: float) -> None:
        """Set a parameter as PARAM_SET does (takes effect at once)."""
        self.params[name] = value
        if name in telemetry.SR_GROUPS:
            self._apply_stream_rate(name)
        if name == "SYSID_THISMAV" and 1 <= value <= 255:
            self.sysid = int(value)
            for ch in self.channels.values():
                ch.mav.srcSystem = self.sysid

    def _apply_stream_rate(self, name: str) -> None:
        """``SRn_*`` sets its group's rate on channel *n* (serial port n's GCS_MAVLINK)."""
        ch = self.channels.get(int(name[2]))
        if ch is None:
            return
        streams = ch.streams
        hz = self.params[name]
        for mid in STREAM_GROUPS[telemetry.SR_GROUPS[name]]:
            if hz > 0:
                streams.set(mid, 1.0 / min(hz, 50.0), self.t_s)
            elif mid in streams.intervals_s and self.t_s == 0.0:
                streams.set(mid, -1.0, self.t_s)

    # ------------------------------------------------------ arming and modes
    def prearm_failure(self) -> str | None:
        """The "PreArm: …" text of the first failing pre-arm check, or None."""
        if not self.params["ARMING_CHECK"]:
            return None
        if self.sensors.fix_type < 3:
            return "PreArm: GPS 1: Bad fix"
        if not self.sensors.has_position:
            return "PreArm: Need Position Estimate"
        if self.failsafe.battery_level > 0:
            return "PreArm: Battery failsafe"
        if self.params["FENCE_ENABLE"] and guided.outside_fence(self, self.estimate()[0]):
            return "PreArm: Fence: vehicle outside fence"
        return None

    def prearm_ok(self) -> bool:
        """Whether the pre-arm checks pass (SYS_STATUS PREARM_CHECK health bit)."""
        return self.prearm_failure() is None

    def arm(self) -> None:
        """Arm the motors (checks already done)."""
        self.armed = True
        self.armed_t_s = self.t_s
        if self.mode != M.LAND:
            self.hold_here()

    def disarm(self, reason: str) -> None:
        """Disarm the motors."""
        del reason
        self.armed = False
        self.target = Target()
        self.body.abort_takeoff()

    def set_mode(self, mode: int, force: bool = False) -> bool:
        """Change flight mode as ArduPilot would; False when the mode is refused."""
        if mode not in M.NAMES:
            return False
        if mode in M.NEEDS_POSITION and not self.sensors.has_position and not force:
            return False
        if mode == M.FOLLOW and not self.params["FOLL_ENABLE"]:
            self.statustext(mavlink.MAV_SEVERITY_WARNING, "Set FOLL_ENABLE = 1")
            return False
        if self.mode == mode and mode == M.GUIDED:
            return True
        self.mode = mode
        self.target_expires = False
        self.body.abort_takeoff()
        self.body.yaw_rate_max_rad_s = None
        if mode in (M.GUIDED, M.LOITER, M.BRAKE, M.FOLLOW, M.STABILIZE, M.ALT_HOLD):
            self.hold_here()
        self._land_xy = None
        if mode == M.RTL:
            self._rtl_stage = "climb"
            self._rtl_target_alt = max(self.params["RTL_ALT"] / 100.0, 2.0)
        if mode == M.FOLLOW:
            self.follow.enter(self)
        return True

    def hold_here(self) -> None:
        """Stop and hold where the stop ends, keeping the heading.

        ModeGuided::init: a zero velocity target for the velocity controller, so the
        vehicle brakes along the jerk-limited path (WPNAV_ACCEL, PSC_JERK_XY) and its
        position controller holds the point where the desired trajectory stopped.
        """
        self.target = Target(None, np.zeros(3), self.body.state.yaw_rad)
        self.target_expires = False

    # ------------------------------------------------------------- stepping
    def step(self, dt_s: float) -> None:
        """Advance autopilot, airframe, gimbal, sensors and telemetry by ``dt_s``."""
        self.t_s += dt_s
        self._est = None
        self._mode_logic()
        self.failsafe.step(self)
        self.fence_store.step(self)
        s = self.body.state
        target = self.target if self.armed else Target()
        # the controller flies the estimate: it is told how far the estimate is off
        sn = self.sensors
        est_err = sn.est_pos_ned_m - s.pos_ned_m if sn.est_valid else None
        est_vel = sn.est_vel_ned_m_s if sn.est_valid else None
        if self.roi_ned_m is not None:
            target = self._point_at_roi(target)
        elif self.follow.mount_target_ned_m is not None:
            self._pitch_mount_at(self.follow.mount_target_ned_m)  # SYSID_TARGET: mount only
        if not self.armed:
            self.body.on_ground = s.pos_ned_m[2] >= -0.05 or self.body.on_ground
        self.body.step(target, dt_s, sn.wind_ned_m_s, est_err, est_vel)
        if (
            self.mode == M.GUIDED
            and self.target.pos_ned_m is not None
            and self.target.vel_ned_m_s is not None
        ):
            # a pos+vel target moves on with its velocity (posvelaccel_control_run)
            self.target.pos_ned_m = self.target.pos_ned_m + self.target.vel_ned_m_s * dt_s
        self.gimbal.step(dt_s)
        if self.taking_off and (
            not self.armed
            or self.mode != M.GUIDED
            or -float(self.estimate()[0][2]) >= self.takeoff_alt_m - TAKEOFF_DONE_M
        ):
            self.taking_off = False  # ModeGuided::is_taking_off(): until the altitude is near
        flying = self.armed and not self.body.on_ground
        acc = s.acc_ned_m_s2
        events = self.sensors.step(
            self.t_s,
            dt_s,
            s.pos_ned_m,
            s.vel_ned_m_s,
            flying,
            math.sqrt(acc[0] * acc[0] + acc[1] * acc[1]),
        )
        if sn.reset_shift_ned_m is not None:
            self.body.handle_ekf_reset(sn.reset_shift_ned_m)
        for e in events:
            if e == "glitch":
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "GPS Glitch or Compass error")
            else:
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Glitch cleared")
        self._est = None
        self._telemetry()

    def _telemetry(self) -> None:
        """Each channel's parameter queue, due streams and requested messages (ArduPilot's
        GCS_MAVLINK::update_send per channel); a message due on several channels in the
        same step is encoded once."""
        self._started = True
        enc = telemetry.ENCODERS
        if len(self.channels) == 1:
            ch = next(iter(self.channels.values()))
            self.param_server.step(self, ch)
            for mid in ch.streams.due(self.t_s):
                m = enc[mid](self)
                if m is not None:
                    ch.mav.send(m)
            if ch.once:
                once, ch.once = ch.once, []
                for mid in once:
                    m = enc[mid](self)
                    if m is not None:
                        ch.mav.send(m)
            return
        cache: dict[int, MSG | None] = {}
        for ch in self.channels.values():
            self.param_server.step(self, ch)
            due = ch.streams.due(self.t_s)
            if ch.once:
                due += ch.once
                ch.once = []
            for mid in due:
                if mid in cache:
                    m = cache[mid]
                else:
                    m = cache[mid] = enc[mid](self)
                if m is not None:
                    ch.mav.send(m)

    def _pitch_mount_at(self, pos_ned_m: np.ndarray) -> float:
        """Pitch the mount at ``pos_ned_m``; its horizontal distance (m)."""
        d = pos_ned_m - self.body.state.pos_ned_m
        horiz = math.hypot(d[0], d[1])
        pitch = math.degrees(math.atan2(-d[2], horiz))
        lo, hi = self.params["MNT1_PITCH_MIN"], self.params["MNT1_PITCH_MAX"]
        self.gimbal.target_pitch_rad = math.radians(min(max(pitch, lo), hi))
        return horiz

    def _point_at_roi(self, target: Target) -> Target:
        assert self.roi_ned_m is not None
        d = self.roi_ned_m - self.body.state.pos_ned_m
        horiz = self._pitch_mount_at(self.roi_ned_m)
        if horiz > 1.0:  # no pan axis: the vehicle turns to face the ROI
            return Target(target.pos_ned_m, target.vel_ned_m_s, math.atan2(d[1], d[0]), None)
        return target

    def _mode_logic(self) -> None:
        s = self.body.state
        if not self.armed:
            return
        if (
            self.body.on_ground
            and self.mode in (M.LAND, M.RTL)
            and (self.t_s - self.armed_t_s > 1.0)
        ):
            self.disarm("landed")
            return
        if (
            self.body.on_ground
            and not self.body.taking_off
            and (self.target.pos_ned_m is None or self.target.pos_ned_m[2] > -0.5)
            and self.t_s - self.armed_t_s > self.params["DISARM_DELAY"]
            and self.params["DISARM_DELAY"] > 0
        ):
            self.disarm("auto")  # auto-disarm on the ground, as DISARM_DELAY
            return
        est, _, att = self.estimate()
        if (
            self.mode == M.GUIDED
            and self.target_expires
            and (self.t_s - self.target_t_s > self.params["GUID_TIMEOUT"])
        ):
            # velocity targets expire: decelerate to a hover; a yaw rate becomes a yaw hold
            yaw = self.target.yaw_rad if self.target.yaw_rad is not None else s.yaw_rad
            self.target = Target(None, np.zeros(3), yaw, None)
            self.target_expires = False
        elif self.mode == M.LAND:
            self._land(est)
        elif self.mode == M.RTL:
            self._rtl(est)
        elif self.mode == M.FOLLOW:
            tgt = self.follow.target(self)
            if tgt is None:
                if self.target.pos_ned_m is None:
                    self.hold_here()
            else:
                self.target = tgt

    def _land(self, est: np.ndarray) -> None:
        """LAND: hold the horizontal position where it began, descend at the landing speed."""
        p = self.params
        alt = -est[2]
        speed = p["LAND_SPEED"] if alt < p["LAND_ALT_LOW"] / 100.0 else p["WPNAV_SPEED_DN"]
        if self._land_xy is None:
            self._land_xy = (float(est[0]), float(est[1]))
        self.target = Target(
            np.array([self._land_xy[0], self._land_xy[1], est[2]]),
            np.array([0.0, 0.0, speed / 100.0]),
            self.body.state.yaw_rad,
        )

    def _rtl(self, est: np.ndarray) -> None:
        p = self.params
        rtl_alt = max(p["RTL_ALT"] / 100.0, 2.0)
        dist = math.hypot(est[0], est[1])
        if self._rtl_stage == "climb":
            target_alt = max(rtl_alt, -est[2])
            self.target = Target(
                np.array([est[0], est[1], -target_alt]), None, self.body.state.yaw_rad
            )
            self._rtl_target_alt = target_alt
            if -est[2] >= target_alt - 0.5 or dist < 2.0:
                self._rtl_stage = "return"
        if self._rtl_stage == "return":
            self.target = Target(
                np.array([0.0, 0.0, -self._rtl_target_alt]), None, None, None, True
            )
            if dist < max(p["WPNAV_RADIUS"] / 100.0, 1.0):
                self._rtl_stage = "loiter"
                self._rtl_loiter_s = self.t_s
                self.target = Target(
                    np.array([0.0, 0.0, -self._rtl_target_alt]), None, self.body.state.yaw_rad
                )
        if self._rtl_stage == "loiter" and (
            self.t_s - self._rtl_loiter_s >= p["RTL_LOIT_TIME"] / 1000.0
        ):
            self._rtl_stage = "land"
        if self._rtl_stage == "land":
            self._land(est)

    # ------------------------------------------------------------- estimate
    def estimate(self) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
        """What the autopilot's EKF publishes: (pos NED m, vel NED m/s, (roll, pitch, yaw))."""
        if self._est is None:
            s = self.body.state
            sn = self.sensors
            if sn.est_valid:
                pos, vel = sn.est_pos_ned_m, sn.est_vel_ned_m_s
            else:
                pos, vel = s.pos_ned_m, s.vel_ned_m_s
            att = (
                s.roll_rad + sn.att_err_rad[0],
                s.pitch_rad + sn.att_err_rad[1],
                (s.yaw_rad + sn.att_err_rad[2] + math.pi) % (2 * math.pi) - math.pi,
            )
            self._est = (pos.copy(), vel.copy(), att)
        return self._est

    @property
    def has_mount(self) -> bool:
        """Whether a gimbal is configured (MNT1_TYPE ≠ 0); without one the camera is fixed."""
        return self.params["MNT1_TYPE"] != 0

    @property
    def battery_v(self) -> float:
        """Battery voltage now (V)."""
        return self.sensors.voltage_v

    @property
    def time_boot_ms(self) -> int:
        """Milliseconds since boot, as in MAVLink time_boot_ms fields."""
        return int(self.t_s * 1000.0)

    def geodetic(self, pos_ned: np.ndarray) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt AMSL m) of a local NED position.

        Within LINEAR_RANGE_M of home a second-order expansion of pymap3d's ned2geodetic
        about home (fitted once from pymap3d, error < 2 mm within the range) replaces the
        exact call, which costs ~0.4 ms; farther out the exact conversion is used.
        """
        n, e, d = float(pos_ned[0]), float(pos_ned[1]), float(pos_ned[2])
        if abs(n) < LINEAR_RANGE_M and abs(e) < LINEAR_RANGE_M and abs(d) < LINEAR_RANGE_M:
            (lat0, lon0, alt0), (dlat_n, dlon_e, c_n, c_e, c_ne) = self._lin
            k = 1.0 + d / EARTH_RADIUS_M  # fewer degrees per metre higher up
            return (
                lat0 + (dlat_n * n + c_ne * e * e) * k,
                lon0 + (dlon_e * e + c_n * n * e) * k,
                alt0 - d + c_e * (n * n + e * e),
            )
        h = self.home
        lat, lon, alt = pymap3d.ned2geodetic(n, e, d, h.lat_deg, h.lon_deg, h.alt_amsl_m)
        return float(lat), float(lon), float(alt)


LINEAR_RANGE_M = 1000.0
EARTH_RADIUS_M = 6.371e6


def _linearise(home: Home) -> tuple[tuple[float, float, float], tuple[float, ...]]:
    """Coefficients of the expansion used by :meth:`SimVehicle.geodetic`, from pymap3d."""
    lat0, lon0, alt0 = home.lat_deg, home.lon_deg, home.alt_amsl_m
    step = 500.0

    def f(n: float, e: float) -> tuple[float, float, float]:
        la, lo, al = pymap3d.ned2geodetic(n, e, 0.0, lat0, lon0, alt0)
        return float(la), float(lo), float(al)

    la_n, _, al_n = f(step, 0.0)
    la_s, _, _ = f(-step, 0.0)
    la_e, lo_e, _ = f(0.0, step)
    _, lo_w, _ = f(0.0, -step)
    _, lo_ne, _ = f(step, step)
    _, lo_se, _ = f(-step, step)
    dlat_n = (la_n - la_s) / (2 * step)
    dlon_e = (lo_e - lo_w) / (2 * step)
    c_ne = ((la_e - lat0) + (f(0.0, -step)[0] - lat0)) / (2 * step * step)  # lat vs e²
    c_n = ((lo_ne - lo_e) - (lo_se - lo_e)) / (2 * step * step)  # lon vs n·e
    c_e = (al_n - alt0) / (step * step)  # curvature drop
    return (lat0, lon0, alt0), (dlat_n, dlon_e, c_n, c_e, c_ne)
