"""The flight controller's fence as read over MAVLink (the mission protocol's fence items
and the FENCE_* parameters): what the companion's envelope must lie inside."""

from __future__ import annotations

from dataclasses import dataclass, field

# MAV_CMD of the fence items (common.xml), as ArduPilot's MissionItemProtocol_Fence.
FENCE_RETURN_POINT = 5000
POLYGON_VERTEX_INCLUSION = 5001
POLYGON_VERTEX_EXCLUSION = 5002
CIRCLE_INCLUSION = 5003
CIRCLE_EXCLUSION = 5004
FENCE_COMMANDS = (
    FENCE_RETURN_POINT,
    POLYGON_VERTEX_INCLUSION,
    POLYGON_VERTEX_EXCLUSION,
    CIRCLE_INCLUSION,
    CIRCLE_EXCLUSION,
)


@dataclass(frozen=True, slots=True)
class FenceItem:
    """One fence item: a polygon vertex (``param1`` = the polygon's vertex count), a
    circle (``param1`` = radius, m) or the return point; WGS84 degrees."""

    command: int
    lat_deg: float
    lon_deg: float
    param1: float = 0.0


@dataclass(frozen=True, slots=True)
class FcFence:
    """The flight controller's fence, or why it could not be read (``error``).

    ``params`` holds FENCE_ENABLE, FENCE_TYPE (bits: 1 max alt, 2 circle about home,
    4 polygons and circles of ``items``, 8 min alt), FENCE_ACTION, FENCE_ALT_MAX,
    FENCE_ALT_MIN, FENCE_RADIUS and FENCE_MARGIN, in ArduPilot's units (m).
    """

    stamp_s: float
    params: dict[str, float] = field(default_factory=dict)
    items: tuple[FenceItem, ...] = ()
    error: str = ""

    @property
    def enabled(self) -> bool:
        """Whether the flight controller enforces its fence (FENCE_ENABLE ≠ 0)."""
        return bool(self.params.get("FENCE_ENABLE", 0.0))

    @property
    def type_bits(self) -> int:
        """FENCE_TYPE."""
        return int(self.params.get("FENCE_TYPE", 0.0))
