"""Fence items as shapes in NE metres about home: the configured ones and the FC's."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import pymap3d

from chasecam.msgs.fence import (
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    POLYGON_VERTEX_EXCLUSION,
    POLYGON_VERTEX_INCLUSION,
    FcFence,
    FenceItem,
)
from chasecam.planning.geofence import Shape, circle, polygon

if TYPE_CHECKING:
    from chasecam.planning.envelope import EnvelopeConfig

__all__ = ["config_shapes", "fc_shapes", "fence_item_shapes"]


def _ned(home: tuple[float, float, float], lat: float, lon: float) -> tuple[float, float]:
    n, e, _ = pymap3d.geodetic2ned(lat, lon, home[2], *home)
    return float(n), float(e)


def config_shapes(
    cfg: EnvelopeConfig, home: tuple[float, float, float] | None
) -> tuple[list[Shape], bool]:
    """The configured fence items as shapes (NE m about home), and whether some lat/lon
    items had to be left out because home is not yet known."""
    shapes = [circle((0.0, 0.0), cfg.fence_radius_m, True)]
    missing = False

    def pts(raw: Sequence[tuple[float, float]], frame: str) -> list[tuple[float, float]] | None:
        nonlocal missing
        if frame == "ned":
            return [(float(a), float(b)) for a, b in raw]
        if home is None:
            missing = True
            return None
        return [_ned(home, a, b) for a, b in raw]

    if cfg.polygon:
        p = pts(cfg.polygon, cfg.polygon_frame)
        if p is not None:
            shapes.append(polygon(p, True))
    for z in cfg.exclusions:
        if z.kind == "circle":
            c = pts([z.centre], z.frame)
            if c is not None:
                shapes.append(circle(c[0], z.radius_m, False))
        else:
            p = pts(z.vertices, z.frame)
            if p is not None:
                shapes.append(polygon(p, False))
    return shapes, missing


def fence_item_shapes(items: Sequence[FenceItem], home: tuple[float, float, float]) -> list[Shape]:
    """The polygons and circles of a flight controller's fence items (NE m about home).

    Consecutive vertex items of one kind make one polygon of ``param1`` vertices, as
    ArduPilot's AC_PolyFence_loader stores them.

    Raises
    ------
    ValueError
        On a malformed polygon (a vertex count that does not match its run).
    """
    shapes: list[Shape] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            c = _ned(home, it.lat_deg, it.lon_deg)
            shapes.append(circle(c, it.param1, it.command == CIRCLE_INCLUSION))
            i += 1
        elif it.command in (POLYGON_VERTEX_INCLUSION, POLYGON_VERTEX_EXCLUSION):
            k = int(it.param1)
            run = items[i : i + k]
            if k < 3 or len(run) < k or any(r.command != it.command for r in run):
                raise ValueError(f"fence item {i}: a polygon of {k} vertices is malformed")
            v = [_ned(home, r.lat_deg, r.lon_deg) for r in run]
            shapes.append(polygon(v, it.command == POLYGON_VERTEX_INCLUSION))
            i += k
        else:
            i += 1  # the return point bounds nothing
    return shapes


def fc_shapes(fc: FcFence, home: tuple[float, float, float]) -> list[Shape]:
    """What the flight controller enforces horizontally (nothing when it is disabled)."""
    if not fc.enabled:
        return []
    out: list[Shape] = []
    if fc.type_bits & 2:
        out.append(circle((0.0, 0.0), fc.params.get("FENCE_RADIUS", 300.0), True))
    if fc.type_bits & 4:
        out.extend(fence_item_shapes(fc.items, home))
    return out
