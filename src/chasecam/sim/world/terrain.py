"""Terrain height above home, and the road actors can follow.

Heights are "up" metres above home (the NED z of the ground is ``-height_m``). Three
shapes: flat; a planar ski slope (one plane inclined by ``slope_deg``, at home's height
``slope_start_m`` up the fall line from home, so it is exact for the homography); gentle
procedural hills (a sum of two tilted sinusoids, height 0 at home).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from chasecam.sim.config import RoadConfig, WorldConfig


class Terrain:
    """Ground height as a function of (north, east).

    Parameters
    ----------
    cfg : WorldConfig
        ``terrain``, ``slope_deg``, ``downhill_deg``, ``slope_start_m``, hill shape.
    """

    def __init__(self, cfg: WorldConfig) -> None:
        self.kind = cfg.terrain
        self.tan_slope = math.tan(math.radians(cfg.slope_deg))
        a = math.radians(cfg.downhill_deg)
        self.downhill_ne = np.array([math.cos(a), math.sin(a)])
        self.slope_start_m = cfg.slope_start_m
        self.amp_m = cfg.hills_amplitude_m
        self.k_rad_m = 2 * math.pi / cfg.hills_wavelength_m

    @property
    def is_planar(self) -> bool:
        """True when one plane (flat, or the inclined part of the slope) is the whole ground."""
        return self.kind in ("flat", "slope")

    def height_m(
        self, n_m: NDArray[np.float64] | float, e_m: NDArray[np.float64] | float
    ) -> NDArray[np.float64]:
        """Ground height above home at (n, e), m (vectorised)."""
        n = np.asarray(n_m, dtype=float)
        e = np.asarray(e_m, dtype=float)
        if self.kind == "flat":
            return np.zeros(np.broadcast(n, e).shape)
        if self.kind == "slope":
            d = n * self.downhill_ne[0] + e * self.downhill_ne[1] - self.slope_start_m
            return -self.tan_slope * d
        k = self.k_rad_m
        h = np.sin(k * n) * np.cos(0.7 * k * e) + 0.5 * np.sin(0.6 * k * (n + e) + 1.0)
        return self.amp_m * (h - 0.5 * math.sin(1.0))

    def height_bounds_m(self) -> tuple[float, float]:
        """Lowest and highest ground of the height map, m (the slab a ray must cross)."""
        if self.kind != "hills":
            raise ValueError("height_bounds_m: only the hills terrain is a height map")
        off = 0.5 * math.sin(1.0)
        return self.amp_m * (-1.5 - off), self.amp_m * (1.5 - off)

    def plane_G(self, tex_m_per_px: float) -> NDArray[np.float64]:
        """4×3 map from texture pixel (u, v, 1) to homogeneous NED (n, e, z, 1) on the plane.

        The texture is laid by horizontal position: texture pixel (u, v) lies at n = −v·s,
        e = u·s (north up in the texture); z follows the inclined plane of the slope.
        """
        s = tex_m_per_px
        G = np.array([[0.0, -s, 0.0], [s, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        if self.kind == "slope":
            dn, de = self.downhill_ne
            t = self.tan_slope
            # z = +tan·(d·(n, e) − start) (down is positive in NED)
            G[2] = [t * de * s, -t * dn * s, -t * self.slope_start_m]
        return G

    def plane_normal_down(self) -> NDArray[np.float64]:
        """Unit normal of the ground plane pointing into the ground (NED)."""
        if self.kind != "slope":
            return np.array([0.0, 0.0, 1.0])
        dn, de = self.downhill_ne
        nrm = np.array([-self.tan_slope * dn, -self.tan_slope * de, 1.0])
        return nrm / np.linalg.norm(nrm)


class Road:
    """A closed winding loop: r(θ) = R + A·sin(kθ) about a centre; param is arc length.

    Parameters
    ----------
    cfg : RoadConfig
        Shape of the loop.
    """

    def __init__(self, cfg: RoadConfig) -> None:
        self.cfg = cfg
        th = np.linspace(0.0, 2 * math.pi, 4097)
        r = cfg.radius_m + cfg.wobble_m * np.sin(cfg.lobes * th)
        n = cfg.centre_n_m + r * np.cos(th)
        e = cfg.centre_e_m + r * np.sin(th)
        self.pts_ne_m = np.stack([n, e], axis=1)
        seg = np.hypot(np.diff(n), np.diff(e))
        self.s_m = np.concatenate([[0.0], np.cumsum(seg)])
        self.length_m = float(self.s_m[-1])
        hd = np.arctan2(np.diff(e), np.diff(n))
        self._heading = np.unwrap(np.concatenate([hd, hd[:1]]))
        dh = np.gradient(self._heading, self.s_m)
        self._curv = np.abs(dh)

    def pose(self, s_m: float) -> tuple[NDArray[np.float64], float, float]:
        """Point (n, e) m, heading rad and |curvature| 1/m at arc length ``s_m`` (wraps)."""
        s = s_m % self.length_m
        i = int(np.searchsorted(self.s_m, s, side="right")) - 1
        i = min(max(i, 0), len(self.s_m) - 2)
        f = (s - self.s_m[i]) / max(self.s_m[i + 1] - self.s_m[i], 1e-9)
        p = self.pts_ne_m[i] + f * (self.pts_ne_m[i + 1] - self.pts_ne_m[i])
        h = float(self._heading[i] + f * (self._heading[i + 1] - self._heading[i]))
        return p, h, float(self._curv[i])

    def max_curvature_ahead(self, s_m: float, ahead_m: float) -> float:
        """Largest |curvature| over the next ``ahead_m`` of road, 1/m."""
        k = 0.0
        for d in np.linspace(0.0, ahead_m, 9):
            k = max(k, self.pose(s_m + float(d))[2])
        return k

    def nearest_s(self, n_m: float, e_m: float) -> float:
        """Arc length of the road point nearest to (n, e), m."""
        d = np.hypot(self.pts_ne_m[:, 0] - n_m, self.pts_ne_m[:, 1] - e_m)
        return float(self.s_m[int(np.argmin(d))])
