"""The height map's ground: rays cast on a coarse grid of an image's half-resolution
pixels, marched to the first ground crossing, refined, and the texture remapped there.

Used by :class:`chasecam.sim.render.ground.Ground` for the virtual image, and for the real
(distorted) image straight through its lens.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.sim.render import kernels
from chasecam.sim.render.textures import TEXTURE_M_PER_PX

if TYPE_CHECKING:
    from chasecam.sim.render.ground import Ground

GROUND_SCALE = 2  # the ground is drawn at 1/GROUND_SCALE resolution, then upsampled
HILL_GRID_PX = 16  # height-map rays every this many (half-resolution) pixels
MAX_RAY_M = 3000.0  # height-map rays end here
MARCH_STEPS = 8  # samples of a ray across the height map's slab
REFINE_STEPS = 3  # regula falsi steps after the march


class RayGrid:
    """Height-map rays of one image: nodes every ``HILL_GRID_PX`` half-resolution px.

    Nodes lie at small px x_j = x0 + j·g, x0 = (g − 1)/2 − g (where ``cv2.resize`` puts
    source pixel centres, so maps upsampled from the nodes are exact there).

    Parameters
    ----------
    W, H : int
        Full image size, px.
    to_ray : callable
        Full px (u, v) arrays → normalised ray (x, y) arrays (camera frame, z = 1).
    band_depth_m : list of float
        Camera depths at which each coarser texture level takes over, m.
    blank : ndarray, shape (H/2, W/2, 3)
        The image to start from (the texture's mean colour).
    """

    def __init__(self, W: int, H: int, to_ray, band_depth_m: list, blank) -> None:
        sw, sh = max(1, W // GROUND_SCALE), max(1, H // GROUND_SCALE)
        self.small = (sw, sh)
        ax, ay = W / sw, H / sh
        g = HILL_GRID_PX
        gw, gh = sw // g + 3, sh // g + 3
        xs = (g - 1) / 2 - g + g * np.arange(gw)
        ys = (g - 1) / 2 - g + g * np.arange(gh)
        uu, vv = np.meshgrid(ax * xs + (ax - 1) / 2, ay * ys + (ay - 1) / 2)
        x, y = to_ray(uu.ravel(), vv.ravel())
        self.shape = (gh, gw)
        self.rays_C = np.stack([x, y, np.ones(uu.size)], axis=1)
        self.band_depth_m = np.array(band_depth_m)
        self.blank = blank


def march_numpy(
    d: NDArray[np.float64],
    cam_pos: NDArray[np.float64],
    height,
    h_lo: float,
    h_hi: float,
) -> NDArray[np.float64]:
    """Distance along each unit ray ``d`` (N, 3) NED from ``cam_pos`` to its first ground
    crossing, m, for any ``height(n, e)`` (vectorised, m up) between ``h_lo`` and ``h_hi``.

    The ground lies in the slab h_lo ≤ height ≤ h_hi: a ray enters it at t_in and is under
    all of it at t_out; march the first crossing between them, then regula falsi.
    (:func:`chasecam.sim.render.kernels.march_rays` is the same for the hills, compiled.)
    """
    dz = np.maximum(d[:, 2], 1e-6)  # NED: positive is down
    t_in = np.clip((-h_hi - cam_pos[2]) / dz, 0.0, MAX_RAY_M)
    t_out = np.clip((-h_lo - cam_pos[2]) / dz, 0.0, MAX_RAY_M)
    ts = t_in[:, None] + (t_out - t_in)[:, None] * np.linspace(0.0, 1.0, MARCH_STEPS)[None]
    pn = cam_pos[0] + ts * d[:, 0:1]
    pe = cam_pos[1] + ts * d[:, 1:2]
    depth_below = cam_pos[2] + ts * d[:, 2:3] + height(pn, pe)  # > 0: under the ground
    below = depth_below > 0
    hit = below.any(axis=1)
    first = np.where(hit, np.argmax(below, axis=1), MARCH_STEPS - 1)
    rows = np.arange(len(d))
    prev = np.maximum(first - 1, 0)
    hi, lo = ts[rows, first], ts[rows, prev]
    f_hi, f_lo = depth_below[rows, first], depth_below[rows, prev]
    for _ in range(REFINE_STEPS):  # regula falsi inside the bracket
        ok = hit & (f_hi > 0) & (f_lo <= 0) & (hi > lo)
        mid = np.where(ok, lo - f_lo * (hi - lo) / np.where(ok, f_hi - f_lo, 1.0), hi)
        f_mid = (
            cam_pos[2]
            + mid * d[:, 2]
            + height(cam_pos[0] + mid * d[:, 0], cam_pos[1] + mid * d[:, 1])
        )
        under = f_mid > 0
        hi, f_hi = np.where(under, mid, hi), np.where(under, f_mid, f_hi)
        lo, f_lo = np.where(under, lo, mid), np.where(under, f_lo, f_mid)
    return hi


def march_height_map(d: NDArray[np.float64], cam_pos: NDArray[np.float64], terrain) -> NDArray:
    """:func:`march_numpy` on a height map that is a plane plus a bounded part (the
    bumps on a slope: ``Terrain.plane_coeffs``, ``Terrain.residual_m``). Along a ray the
    plane's height is linear in the distance t, so the ray's depth below the ground is
    that of a ray whose down component gains the plane's slope along it, from a camera
    lifted by the plane's height under it, below the bounded part alone."""
    h_lo, h_hi = terrain.height_bounds_m()
    a_n, a_e, c = terrain.plane_coeffs()
    d_p = np.array(d, dtype=np.float64)
    d_p[:, 2] += a_n * d[:, 0] + a_e * d[:, 1]
    cam_p = np.array(cam_pos, dtype=np.float64)
    cam_p[2] += a_n * cam_p[0] + a_e * cam_p[1] + c
    return march_numpy(d_p, cam_p, terrain.residual_m, h_lo, h_hi)


def heightfield(
    ground: Ground,
    small: NDArray[np.uint8],
    cam_pos: NDArray[np.float64],
    R_NC: NDArray[np.float64],
    targets: list,
    grid: RayGrid,
) -> None:
    """Texture the height map: march ``grid``'s rays to the first ground crossing, refine,
    and remap the texture levels into ``small`` (the grid's half-resolution image)."""
    d = grid.rays_C @ R_NC.T
    depth_per_m = 1.0 / np.sqrt(np.einsum("ij,ij->i", d, d))  # camera depth per metre of ray
    d *= depth_per_m[:, None]
    terrain = ground.terrain
    h_lo, h_hi = terrain.height_bounds_m()
    if terrain.kind == "hills":  # the compiled march (same arithmetic, one pass)
        hi = kernels.compiled().march_rays(
            d,
            np.asarray(cam_pos, dtype=np.float64),
            h_lo,
            h_hi,
            terrain.amp_m,
            terrain.k_rad_m,
            MARCH_STEPS,
            REFINE_STEPS,
            MAX_RAY_M,
        )
    else:
        hi = march_height_map(d, cam_pos, terrain)
    gh, gw = grid.shape
    s = TEXTURE_M_PER_PX
    # Texel offsets from the camera, interpolated perspective-correctly: the ray (camera
    # depth 1) in texels and the inverse depth are what is linear between nodes (exactly so
    # for a plane), so a far node (a ray that misses, at MAX_RAY_M) weighs little.
    ray = d / depth_per_m[:, None]
    inv_z = (1.0 / np.maximum(hi * depth_per_m, 1e-3)).reshape(gh, gw)
    tu, tv = (ray[:, 1] / s).reshape(gh, gw), (-ray[:, 0] / s).reshape(gh, gw)
    u_c, v_c = cam_pos[1] / s, -cam_pos[0] / s
    sw, sh = grid.small
    gpx = HILL_GRID_PX
    # Level of each small row: by the camera depth of its node row's middle node.
    z_mid = (hi * depth_per_m).reshape(gh, gw)[:, gw // 2]
    lvl_of_node_row = np.searchsorted(grid.band_depth_m, z_mid)
    lvl_row = np.repeat(lvl_of_node_row, gpx)[gpx : gpx + sh]
    edges = np.concatenate([[0], np.flatnonzero(np.diff(lvl_row)) + 1, [sh]])
    # Each band's big-texel maps are (a, b) / w with a, b, w bilinear between the nodes
    # (a level's texel transform is affine: folded into a and b at the nodes). The nodes
    # are interpolated by warpAffine at exactly where cv2.resize by HILL_GRID_PX would put
    # the small pixels (positions on a 1/32 px grid: exact in its fixed point).
    w_nodes = inv_z.astype(np.float32)
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    M = np.array([[1.0 / gpx, 0.0, 0.5 / gpx + 0.5], [0.0, 1.0 / gpx, 0.0]])
    for r0, r1 in zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True):
        lvl = int(lvl_row[r0])
        T = ground._level_T(lvl, targets[lvl])  # big texel = (original − T[:, 2]) / f
        f = float(T[0, 0])
        cu, cv = (u_c - T[0, 2]) / f, (v_c - T[1, 2]) / f
        a_nodes = (tu / f + cu * inv_z).astype(np.float32)
        b_nodes = (tv / f + cv * inv_z).astype(np.float32)
        M[1, 2] = (r0 + 0.5) / gpx + 0.5
        size = (sw, r1 - r0)
        w = cv2.warpAffine(w_nodes, M, size, flags=flags)
        bu = cv2.divide(cv2.warpAffine(a_nodes, M, size, flags=flags), w)
        bv = cv2.divide(cv2.warpAffine(b_nodes, M, size, flags=flags), w)
        m1, m2 = cv2.convertMaps(bu, bv, cv2.CV_16SC2)
        cv2.remap(
            ground.levels[lvl],
            m1,
            m2,
            cv2.INTER_LINEAR,
            dst=small[r0:r1],
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=ground.mean_bgr,
        )
