"""The ground of a frame: a textured plane or height map, sky above the horizon.

Speed comes from three things:

- **No wrap-around sampling.** OpenCV's ``BORDER_WRAP`` sends every sample through a slow
  path (≈ 5× a plain warp). The tileable texture is instead padded once, per level, with
  a wrapped-round margin (≥ ``MIN_MARGIN_PX``, the whole at least ``BIG_PX`` square);
  each frame the texture origin is shifted by a whole number of tiles (exact, the texture
  is periodic) so the ground the camera looks at lies in the central tile, and samples
  beyond the big image take the texture's mean colour.
- **Mip levels by depth band.** The texture is also kept at 1/2, 1/4 and 1/8 resolution
  (``cv2.INTER_AREA``, still tileable). Image rows whose ground lies farther sample a
  coarser level (band edges where one texel of the finer level would cover √2 ground
  pixels across), so the far field is smooth rather than aliased and its samples stay in
  cache. Each band is one ``warpPerspective`` (plane) or one fixed-point ``remap``
  (height map) into those rows.
- **Half resolution.** The ground is drawn at 1/``GROUND_SCALE`` and upsampled
  (bilinear, pixel centres aligned), then the sky polygon is filled at full resolution.

Height maps are ray-marched on a coarse grid of half-resolution pixels (:mod:`.hills`;
nodes placed where ``cv2.resize`` puts source pixel centres, so the upsampled maps are
exact at the nodes; between them texel offsets are interpolated perspective-correctly),
into the virtual image or, through a distorted lens, straight into the real one.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.sim.render.hills import GROUND_SCALE, RayGrid, heightfield
from chasecam.sim.render.textures import TEXTURE_M_PER_PX
from chasecam.sim.world import Terrain

N_LEVELS = 4  # texture levels: full, 1/2, 1/4, 1/8 resolution
BIG_PX = 2048  # each level is tiled into a square of at least this many texels
MIN_MARGIN_PX = 512  # and at least this much texture round its central tile
SKY_BGR = (235, 205, 170)
SKY_EDGE_STEPS = 24  # each edge of the sky polygon divided into this many before the lens


def _clip_halfplane(poly: list[tuple[float, float]], a: float, b: float, c: float) -> list:
    """Sutherland–Hodgman: keep the part of ``poly`` where a·u + b·v + c ≤ 0."""
    out: list[tuple[float, float]] = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        fp, fq = a * p[0] + b * p[1] + c, a * q[0] + b * q[1] + c
        if fp <= 0:
            out.append(p)
        if (fp <= 0) != (fq <= 0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


class Ground:
    """Draws the ground and sky of the virtual camera's image.

    Parameters
    ----------
    texture : ndarray, shape (S, S, 3), uint8
        The tileable ground texture (``TEXTURE_M_PER_PX`` m per texel; S divisible by 8).
    terrain : Terrain
        Plane or height map.
    vcam : PinholeCamera
        The ideal virtual camera the scene is drawn in.
    """

    def __init__(self, texture: NDArray[np.uint8], terrain: Terrain, vcam: PinholeCamera) -> None:
        self.terrain = terrain
        self.vcam = vcam
        self.period_px = texture.shape[0]
        self.mean_bgr = tuple(float(x) for x in texture.reshape(-1, 3).mean(axis=0))
        self.levels: list[NDArray[np.uint8]] = []
        self.margins_px: list[int] = []
        tex = texture
        for lvl in range(N_LEVELS):
            if lvl:
                tex = cv2.resize(
                    tex, (tex.shape[1] // 2, tex.shape[0] // 2), interpolation=cv2.INTER_AREA
                )
            # The tile with a wrapped-round margin: any point of the central tile has at
            # least the margin of texture round it.
            m = max(MIN_MARGIN_PX, -(-(BIG_PX - tex.shape[0]) // 2))
            self.margins_px.append(m)
            self.levels.append(np.pad(tex, ((m, m), (m, m), (0, 0)), mode="wrap"))
        Wv, Hv = vcam.width_px, vcam.height_px
        self.small = (max(1, Wv // GROUND_SCALE), max(1, Hv // GROUND_SCALE))
        sw, sh = self.small
        ax, ay = Wv / sw, Hv / sh  # full px per small px; full x = ax·xs + (ax − 1)/2
        self._S = np.array(
            [[1 / ax, 0, -(ax - 1) / (2 * ax)], [0, 1 / ay, -(ay - 1) / (2 * ay)], [0, 0, 1.0]]
        )
        self._K = vcam.K
        self._Kinv = np.linalg.inv(self._K)
        self._blank = np.empty((sh, sw, 3), np.uint8)
        self._blank[:] = np.round(self.mean_bgr).astype(np.uint8)
        # Camera depth at which level L+1 takes over: a level-L texel spans √2 small px.
        f_small = min(vcam.fx_px / ax, vcam.fy_px / ay)
        self.band_depth_m = [
            f_small * TEXTURE_M_PER_PX * 2**lvl * math.sqrt(2) for lvl in range(N_LEVELS - 1)
        ]
        self._ahead_m = [0.5 * m * 2**i * TEXTURE_M_PER_PX for i, m in enumerate(self.margins_px)]
        self._G = terrain.plane_G(TEXTURE_M_PER_PX)
        self._n_down = terrain.plane_normal_down()
        self._X0 = self._G[:3, 2] / self._G[3, 2]  # a point on the plane (texel 0, 0)
        self._vgrid = RayGrid(
            Wv,
            Hv,
            lambda u, v: ((u - vcam.cx_px) / vcam.fx_px, (v - vcam.cy_px) / vcam.fy_px),
            self.band_depth_m,
            self._blank,
        )
        self._rgrid: RayGrid | None = None
        self._real: PinholeCamera | None = None

    def use_real_camera(self, camera: PinholeCamera) -> None:
        """Let :meth:`draw_small_real` draw the height map straight into ``camera``'s (the
        real, distorted camera's) half-resolution image: rays cast through its lens."""
        W, H = camera.width_px, camera.height_px
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)

        def rays(u: NDArray[np.float64], v: NDArray[np.float64]) -> tuple:
            pts = np.stack([u, v], axis=1).reshape(-1, 1, 2)
            und = cv2.undistortPoints(pts, camera.K, camera.dist, None, None, None, crit)
            und = und.reshape(-1, 2)
            return und[:, 0], und[:, 1]

        sw, sh = max(1, W // GROUND_SCALE), max(1, H // GROUND_SCALE)
        f_small = min(camera.fx_px * sw / W, camera.fy_px * sh / H)
        bands = [f_small * TEXTURE_M_PER_PX * 2**lvl * math.sqrt(2) for lvl in range(N_LEVELS - 1)]
        blank = np.empty((sh, sw, 3), np.uint8)
        blank[:] = self._blank[0, 0]
        self._rgrid = RayGrid(W, H, rays, bands, blank)
        self._real = camera

    # --- texture placement --------------------------------------------------------------

    def _level_T(self, lvl: int, target_ne_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map from level-``lvl`` big-image texel to original texture texel, (3, 3).

        Big texel b holds level texel (b − margin) mod tile, that is original texel
        f·(b − margin) + (f − 1)/2 + k·period; k is chosen so that ``target_ne_m`` falls in
        the central tile (so at least the margin of texture surrounds it).
        """
        f = 2**lvl
        s = self.period_px
        u0, v0 = target_ne_m[1] / TEXTURE_M_PER_PX, -target_ne_m[0] / TEXTURE_M_PER_PX
        off = (f - 1) / 2
        base = off - f * self.margins_px[lvl]
        T = np.eye(3)
        T[0, 0] = T[1, 1] = f
        T[0, 2] = base + math.floor((u0 - off) / s) * s
        T[1, 2] = base + math.floor((v0 - off) / s) * s
        return T

    def _targets(self, cam_pos: NDArray[np.float64], R_NC: NDArray[np.float64]) -> list:
        """The point each level's central tile holds: ahead of the camera by half its margin."""
        ahead = R_NC[:2, 2]  # horizontal part of the optical axis (length cos of the pitch)
        return [cam_pos[:2] + q * ahead for q in self._ahead_m]

    def _bands(
        self, R_NC: NDArray[np.float64], d_m: float
    ) -> tuple[NDArray[np.float64], list[tuple[int, int, int]]]:
        """The ground's row (n_C·K⁻¹) and its small-image row bands (level, r0, r1)."""
        sw, sh = self.small
        row = self._n_down @ R_NC @ self._Kinv  # row·(u, v, 1) = n·ray (> 0 on the ground)
        if row[1] <= 1e-9 or d_m <= 0:  # horizon not a row-ordered band: one level
            return row, [(0, 0, sh)]
        Wv = self.vcam.width_px
        S = self._S

        def small_row(g: float, u: float) -> float:
            """The small-image row where n·ray = g at full-resolution column u."""
            return (g - row[2] - row[0] * u) / row[1] * S[1, 1] + S[1, 2]

        top = min(small_row(0.0, 0.0), small_row(0.0, float(Wv)))  # the horizon's top
        cuts = [small_row(d_m / D, 0.5 * Wv) for D in self.band_depth_m] + [top - 1]
        bands = []
        r1 = sh
        for lvl, cut in enumerate(cuts):
            r0 = int(min(max(math.floor(cut), 0), r1))
            if r1 > r0:
                bands.append((lvl, r0, r1))
            r1 = r0
        return row, bands

    # --- drawing ------------------------------------------------------------------------

    def draw(self, cam_pos: NDArray[np.float64], R_NC: NDArray[np.float64]) -> NDArray[np.uint8]:
        """The ground and sky of the virtual image for a camera at ``cam_pos`` (NED m)."""
        small, row = self.draw_small(cam_pos, R_NC)
        return self.upsample(small, row)

    def draw_small(
        self, cam_pos: NDArray[np.float64], R_NC: NDArray[np.float64]
    ) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
        """The ground at 1/``GROUND_SCALE`` resolution (no sky yet), and the horizon's row
        vector (row·(u, v, 1) > 0 below the horizon, full virtual px)."""
        small = self._blank.copy()
        targets = self._targets(cam_pos, R_NC)
        sw = self.small[0]
        if self.terrain.is_planar:
            d_m = float(self._n_down @ (self._X0 - cam_pos))
            row, bands = self._bands(R_NC, d_m)
            R_CN = R_NC.T
            P = np.empty((3, 4))
            P[:, :3] = R_CN
            P[:, 3] = -R_CN @ cam_pos
            SHg = self._S @ self._K @ P @ self._G
            if abs(d_m) > 1e-9:  # else the camera lies in the plane: it sees no ground
                for lvl, r0, r1 in bands:
                    M = SHg @ self._level_T(lvl, targets[lvl])
                    M[1] -= r0 * M[2]
                    cv2.warpPerspective(
                        self.levels[lvl],
                        M,
                        (sw, r1 - r0),
                        dst=small[r0:r1],
                        flags=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT,
                        borderValue=self.mean_bgr,
                    )
        else:
            row = np.array([0.0, 0.0, 1.0]) @ R_NC @ self._Kinv
            heightfield(self, small, cam_pos, R_NC, targets, self._vgrid)
        return small, row

    def draw_small_real(
        self, cam_pos: NDArray[np.float64], R_NC: NDArray[np.float64]
    ) -> NDArray[np.uint8]:
        """The height map and sky at half the real camera's resolution, through its lens
        (see :meth:`use_real_camera`): no virtual image, no remap through the lens."""
        grid, cam = self._rgrid, self._real
        assert grid is not None and cam is not None, "use_real_camera first"
        small = grid.blank.copy()
        heightfield(self, small, cam_pos, R_NC, self._targets(cam_pos, R_NC), grid)
        # The sky: the virtual image's sky polygon, its edges finely divided, through the lens.
        vc = self.vcam
        row = np.array([0.0, 0.0, 1.0]) @ R_NC @ self._Kinv
        sky = self.sky_polygon(row, 1.0, (0.0, 0.0), (vc.width_px, vc.height_px))
        if sky is not None:
            a = sky.astype(np.float64)
            b = np.roll(a, -1, axis=0)
            f = np.linspace(0.0, 1.0, SKY_EDGE_STEPS, endpoint=False)[None, :, None]
            pts = (a[:, None, :] + f * (b - a)[:, None, :]).reshape(-1, 2)
            rays = np.stack(
                [(pts[:, 0] - vc.cx_px) / vc.fx_px, (pts[:, 1] - vc.cy_px) / vc.fy_px], axis=1
            )
            px, _ = cam.project(np.concatenate([rays, np.ones((len(rays), 1))], axis=1))
            sw, sh = grid.small
            ax, ay = cam.width_px / sw, cam.height_px / sh
            q = np.empty((len(px), 2), np.int32)  # small px ×16 (pixel centres aligned)
            q[:, 0] = np.round(16 * (px[:, 0] - (ax - 1) / 2) / ax)
            q[:, 1] = np.round(16 * (px[:, 1] - (ay - 1) / 2) / ay)
            cv2.fillPoly(small, [q], SKY_BGR, cv2.LINE_AA, 4)
        return small

    def sky_polygon(
        self, row: NDArray[np.float64], m: float, k: tuple[float, float], size: tuple[int, int]
    ) -> NDArray[np.int32] | None:
        """The sky of a ``size`` (w, h) image whose pixel (x, y) is virtual px
        (m·x + k₀, m·y + k₁): a polygon (int32 px), or None when no sky shows."""
        w, h = size
        a, b = float(row[0] * m), float(row[1] * m)
        c = float(row[0] * k[0] + row[1] * k[1] + row[2]) + 1e-3
        sky = _clip_halfplane([(0, 0), (w, 0), (w, h), (0, h)], a, b, c)
        if len(sky) < 3:
            return None
        return np.round(np.array(sky)).astype(np.int32)

    def upsample(self, small: NDArray[np.uint8], row: NDArray[np.float64]) -> NDArray[np.uint8]:
        """The full virtual image from the small ground, sky filled at full resolution."""
        vc = self.vcam
        img = cv2.resize(small, (vc.width_px, vc.height_px), interpolation=cv2.INTER_LINEAR)
        sky = self.sky_polygon(row, 1.0, (0.0, 0.0), (vc.width_px, vc.height_px))
        if sky is not None:
            cv2.fillPoly(img, [sky], SKY_BGR)
        return img

    def block(
        self, small: NDArray[np.uint8], row: NDArray[np.float64], roi: tuple[int, int, int, int]
    ) -> tuple[NDArray[np.uint8], int, int]:
        """Part of the full virtual image covering ``roi`` (x0, y0, x1, y1) virtual px: the
        upsampled ground and sky there, and the block's origin (virtual px, even)."""
        sw, sh = self.small
        sx0, sy0 = max(roi[0] // GROUND_SCALE - 1, 0), max(roi[1] // GROUND_SCALE - 1, 0)
        sx1 = min(-(-roi[2] // GROUND_SCALE) + 1, sw)
        sy1 = min(-(-roi[3] // GROUND_SCALE) + 1, sh)
        sub = small[sy0:sy1, sx0:sx1]
        g = GROUND_SCALE
        blk = cv2.resize(sub, (g * (sx1 - sx0), g * (sy1 - sy0)), interpolation=cv2.INTER_LINEAR)
        ox, oy = g * sx0, g * sy0
        sky = self.sky_polygon(row, 1.0, (ox, oy), (blk.shape[1], blk.shape[0]))
        if sky is not None:
            cv2.fillPoly(blk, [sky], SKY_BGR)
        return blk, ox, oy

    def sky_small(self, small: NDArray[np.uint8], row: NDArray[np.float64]) -> None:
        """Fill the sky into the small ground image in place (its own resolution)."""
        sw, sh = self.small
        g = GROUND_SCALE
        sky = self.sky_polygon(row, g, ((g - 1) / 2, (g - 1) / 2), (sw, sh))
        if sky is not None:
            cv2.fillPoly(small, [sky], SKY_BGR)
