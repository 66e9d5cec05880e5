"""The vehicle's MAVLink channels: one per link, as ArduPilot's GCS_MAVLINK per serial port.

Each channel (:class:`Channel`) has what ArduPilot keeps per ``GCS_MAVLINK`` instance
(GCS_Common.cpp): its own packet sequence (``mavlink_status_t`` per channel), its own
message intervals and stream rates (``set_message_interval`` / ``handle_request_data_stream``
/ the deferred-message buckets, and the ``SRn_*`` parameters of serial port *n*), its own
parameter-list queue (``_queued_parameter``), the messages asked for by REQUEST_MESSAGE
(``send_message(id)`` on that channel) and its outbox. What decides where a packet goes:

- a reply (COMMAND_ACK, MESSAGE_INTERVAL, PARAM_VALUE answering a read or a list, MISSION_*,
  TIMESYNC, MAVFTP, the message asked for by REQUEST_MESSAGE) goes only to the channel the
  request came from (``mavlink_msg_*_send(chan, …)``);
- HEARTBEAT is each channel's own deferred message: every channel sends it, whether or
  not anything was ever received on it (a ground station finds the vehicle by it);
- PARAM_VALUE after a PARAM_SET goes to every *active* channel (``GCS::send_parameter_value``
  → ``send_to_active_channels``); a channel is active once a packet other than RADIO /
  RADIO_STATUS arrived on it (``GCS_MAVLINK::packetReceived`` sets ``mavlink_active``) —
  nothing else makes a channel active, so a ``udpout`` endpoint is not active until its
  client speaks;
- STATUSTEXT goes to every active or *streaming* channel (``GCS::send_textv``:
  ``active_channel_mask() | streaming_channel_mask()``, streaming = a stream other than the
  heartbeat is scheduled), and to every channel before the first telemetry update.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle.telemetry import Streams

# messages that do not make a channel active (GCS_MAVLINK::packetReceived)
NOT_ACTIVATING = frozenset({"RADIO", "RADIO_STATUS"})


class Channel:
    """One MAVLink channel of the vehicle: packer, streams, queues and outbox.

    Parameters
    ----------
    link : int
        The link number the vehicle's caller uses for it (``receive(data, link=…)``).
    sysid : int
        The vehicle's system id (the channel packs as component 1).
    """

    def __init__(self, link: int, sysid: int) -> None:
        self.link = link
        self.packets: list[bytes] = []
        self.mav = mavlink.MAVLink(self, srcSystem=sysid, srcComponent=1)
        self.streams = Streams()
        self.active = False
        self.param_queue: list[int] = []
        self.once: list[int] = []

    def write(self, data: bytes) -> None:
        """pymavlink's file-like sink: one packed packet per call."""
        self.packets.append(bytes(data))

    @property
    def streaming(self) -> bool:
        """Whether a stream other than the heartbeat is scheduled (``is_streaming()``)."""
        iv = self.streams.intervals_s
        return len(iv) > (1 if 0 in iv else 0)

    def drain(self) -> list[bytes]:
        """Packets queued since the last call."""
        out = self.packets
        self.packets = []
        return out
