"""The housekeeping protocols: parameters, missions, TIMESYNC, MAVFTP refusal, signing.

Parameters (GCS_Param.cpp): PARAM_REQUEST_LIST streams every PARAM_VALUE with its index
and the count (a few per step, as ArduPilot paces them) on the asking channel;
PARAM_REQUEST_READ by index, or by name with index −1 (unknown → no reply), answered on
the asking channel; PARAM_SET of a known name with a finite value sets it and sends
PARAM_VALUE with index 65535 to every active channel (GCS::send_parameter_value →
send_to_active_channels); unknown names are ignored.
Missions: MISSION_REQUEST_LIST of the mission and rally types is answered MISSION_COUNT 0
(the fence type is served by :mod:`.fence_store`); MISSION_ITEM(_INT)
with current = 2 is a guided destination (MAVProxy's ``guided``), answered MISSION_ACK.
MAVFTP is refused with a NAK so ground stations fall back to the parameter protocol.
Signing: SETUP_SIGNING stores the 32-byte key (all zeros turns signing off); with a key,
unsigned or badly signed packets are dropped (RADIO_STATUS excepted, as ArduPilot).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import guided
from chasecam.sim.vehicle import modes as M
from chasecam.sim.vehicle.params import param_type

if TYPE_CHECKING:
    from chasecam.sim.vehicle.channels import Channel
    from chasecam.sim.vehicle.vehicle import SimVehicle

PARAMS_PER_STEP = 20
FTP_NAK = 129
FTP_ERR_UNKNOWN_COMMAND = 9


class ParamServer:
    """Serves the vehicle's parameter table in a fixed (sorted) order."""

    def __init__(self, params: dict[str, float]) -> None:
        self.params = params
        self.names = sorted(params)
        self.index = {n: i for i, n in enumerate(self.names)}

    def value_msg(self, name: str, index: int) -> mavlink.MAVLink_message:
        """PARAM_VALUE of ``name`` (``index`` 65535 for a broadcast after PARAM_SET)."""
        return mavlink.MAVLink_param_value_message(
            name.encode(), float(self.params[name]), param_type(name), len(self.names), index
        )

    def handle(self, v: SimVehicle, msg: mavlink.MAVLink_message) -> None:
        """PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET."""
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            ch = v.rx_channel
            if ch is not None:
                ch.param_queue = list(range(len(self.names)))
        elif t == "PARAM_REQUEST_READ":
            idx = int(msg.param_index)
            if idx == -1:
                name = _name(msg.param_id)
                if name in self.index:
                    v.send(self.value_msg(name, self.index[name]))
            elif 0 <= idx < len(self.names):
                v.send(self.value_msg(self.names[idx], idx))
        elif t == "PARAM_SET":
            name = _name(msg.param_id)
            value = float(msg.param_value)
            if name not in self.index or not math.isfinite(value) or abs(value) > 1e7:
                return
            v.set_param(name, value)
            v.send_to_active_channels(self.value_msg(name, 65535))

    def step(self, v: SimVehicle, ch: Channel) -> None:
        """Send the next few PARAM_VALUEs of a PARAM_REQUEST_LIST running on ``ch``."""
        q = ch.param_queue
        if not q:
            return
        for _ in range(min(PARAMS_PER_STEP, len(q))):
            i = q.pop(0)
            ch.mav.send(self.value_msg(self.names[i], i))


def _name(raw: str | bytes) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode(errors="replace")
    return raw.split("\x00", 1)[0].strip()


def mission(v: SimVehicle, msg: mavlink.MAVLink_message) -> None:
    """Missions: an empty mission/fence/rally store, and guided destinations."""
    t = msg.get_type()
    src, comp = msg.get_srcSystem(), msg.get_srcComponent()
    if t == "MISSION_REQUEST_LIST":
        v.send(mavlink.MAVLink_mission_count_message(src, comp, 0, msg.mission_type))
    elif t in ("MISSION_ITEM", "MISSION_ITEM_INT"):
        if int(msg.current) != 2:
            v.send(
                mavlink.MAVLink_mission_ack_message(
                    src, comp, mavlink.MAV_MISSION_UNSUPPORTED, msg.mission_type
                )
            )
            return
        scale = 1e-7 if t == "MISSION_ITEM_INT" else 1.0
        ok = (
            v.mode == M.GUIDED
            and v.armed
            and not v.body.on_ground
            and guided.guided_waypoint(
                v, msg.x * scale, msg.y * scale, float(msg.z), int(msg.frame)
            )
        )
        v.send(
            mavlink.MAVLink_mission_ack_message(
                src,
                comp,
                mavlink.MAV_MISSION_ACCEPTED if ok else mavlink.MAV_MISSION_ERROR,
                msg.mission_type,
            )
        )
    elif t == "MISSION_CLEAR_ALL":
        v.send(
            mavlink.MAVLink_mission_ack_message(
                src, comp, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type
            )
        )


def timesync(v: SimVehicle, msg: mavlink.MAVLink_message) -> None:
    """Answer a TIMESYNC request: tc1 = own time (ns), ts1 echoed."""
    if int(msg.tc1) == 0:
        v.send(mavlink.MAVLink_timesync_message(int(v.t_s * 1e9), int(msg.ts1)))


def ftp_nak(v: SimVehicle, msg: mavlink.MAVLink_message) -> None:
    """Refuse every MAVFTP request (NAK, UnknownCommand)."""
    payload = bytearray(251)
    req = bytes(msg.payload)
    seq = (int.from_bytes(req[0:2], "little") + 1) & 0xFFFF if len(req) >= 2 else 0
    payload[0:2] = seq.to_bytes(2, "little")
    payload[2] = req[2] if len(req) > 2 else 0  # session
    payload[3] = FTP_NAK
    payload[4] = 1  # size of data: one error byte
    payload[5] = req[3] if len(req) > 3 else 0  # req_opcode
    payload[12] = FTP_ERR_UNKNOWN_COMMAND
    v.send(
        mavlink.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)
        )
    )


class Signing:
    """MAVLink2 signing state shared by the vehicle's transmitter and every link's parser."""

    def __init__(self) -> None:
        self.key: bytes | None = None
        self.timestamp = 0

    def setup(self, v: SimVehicle, key: bytes, initial_timestamp: int) -> None:
        """SETUP_SIGNING: store ``key`` (all zeros: signing off) on every parser."""
        self.key = None if not any(key) else bytes(key)
        self.timestamp = max(int(initial_timestamp), 0)
        for ch in v.channels.values():
            self.apply(ch.mav, outgoing=True)
        for parser in v.parsers.values():
            self.apply(parser, outgoing=False)

    def apply(self, mav: mavlink.MAVLink, outgoing: bool) -> None:
        """Configure one pymavlink MAVLink object for the current key."""
        mav.signing.secret_key = self.key
        mav.signing.timestamp = self.timestamp
        mav.signing.sign_outgoing = outgoing and self.key is not None
        mav.signing.allow_unsigned_callback = (
            None
            if self.key is None
            else (lambda _mav, msgid: msgid == mavlink.MAVLINK_MSG_ID_RADIO_STATUS)
        )
