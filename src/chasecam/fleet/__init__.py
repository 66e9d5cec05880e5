"""Fleets: several companions on one subject, over Zenoh (issue #18).

:class:`FleetLink` joins the companion's in-process bus to its peers': it publishes this
vehicle's :class:`~chasecam.msgs.fleet.PeerState` on ``chasecam/<vehicle>/state`` and
puts every peer's on the local bus (``fleet/peer``), converted to this vehicle's NED frame
and clock; peers that join, leave or send what cannot be read are said (``events``) and
counted.
"""

from chasecam.fleet.codec import WIRE_VERSION, FleetDecodeError, decode, encode
from chasecam.fleet.config import FleetConfig
from chasecam.fleet.link import FleetLink

__all__ = ["WIRE_VERSION", "FleetConfig", "FleetDecodeError", "FleetLink", "decode", "encode"]
