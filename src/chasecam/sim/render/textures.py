"""Tileable ground textures (grass, snow, gravel, asphalt) and the road painted on them.

Each texture is noise filtered periodically in Fourier space (so it tiles without seams)
at two scales, coloured per material. The road loop is painted into the tile in world
coordinates (texture pixel (u, v) is ground n = −v·s, e = u·s, modulo the tile).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.sim.config import RoadConfig

TEXTURE_M_PER_PX = 0.2
BASE_TILE_PX = 512

# Material: mean BGR, fine and coarse contrast (grey levels).
MATERIALS: dict[str, tuple[tuple[float, float, float], float, float]] = {
    "grass": ((50.0, 110.0, 60.0), 14.0, 18.0),
    "snow": ((214.0, 210.0, 205.0), 9.0, 12.0),
    "gravel": ((120.0, 132.0, 140.0), 22.0, 10.0),
    "asphalt": ((72.0, 72.0, 76.0), 9.0, 5.0),
}


def noise_texture(material: str, rng: np.random.Generator, size: int) -> NDArray[np.uint8]:
    """A tileable ``size``×``size`` BGR texture of ``material``."""
    bgr, fine_c, coarse_c = MATERIALS[material]
    noise = rng.standard_normal((size, size))
    f = np.fft.fftfreq(size)
    rad = np.sqrt(f[:, None] ** 2 + f[None, :] ** 2)
    spec = np.fft.fft2(noise)
    fine = np.real(np.fft.ifft2(spec * np.exp(-((rad / 0.08) ** 2))))
    coarse = np.real(np.fft.ifft2(spec * np.exp(-((rad / 0.008) ** 2))))
    fine /= fine.std() + 1e-12
    coarse /= coarse.std() + 1e-12
    g = fine_c * fine + coarse_c * coarse
    scale = np.array(bgr) / max(bgr)
    if material == "grass":  # the walking skeleton's grass, kept so its runs stay as they were
        g = 110 + g
        tex = np.stack([0.45 * g, g, 0.55 * g], axis=2)
        return np.clip(tex, 0, 255).astype(np.uint8)
    tex = np.array(bgr)[None, None, :] + g[:, :, None] * scale[None, None, :]
    return np.clip(tex, 0, 255).astype(np.uint8)


def tile_px_for(road: RoadConfig) -> int:
    """Tile size in px: the base tile, or one large enough to hold the whole road loop."""
    if road.kind == "none":
        return BASE_TILE_PX
    if road.kind == "trail":
        from chasecam.sim.world.terrain import trail_points

        pts = trail_points(road, 1.0)
        extent_m = float(np.ptp(pts, axis=0).max()) + 2 * road.width_m + 20.0
        px = int(math.ceil(extent_m / TEXTURE_M_PER_PX / 64.0)) * 64
        return max(BASE_TILE_PX, min(px, 4096))
    extent_m = (
        2
        * (
            abs(road.centre_n_m)
            + abs(road.centre_e_m)
            + road.radius_m
            + road.wobble_m
            + road.width_m
        )
        + 20.0
    )
    px = int(math.ceil(extent_m / TEXTURE_M_PER_PX / 64.0)) * 64
    return max(BASE_TILE_PX, min(px, 4096))


def ground_texture(
    material: str,
    road: RoadConfig,
    road_pts_ne_m: NDArray[np.float64] | None,
    rng: np.random.Generator,
) -> NDArray[np.uint8]:
    """The ground tile with the road (if any) painted in asphalt with a centre line."""
    size = tile_px_for(road)
    tex = noise_texture(material, rng, size)
    if road_pts_ne_m is None:
        return tex
    s = TEXTURE_M_PER_PX
    mask = np.zeros((size, size), np.uint8)
    line = np.zeros((size, size), np.uint8)
    base = np.stack([road_pts_ne_m[:, 1] / s, -road_pts_ne_m[:, 0] / s], axis=1)
    base = base - np.floor(base.mean(axis=0) / size) * size  # the loop's centre in the tile
    for du in (-size, 0, size):
        for dv in (-size, 0, size):
            pts = np.round((base + [du, dv]) * 4).astype(np.int32)
            closed = road.kind == "loop"
            cv2.polylines(
                mask, [pts], closed, 255, max(1, int(road.width_m / s)), cv2.LINE_8, shift=2
            )
            cv2.polylines(line, [pts], closed, 255, 1, cv2.LINE_8, shift=2)
    asphalt = noise_texture("asphalt", rng, size)
    tex[mask > 0] = asphalt[mask > 0]
    tex[line > 0] = (200, 210, 215)
    return tex
