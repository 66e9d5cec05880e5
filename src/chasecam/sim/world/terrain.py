"""Terrain height above home, and the road actors can follow.

Heights are "up" metres above home (the NED z of the ground is ``-height_m``). Four
shapes: flat; a planar ski slope (one plane inclined by ``slope_deg``, at home's height
``slope_start_m`` up the fall line from home, so it is exact for the homography); gentle
procedural hills (a sum of two tilted sinusoids, height 0 at home); and a slope with
bumps (moguls): the slope's plane plus A·sin(k u)·sin(k v), u along the fall line and v
across it, k = 2π / ``bumps_wavelength_m`` (a height map: the renderer marches rays on
the bumps above the plane, :meth:`Terrain.plane_coeffs` and :meth:`Terrain.residual_m`).

Roads: a closed winding loop, or an open trail of straight legs joined by hairpin
switchbacks, on which road users ride to one end and turn round (:class:`Road`).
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
        self.bump_m = cfg.bumps_amplitude_m
        self.k_bump = 2 * math.pi / cfg.bumps_wavelength_m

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
        if self.kind in ("slope", "bumps"):
            d = n * self.downhill_ne[0] + e * self.downhill_ne[1] - self.slope_start_m
            plane = -self.tan_slope * d
            return plane if self.kind == "slope" else plane + self.residual_m(n, e)
        k = self.k_rad_m
        h = np.sin(k * n) * np.cos(0.7 * k * e) + 0.5 * np.sin(0.6 * k * (n + e) + 1.0)
        return self.amp_m * (h - 0.5 * math.sin(1.0))

    def height_bounds_m(self) -> tuple[float, float]:
        """Lowest and highest ground of the height map above its plane
        (:meth:`plane_coeffs`), m (the slab a ray must cross)."""
        if self.kind == "bumps":
            return -self.bump_m, self.bump_m
        if self.kind != "hills":
            raise ValueError("height_bounds_m: only the hills and bumps terrains are height maps")
        off = 0.5 * math.sin(1.0)
        return self.amp_m * (-1.5 - off), self.amp_m * (1.5 - off)

    def plane_coeffs(self) -> tuple[float, float, float]:
        """(a_n, a_e, c): the height map's plane, height = a_n·n + a_e·e + c (0 for hills)."""
        if self.kind != "bumps":
            return 0.0, 0.0, 0.0
        dn, de = self.downhill_ne
        t = self.tan_slope
        return -t * float(dn), -t * float(de), t * self.slope_start_m

    def residual_m(
        self, n_m: NDArray[np.float64] | float, e_m: NDArray[np.float64] | float
    ) -> NDArray[np.float64]:
        """Height above the plane of :meth:`plane_coeffs` at (n, e), m (the bumps)."""
        n = np.asarray(n_m, dtype=float)
        e = np.asarray(e_m, dtype=float)
        if self.kind != "bumps":
            return self.height_m(n, e)
        dn, de = self.downhill_ne
        u = n * dn + e * de
        v = -n * de + e * dn
        return self.bump_m * np.sin(self.k_bump * u) * np.sin(self.k_bump * v)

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


def trail_points(cfg: RoadConfig, step_m: float = 0.25) -> NDArray[np.float64]:
    """The trail's centre line, (K, 2) (n, e) m: ``legs`` straight legs of
    ``leg_length_m`` from (``centre_n_m``, ``centre_e_m``) along ``heading_deg``, each next
    one back the other way 2·``switchback_radius_m`` to the left, joined by half circles."""
    a = math.radians(cfg.heading_deg)
    fwd = np.array([math.cos(a), math.sin(a)])
    left = np.array([math.sin(a), -math.cos(a)])  # fwd turned 90° anticlockwise (n, e)
    r, L = cfg.switchback_radius_m, cfg.leg_length_m
    start = np.array([cfg.centre_n_m, cfg.centre_e_m])
    pts = []
    n_leg = max(2, int(math.ceil(L / step_m)) + 1)
    n_arc = max(8, int(math.ceil(math.pi * r / step_m)) + 1)
    for i in range(cfg.legs):
        base = start + 2 * r * i * left
        d = fwd if i % 2 == 0 else -fwd
        x0 = base if i % 2 == 0 else base + L * fwd
        t = np.linspace(0.0, L, n_leg)
        pts.append(x0[None] + t[:, None] * d[None])
        if i + 1 < cfg.legs:  # the hairpin: a half circle about the point r to the left
            end = x0 + L * d
            c = end + r * left
            phi = np.linspace(0.0, math.pi, n_arc)[1:-1]
            # from −left (the end, seen from c) round through d to +left
            arc = c[None] + r * (
                -np.cos(phi)[:, None] * left[None] + np.sin(phi)[:, None] * d[None]
            )
            pts.append(arc)
    return np.concatenate(pts)


class Road:
    """A road: a closed winding loop, r(θ) = R + A·sin(kθ) about a centre, or an open
    trail with switchbacks (:func:`trail_points`); the parameter is arc length.

    On a trail the arc length runs to its end and back: s in [L, 2L) is the point at
    2L − s, heading turned round (road users turn at the ends and ride back).

    Parameters
    ----------
    cfg : RoadConfig
        Shape of the road.
    """

    def __init__(self, cfg: RoadConfig) -> None:
        self.cfg = cfg
        self.open = cfg.kind == "trail"
        if self.open:
            self.pts_ne_m = trail_points(cfg)
            n, e = self.pts_ne_m[:, 0], self.pts_ne_m[:, 1]
        else:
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
        """Point (n, e) m, heading rad and |curvature| 1/m at arc length ``s_m`` (a loop
        wraps; a trail goes there and back)."""
        back = False
        if self.open:
            s = s_m % (2 * self.length_m)
            if s > self.length_m:
                s, back = 2 * self.length_m - s, True
        else:
            s = s_m % self.length_m
        i = int(np.searchsorted(self.s_m, s, side="right")) - 1
        i = min(max(i, 0), len(self.s_m) - 2)
        f = (s - self.s_m[i]) / max(self.s_m[i + 1] - self.s_m[i], 1e-9)
        p = self.pts_ne_m[i] + f * (self.pts_ne_m[i + 1] - self.pts_ne_m[i])
        h = float(self._heading[i] + f * (self._heading[i + 1] - self._heading[i]))
        return p, h + math.pi if back else h, float(self._curv[i])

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
