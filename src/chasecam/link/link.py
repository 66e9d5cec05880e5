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

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.link import setpoints
from chasecam.link.beacon import decode_beacon
from chasecam.link.camera_protocol import CAMERA_COMPID, CameraProtocol
from chasecam.link.clock_sync import ClockSync
from chasecam.link.commands import ALL_COMMANDS, Commands
from chasecam.link.fc_params import FcParams
from chasecam.link.fence import FenceReader
from chasecam.link.params import KIND as SET_PARAM
from chasecam.link.params import ParamWriter
from chasecam.link.streams import RETRY_S, StreamKeeper
from chasecam.link.telemetry import Telemetry
from chasecam.msgs import CommandRequest, Event, GimbalCommand, Setpoint
from chasecam.msgs import topics as T

COMPANION_COMPID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
GUIDED = 4
NOT_AN_AUTOPILOT = (
    mavlink.MAV_TYPE_GCS,
    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    mavlink.MAV_TYPE_GIMBAL,
    mavlink.MAV_TYPE_CAMERA,
    mavlink.MAV_TYPE_ADSB,
)


class _Sink:
    """File-like object pymavlink writes into: one packet per write."""

    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.packets.append(bytes(data))


class MavLinkCore:
    """Companion-side MAVLink protocol engine: a small facade over its parts, as MAVSDK
    splits its plugins — :class:`~chasecam.link.telemetry.Telemetry` (vehicle and gimbal
    state), :class:`~chasecam.link.commands.Commands` (commands, ACKs, retries, consent),
    :mod:`~chasecam.link.setpoints` (setpoints and gimbal targets on the wire),
    :class:`~chasecam.link.streams.StreamKeeper` (the streams it asks for) and
    :class:`~chasecam.link.clock_sync.ClockSync` (boot time → pipeline time).

    Parameters
    ----------
    bus : Bus
        Where telemetry is published and setpoints/commands are read from.
    clock : Clock
        Pipeline time source.
    target_sysid : int
        The vehicle's system id (the companion shares it); 0: the first autopilot heard.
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
        self.clock = clock
        self.beacon_sysid = beacon_sysid
        self.beacon_h_acc_m = beacon_h_acc_m
        self.beacon_fixes = 0
        self.sysid = target_sysid
        self._sink = _Sink()
        self.mav = mavlink.MAVLink(
            self._sink, srcSystem=target_sysid, srcComponent=COMPANION_COMPID
        )
        self.rx = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
        self.rx.robust_parsing = True
        if signing_key is not None:
            if len(signing_key) != 32:
                raise ValueError("MAVLink2 signing key must be 32 bytes")
            for m in (self.mav, self.rx):
                m.signing.secret_key = signing_key
                m.signing.link_id = 0
                m.signing.timestamp = 0
            self.mav.signing.sign_outgoing = True
            self.rx.signing.allow_unsigned_callback = lambda _mav, _msgid: False
        self.gimbal_protocol = "v2"  # v2, mount_control or none
        self.sync = ClockSync(timesync)
        self.telemetry = Telemetry(bus, clock, self.sync)
        self.streams = StreamKeeper()
        self.fc_params = FcParams()
        ok = frozenset(ALL_COMMANDS | {SET_PARAM} if allowed is None else allowed)
        self.commands = Commands(bus, clock, self._command_long, ok)
        self.params = ParamWriter(bus, clock, self.mav, ok)
        self.params.target_sysid = target_sysid
        self._next_hb_s = 0.0
        self._home_next_s = 0.0
        self.rx_bad = 0
        self.sent_setpoints = 0
        self.refused_setpoints = 0
        self.camera: CameraProtocol | None = None
        # the flight controller's fence, read once when enabled (link/fence.py)
        self.fence = FenceReader(bus, clock, self.mav.send, lambda: (self.sysid, 1))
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

    # ------------------------------------------------------------- state
    @property
    def home(self) -> tuple[float, float, float] | None:
        """The vehicle's home (lat, lon deg, alt m AMSL), once it has told us."""
        return self.telemetry.home

    @property
    def heartbeat_seen_s(self) -> float | None:
        """When the autopilot's last heartbeat arrived (pipeline s)."""
        return self.telemetry.heartbeat_seen_s

    @property
    def system_status(self) -> int:
        """The autopilot's last HEARTBEAT system_status."""
        return self.telemetry.system_status

    @property
    def time_offset_s(self) -> float | None:
        """Pipeline time minus the vehicle's boot time, s (earliest-arrival estimate)."""
        return self.sync.time_offset_s

    @property
    def link_rtt_s(self) -> float | None:
        """The last TIMESYNC round trip, s."""
        return self.sync.link_rtt_s

    @property
    def allowed(self) -> frozenset[str]:
        """The command kinds the deployment consents to."""
        return self.commands.allowed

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

    def _handle(self, msg: mavlink.MAVLink_message) -> None:
        self.streams.seen(msg.get_msgId())
        t = msg.get_type()
        if t == "COMMAND_ACK":
            if msg.command in (
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                mavlink.MAV_CMD_REQUEST_MESSAGE,
            ):
                return  # streams count as set up once their messages arrive
            self.commands.on_ack(int(msg.command), int(msg.result))
        elif self.fence.handle(msg):
            return
        elif t == "PARAM_VALUE":
            self.params.on_value(msg)  # the echo of our PARAM_SET (link/params.py)
            self.fc_params.handle(msg)  # the shaping parameters read (link/fc_params.py)
        elif t == "TIMESYNC":
            if msg.tc1 == 0:  # the vehicle asks: answer with our time
                self.mav.timesync_send(int(self.clock.now_s() * 1e9), int(msg.ts1))
            else:
                self.sync.on_reply(int(msg.tc1), int(msg.ts1), self.clock.now_s())
        else:
            self.telemetry.handle(msg)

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
            self.params.target_sysid = self.sysid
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

    def _handle_beacon(self, msg: mavlink.MAVLink_message) -> None:
        """A position report from another system: the subject's phone, if it is one."""
        if self.beacon_sysid < 0:
            return
        fix = decode_beacon(msg, self.clock.now_s(), self.beacon_h_acc_m)
        if fix is not None:
            self.beacon_fixes += 1
            self.bus.publish(T.BEACON, fix)

    # ----------------------------------------------------------- periodic
    def tick(self, now_s: float) -> None:
        """Heartbeat, TIMESYNC, stream requests, home request and command retries
        (call ≥ 10 Hz)."""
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
        self.fence.start()
        self.fence.tick(now_s)
        ts1 = self.sync.request(now_s)
        if ts1 is not None:
            self.mav.timesync_send(0, ts1)
        wanted, said = self.streams.due(now_s)
        for mid, interval in wanted:
            self._command_long(
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [mid, interval * 1e6, 0, 0, 0, 0, 0]
            )
        for text in said:
            self.bus.publish(T.EVENT, Event(now_s, "link", text, "warning"))
        if self.home is None and now_s >= self._home_next_s:
            self._command_long(
                mavlink.MAV_CMD_REQUEST_MESSAGE,
                [mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0],
            )
            self._home_next_s = now_s + RETRY_S
        for name in self.fc_params.due(now_s):
            self.mav.param_request_read_send(self.sysid, 1, name.encode(), -1)
        self.commands.retry(now_s, self.mav.send)
        self.params.retry(now_s)

    # ------------------------------------------------------------ outgoing
    def _command_long(
        self, cmd: int, params: list[float], confirmation: int = 0
    ) -> mavlink.MAVLink_message:
        msg = mavlink.MAVLink_command_long_message(self.sysid, 1, cmd, confirmation, *params)
        self.mav.send(msg)
        return msg

    def request(self, req: CommandRequest) -> None:
        """Send a command for ``req`` (if consented to); its CommandResult follows."""
        if req.kind == SET_PARAM:
            self.params.request(req)
            return
        self.commands.request(req)

    def send_setpoint(self, sp: Setpoint) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT for ``sp``, range-checked; ``time_boot_ms`` is
        its source frame's capture time on the vehicle's clock."""
        if self.home is None:
            self.refused_setpoints += 1
            return
        why = setpoints.send_setpoint(
            self.mav, self.sysid, self.home, sp, self.sync.boot_ms(sp.source_stamp_s)
        )
        if why:
            self.refused_setpoints += 1
            self.bus.publish(T.EVENT, Event(self.clock.now_s(), "setpoint_refused", why, "error"))
            return
        self.sent_setpoints += 1

    def send_gimbal(self, cmd: GimbalCommand) -> None:
        """The gimbal's target by ``gimbal_protocol`` (see :func:`setpoints.send_gimbal`)."""
        setpoints.send_gimbal(self._command_long, self.gimbal_protocol, cmd)

    def send_statustext(self, text: str, severity: str = "info") -> None:
        """STATUSTEXT to the ground station (at most 50 characters, as MAVLink carries)."""
        sev = {
            "error": mavlink.MAV_SEVERITY_ERROR,
            "warning": mavlink.MAV_SEVERITY_WARNING,
        }.get(severity, mavlink.MAV_SEVERITY_INFO)
        data = text.encode("ascii", errors="replace")[:50]
        self.mav.statustext_send(sev, data)
