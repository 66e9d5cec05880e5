"""The safety envelope (DESIGN §6): every setpoint passes through here.

A position target is pulled inside the geofence circle minus its margin, and into the
altitude band; a non-finite wish becomes ``None`` (the caller holds instead). The limits
are the companion's own, set at or inside the flight controller's fence.

The altitude band is measured from home (``alt_reference: home``, the default) or from
the terrain under the setpoint (``terrain``: the companion's terrain map, so a chase
down a ski slope may go far below home but never closer than ``alt_min_m`` to the
snow). With a terrain map and the home reference the setpoint is, in addition, kept
``alt_min_m`` above the terrain; where that floor is above ``alt_max_m`` (a hill higher
than the band) the floor wins: clearance from the ground before the ceiling. Setpoints
stay relative-altitude to home on the wire.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.schema import param

# How far ahead a velocity feed-forward is projected: the vehicle's position loop
# (PSC_POSXY_P ≈ 1/s) lets it run on about v × 1 s past a target that stops.
FEEDFORWARD_LOOKAHEAD_S = 2.0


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
    alt_reference: str = param(
        "home",
        choices=("home", "terrain"),
        doc="alt_min_m/alt_max_m are heights above home, or above the terrain under the "
        "setpoint (needs the companion's terrain map).",
    )


class Envelope:
    """Clamps position setpoints into the fence and the altitude band.

    Parameters
    ----------
    cfg : EnvelopeConfig
    ground_fn : callable, optional
        Terrain height above home (up, m) at (north, east); needed by ``terrain``.
    """

    def __init__(
        self, cfg: EnvelopeConfig, ground_fn: Callable[[float, float], float] | None = None
    ) -> None:
        if cfg.alt_reference == "terrain" and ground_fn is None:
            raise ValueError(
                "envelope: alt_reference terrain needs a terrain map (companion.terrain_file)"
            )
        self.ground_fn = ground_fn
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
        lo, hi = self.band_up_m(out[0], out[1])
        out[2] = -max(min(max(-p[2], lo), hi), lo)
        return out

    def feedforward(
        self,
        wished_ned_m: NDArray[np.float64],
        safe_ned_m: NDArray[np.float64],
        vel_ned_m_s: NDArray[np.float64] | None,
        lookahead_s: float = FEEDFORWARD_LOOKAHEAD_S,
    ) -> NDArray[np.float64] | None:
        """The velocity to send with the position ``safe_ned_m`` (``clamp(wished_ned_m)``).

        None when there is none, when it is not finite, when the position was clamped (at
        the fence or the altitude band the vehicle must stop at the position, not run on
        past it), or when the position projected ``lookahead_s`` ahead along it leaves
        the envelope: velocity setpoints are projected ahead and checked too (DESIGN §6).
        """
        if vel_ned_m_s is None:
            return None
        v = np.asarray(vel_ned_m_s, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            return None
        if not np.allclose(safe_ned_m, wished_ned_m, atol=0.01):
            return None
        if not self.contains(np.asarray(safe_ned_m, dtype=float) + lookahead_s * v):
            return None
        return v

    def band_up_m(self, n_m: float, e_m: float) -> tuple[float, float]:
        """Lowest and highest allowed setpoint at (n, e), m up from home."""
        c = self.cfg
        if self.ground_fn is None:
            return c.alt_min_m, c.alt_max_m
        g = float(self.ground_fn(n_m, e_m))
        if not math.isfinite(g):
            g = 0.0
        if c.alt_reference == "terrain":
            return g + c.alt_min_m, g + c.alt_max_m
        return max(c.alt_min_m, g + c.alt_min_m), c.alt_max_m

    def contains(self, pos_ned_m: NDArray[np.float64]) -> bool:
        """Whether ``pos_ned_m`` is inside the envelope (with a 1 cm tolerance)."""
        p = np.asarray(pos_ned_m, dtype=float)
        c = self.cfg
        if not (np.all(np.isfinite(p)) and p.shape == (3,)):
            return False
        lo, hi = self.band_up_m(p[0], p[1])
        return bool(
            math.hypot(p[0], p[1]) <= c.fence_radius_m - c.fence_margin_m + 0.01
            and lo - 0.01 <= -p[2] <= max(hi, lo) + 0.01
        )
