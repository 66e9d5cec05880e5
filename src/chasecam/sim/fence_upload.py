"""A ground station uploading the scenario's fence to the vehicle with the mission protocol.

``vehicle.fence`` items (NE metres about home, or lat/lon) become MAV_CMD_NAV_FENCE_*
items and travel as a ground station (sysid 255) sends them: MISSION_COUNT (mission_type
FENCE), then a MISSION_ITEM_INT for every MISSION_REQUEST_INT, until MISSION_ACK — on a
link of the vehicle's own that exists only for the upload.
"""

from __future__ import annotations

from collections.abc import Sequence

import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs.fence import (
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    POLYGON_VERTEX_EXCLUSION,
    POLYGON_VERTEX_INCLUSION,
    FenceItem,
)
from chasecam.sim.config import FenceItemConfig
from chasecam.sim.vehicle.channels import Channel
from chasecam.sim.vehicle.vehicle import SimVehicle

GCS_FENCE_LINK = 7
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
_KINDS = {
    "polygon_inclusion": POLYGON_VERTEX_INCLUSION,
    "polygon_exclusion": POLYGON_VERTEX_EXCLUSION,
    "circle_inclusion": CIRCLE_INCLUSION,
    "circle_exclusion": CIRCLE_EXCLUSION,
}


def fence_items(
    cfg: Sequence[FenceItemConfig], home: tuple[float, float, float]
) -> list[FenceItem]:
    """The MAVLink fence items of the scenario's ``vehicle.fence`` (home: lat, lon, alt)."""

    def ll(p: tuple[float, float], frame: str) -> tuple[float, float]:
        if frame == "latlon":
            return float(p[0]), float(p[1])
        lat, lon, _ = pymap3d.ned2geodetic(p[0], p[1], 0.0, *home)
        return float(lat), float(lon)

    out: list[FenceItem] = []
    for c in cfg:
        cmd = _KINDS[c.kind]
        if c.kind.startswith("polygon"):
            for v in c.vertices:
                out.append(FenceItem(cmd, *ll(v, c.frame), float(len(c.vertices))))
        else:
            out.append(FenceItem(cmd, *ll(c.centre, c.frame), c.radius_m))
    return out


def upload_fence(vehicle: SimVehicle, items: Sequence[FenceItem]) -> None:
    """Upload ``items`` as a ground station would; ValueError naming the refusal."""
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = mavlink.MAVLink(None, srcSystem=0, srcComponent=0)
    vehicle.channels[GCS_FENCE_LINK] = Channel(GCS_FENCE_LINK, vehicle.sysid)
    try:
        out = [mavlink.MAVLink_mission_count_message(vehicle.sysid, 1, len(items), FENCE)]
        for _ in range(4 * len(items) + 10):
            vehicle.receive(b"".join(m.pack(gcs) for m in out), link=GCS_FENCE_LINK)
            out = []
            for raw in vehicle.drain_packets(GCS_FENCE_LINK):
                for msg in parser.parse_buffer(raw) or []:
                    t = msg.get_type()
                    if t == "MISSION_REQUEST_INT" and msg.mission_type == FENCE:
                        it = items[int(msg.seq)]
                        out.append(
                            mavlink.MAVLink_mission_item_int_message(
                                vehicle.sysid,
                                1,
                                int(msg.seq),
                                mavlink.MAV_FRAME_GLOBAL,
                                it.command,
                                0,
                                0,
                                it.param1,
                                0.0,
                                0.0,
                                0.0,
                                int(round(it.lat_deg * 1e7)),
                                int(round(it.lon_deg * 1e7)),
                                0.0,
                                FENCE,
                            )
                        )
                    elif t == "MISSION_ACK" and msg.mission_type == FENCE:
                        if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                            name = mavlink.enums["MAV_MISSION_RESULT"][msg.type].name
                            raise ValueError(f"vehicle.fence: the vehicle refused it ({name})")
                        return
        raise ValueError("vehicle.fence: the upload did not finish")
    finally:
        del vehicle.channels[GCS_FENCE_LINK]
        vehicle.parsers.pop(GCS_FENCE_LINK, None)
