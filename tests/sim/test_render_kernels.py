"""The renderer's compiled loops (render/kernels.py) against numpy formulations of the same
geometry: the box projection, culling and shading, the trees in view and their canopy discs,
and the hills ray march."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.sim.config import CameraConfig, WorldConfig
from chasecam.sim.render import kernels
from chasecam.sim.render.hills import MARCH_STEPS, MAX_RAY_M, REFINE_STEPS, march_numpy
from chasecam.sim.render.scene import _LIGHT, MIN_FACE_PX2, NEAR_M, Scene, _box_normals
from chasecam.sim.world import Terrain

VCAM = PinholeCamera(800, 600, 420.0, 420.0, 400.0, 300.0)
_FACE_MEAN = np.zeros((6, 8))
_FACE_MEAN[np.arange(6)[:, None], kernels.FACES] = 0.25


def _faces_numpy(corners, heading, bgr, cam_pos, R_CN, t, top_hidden, edge):
    """The box projection as numpy array operations (the renderer's former Scene.faces)."""
    vc = VCAM
    pc = corners @ R_CN.T + t
    z = pc[..., 2]
    ok = np.all(z > NEAR_M, axis=1)
    zs = np.maximum(z, NEAR_M)
    uv = np.empty(pc.shape[:2] + (2,))
    uv[..., 0] = vc.fx_px * pc[..., 0] / zs + vc.cx_px
    uv[..., 1] = vc.fy_px * pc[..., 1] / zs + vc.cy_px
    lo, hi = uv.min(axis=1), uv.max(axis=1)
    mid = 0.5 * (lo + hi)
    scale = np.maximum(0.0, 1.0 - 2 * edge / np.maximum(hi - lo, 1e-6))
    uv = mid[:, None] + (uv - mid[:, None]) * scale[:, None]
    q8 = np.round(uv * 16).astype(np.int32)
    pts = np.ascontiguousarray(q8[:, kernels.FACES])
    normals = _box_normals(heading)  # (P, 6, 3)
    fcen = _FACE_MEAN @ corners - cam_pos
    visible = np.einsum("pfk,pfk->pf", normals, fcen) < 0
    on_image = (
        (hi[:, 0] > -1)
        & (lo[:, 0] < vc.width_px + 1)
        & (hi[:, 1] > -1)
        & (lo[:, 1] < vc.height_px + 1)
    )
    visible &= (ok & on_image)[:, None]
    d = (pts[:, :, 2:] - pts[:, :, :2]).astype(np.float64)
    cross = d[..., 0, 0] * d[..., 1, 1] - d[..., 0, 1] * d[..., 1, 0]
    visible &= np.abs(cross) >= 2 * MIN_FACE_PX2 * 256
    visible[:, 1] &= ~top_hidden
    shade = 0.55 + 0.45 * np.maximum(0.0, -(normals @ _LIGHT))
    colours = np.minimum(255, bgr[:, None, :] * shade[..., None]).astype(np.int32)
    dc = corners.mean(axis=1) - cam_pos
    return pts, q8, visible, colours, ok, np.einsum("ij,ij->i", dc, dc), lo, hi


def _random_boxes(rng, n):
    """``n`` boxes round the origin (some behind the camera, some off the image)."""
    half = rng.uniform(0.05, 1.5, (n, 3))
    centre = np.stack([rng.uniform(-40, 40, n), rng.uniform(-40, 40, n), -half[:, 2]], 1)
    heading = rng.uniform(-math.pi, math.pi, n)
    sx = np.array([-1, 1, 1, -1, -1, 1, 1, -1.0])
    sy = np.array([-1, -1, 1, 1, -1, -1, 1, 1.0])
    sz = np.array([1, 1, 1, 1, -1, -1, -1, -1.0])
    bx, by = sx[None] * half[:, :1], sy[None] * half[:, 1:2]
    ch, sh = np.cos(heading)[:, None], np.sin(heading)[:, None]
    corners = np.stack(
        [
            centre[:, :1] + ch * bx - sh * by,
            centre[:, 1:2] + sh * bx + ch * by,
            centre[:, 2:] + sz[None] * half[:, 2:],
        ],
        axis=2,
    )
    return corners, heading, rng.uniform(0, 255, (n, 3)), rng.random(n) < 0.3


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_compiled_box_projection_gives_the_numpy_polygons_faces_and_colours(seed):
    rng = np.random.default_rng(seed)
    corners, heading, bgr, top_hidden = _random_boxes(rng, 300)
    cam_pos = np.array([-25.0, 3.0, -9.0])
    R_NC = R_NC_from_gimbal(0.1 * seed, -0.4)
    R_CN = R_NC.T
    t = -R_CN @ cam_pos
    scene = Scene(VCAM, CameraConfig(width_px=800, height_px=600))
    got = scene.faces(corners, heading, bgr, cam_pos, R_CN, t, top_hidden)
    want = _faces_numpy(
        corners, heading, bgr, cam_pos, R_CN, t, top_hidden, scene.cfg.raster_edge_px
    )
    names = ("pts", "q8", "visible", "colours", "ok", "depth", "lo", "hi")
    for name, g, w in zip(names, got, want, strict=True):
        g = np.asarray(g)
        if name in ("pts", "q8"):  # px ×16; a .5 rounding may fall either side
            assert np.abs(g.astype(int) - w).max() <= 1, name
        elif name in ("visible", "ok"):
            agree = np.mean(g == w)
            assert agree >= 0.995, f"{name}: only {agree:.4f} agree"
        elif name == "colours":
            np.testing.assert_array_equal(g, w, err_msg=name)
        else:
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-9, err_msg=name)
    vis = np.asarray(got[2])
    assert vis.sum() > 50 and (~vis).sum() > 50  # both drawn and culled faces were tested


def _trees_numpy(c, height, radius, cam, edge, R_CN):
    vc = cam
    z = np.maximum(c[:, 2], 1e-3)
    u = vc.fx_px * c[:, 0] / z + vc.cx_px
    v = vc.fy_px * c[:, 1] / z + vc.cy_px
    rad = vc.fx_px * height / z
    keep = (
        (c[:, 2] > -height)
        & (u + rad > 0)
        & (u - rad < vc.width_px)
        & (v + rad > 0)
        & (v - rad < vc.height_px)
    )
    keep |= np.einsum("ij,ij->i", c, c) < 4 * height * height
    idx = np.flatnonzero(keep)
    c, r = c[idx], radius[idx]
    z = c[:, 2]
    draw = z > r + NEAR_M
    zs = np.where(draw, z, 1.0)
    u = vc.fx_px * c[:, 0] / zs + vc.cx_px
    v = vc.fy_px * c[:, 1] / zs + vc.cy_px
    rad = np.maximum(0.5, vc.fx_px * r / np.sqrt(np.maximum(zs**2 - r * r, 1e-9)) - edge)
    r_max = float(rad[draw].max())
    n = next((n for n in (8, 16, 32) if r_max * (1 - math.cos(math.pi / n)) <= 0.3), 64)
    a = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(a), np.sin(a)], 1)
    lit = R_CN @ (-_LIGHT)
    rs = rad[:, None, None]
    cen = np.stack([u, v], axis=1)[:, None, :]
    disc = np.round(16 * (cen + rs * ring)).astype(np.int32)
    high = np.round(16 * (cen + rs * (0.3 * lit[None, None, :2] + 0.55 * ring))).astype(np.int32)
    box = np.concatenate([cen[:, 0] - rs[:, 0] - 1, cen[:, 0] + rs[:, 0] + 1], axis=1)
    return idx, draw, disc, high, box


def test_the_compiled_trees_in_view_and_canopy_discs_match_numpy():
    rng = np.random.default_rng(5)
    n = 400
    canopy_ned = np.stack(
        [rng.uniform(-80, 80, n), rng.uniform(-80, 80, n), -rng.uniform(3, 8, n)], 1
    )
    height, radius = rng.uniform(4, 10, n), rng.uniform(1, 3, n)
    cam_pos = np.array([-2.0, 1.0, -6.0])
    R_CN = R_NC_from_gimbal(0.3, -0.3).T
    c = canopy_ned @ R_CN.T - R_CN @ cam_pos
    scene = Scene(VCAM, CameraConfig(width_px=800, height_px=600))
    idx = kernels.compiled().trees_in_view(c, height, scene._cam)
    w_idx, w_draw, w_disc, w_high, w_box = _trees_numpy(
        c, height, radius, VCAM, scene.cfg.raster_edge_px, R_CN
    )
    np.testing.assert_array_equal(idx, w_idx)
    assert 20 < len(idx) < n  # some trees in view, some not
    draw, disc, high, box = scene.canopies(type("TA", (), {"radius": radius})(), idx, c[idx], R_CN)
    np.testing.assert_array_equal(draw, w_draw)
    assert disc.shape == w_disc.shape
    assert np.abs(disc.astype(int) - w_disc).max() <= 1
    assert np.abs(high.astype(int) - w_high).max() <= 1
    np.testing.assert_allclose(box, w_box, atol=1e-9)


def test_the_compiled_hills_march_finds_the_crossings_of_the_numpy_march():
    terrain = Terrain(WorldConfig(terrain="hills", hills_amplitude_m=3.0, hills_wavelength_m=60.0))
    rng = np.random.default_rng(7)
    d = np.stack(
        [rng.uniform(-1, 1, 2000), rng.uniform(-1, 1, 2000), rng.uniform(-0.3, 1, 2000)], 1
    )
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    cam_pos = np.array([5.0, -3.0, -12.0])
    h_lo, h_hi = terrain.height_bounds_m()
    got = kernels.compiled().march_rays(
        d, cam_pos, h_lo, h_hi, terrain.amp_m, terrain.k_rad_m, MARCH_STEPS, REFINE_STEPS, MAX_RAY_M
    )
    want = march_numpy(d, cam_pos, terrain.height_m, h_lo, h_hi)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # And the crossings lie on the ground (where the march found one).
    p = cam_pos + got[:, None] * d
    on = got < MAX_RAY_M
    err = np.abs(-p[on, 2] - terrain.height_m(p[on, 0], p[on, 1]))
    assert on.sum() > 1000 and np.median(err) < 0.05
