"""The safety envelope (DESIGN §6): every setpoint passes through here.

A position target is pulled inside the geofence circle minus its margin, and into the
altitude band; a non-finite wish becomes ``None`` (the caller holds instead). The limits
are the companion's own, set at or inside the flight controller's fence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.schema import param


@dataclass(frozen=True)
class EnvelopeConfig:
    """Geofence and altitude band for the companion's setpoints."""

    fence_radius_m: float = param(
        300.0, unit="m", lo=10.0, hi=100000.0, doc="Circular fence about home."
    )
    fence_margin_m: float = param(
        5.0, unit="m", lo=0.0, hi=1000.0, doc="Stay this far inside the fence."
    )
    alt_min_m: float = param(4.0, unit="m", lo=0.5, hi=1000.0, doc="Lowest setpoint above home.")
    alt_max_m: float = param(
        100.0, unit="m", lo=1.0, hi=10000.0, doc="Highest setpoint above home."
    )


class Envelope:
    """Clamps position setpoints into the fence and the altitude band."""

    def __init__(self, cfg: EnvelopeConfig) -> None:
        if cfg.alt_min_m >= cfg.alt_max_m:
            raise ValueError("envelope: alt_min_m must be below alt_max_m")
        if cfg.fence_margin_m >= cfg.fence_radius_m:
            raise ValueError("envelope: fence_margin_m must be smaller than fence_radius_m")
        self.cfg = cfg

    def clamp(self, pos_ned_m: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The nearest allowed position to ``pos_ned_m``, or None when it is not finite."""
        p = np.asarray(pos_ned_m, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return None
        c = self.cfg
        r_max = c.fence_radius_m - c.fence_margin_m
        r = math.hypot(p[0], p[1])
        out = p.copy()
        if r > r_max:
            out[:2] *= r_max / r
        out[2] = -min(max(-p[2], c.alt_min_m), c.alt_max_m)
        return out

    def contains(self, pos_ned_m: NDArray[np.float64]) -> bool:
        """Whether ``pos_ned_m`` is inside the envelope (with a 1 cm tolerance)."""
        p = np.asarray(pos_ned_m, dtype=float)
        c = self.cfg
        return bool(
            np.all(np.isfinite(p))
            and math.hypot(p[0], p[1]) <= c.fence_radius_m - c.fence_margin_m + 0.01
            and c.alt_min_m - 0.01 <= -p[2] <= c.alt_max_m + 0.01
        )
