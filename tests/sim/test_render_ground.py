"""The renderer's ground: texture placed where the geometry says, seamless tiles, mip levels."""

import dataclasses
import math

import cv2
import numpy as np
import pytest

from chasecam.geometry import R_NC_from_gimbal
from chasecam.sim.config import ActorConfig, CameraConfig, WorldConfig
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.render.ground import SKY_BGR
from chasecam.sim.render.textures import TEXTURE_M_PER_PX
from chasecam.sim.world import World

CLEAN = CameraConfig(noise_sigma=0.0)


def _renderer(world_cfg: WorldConfig | None = None, cam: CameraConfig = CLEAN) -> Renderer:
    return Renderer(camera_from_config(cam), np.random.default_rng(2), cam, world_cfg)


def test_moving_the_camera_by_whole_texture_tiles_leaves_the_ground_unchanged():
    r = _renderer()
    tile_m = r.texture.shape[0] * TEXTURE_M_PER_PX
    R_NC = R_NC_from_gimbal(math.radians(30), math.radians(-12))
    pos = np.array([40.0, -25.0, -12.0])
    a, _ = r.render(pos, R_NC, [])
    # The texture repeats every tile, so must the image; the big pre-tiled image is
    # re-centred under the camera by whole tiles, which must not show.
    for shift in ([tile_m, 0.0], [0.0, -3 * tile_m], [7 * tile_m, 2 * tile_m]):
        b, _ = r.render(pos + np.array([*shift, 0.0]), R_NC, [])
        diff = np.abs(a.astype(int) - b.astype(int))
        assert diff.mean() < 0.05 and np.percentile(diff, 99.9) <= 1


def test_a_hills_frame_depends_on_the_pose_only_not_on_earlier_frames():
    r = _renderer(WorldConfig(terrain="hills"))
    R_NC = R_NC_from_gimbal(math.radians(30), math.radians(-12))
    pos = np.array([40.0, -25.0, -12.0])
    a, _ = r.render(pos, R_NC, [])
    r.render(pos + 300.0, R_NC_from_gimbal(1.0, -0.5), [])
    b, _ = r.render(pos, R_NC, [])
    assert np.array_equal(a, b) and a.std() > 5


def test_a_ground_pixel_shows_the_texel_under_it():
    r = _renderer()
    cam = r.camera
    pos = np.array([3.7, -2.2, -2.5])
    R_NC = R_NC_from_gimbal(math.radians(20), math.radians(-80))
    img, _ = r.render(pos, R_NC, [])
    rng = np.random.default_rng(5)
    px = np.stack([rng.uniform(40, 600, 60), rng.uniform(40, 440, 60)], axis=1)
    rays = cam.pixel_to_ray(px) @ R_NC.T  # NED
    g = pos + rays * (-pos[2] / rays[:, 2:3])  # on z = 0
    s = r.texture.shape[0]
    u = np.mod(g[:, 1] / TEXTURE_M_PER_PX, s)
    v = np.mod(-g[:, 0] / TEXTURE_M_PER_PX, s)
    # Bilinear sample of the (periodic) texture at each ground point.
    u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = (u - u0)[:, None], (v - v0)[:, None]
    T = r.texture.astype(float)
    t = (
        T[v0 % s, u0 % s] * (1 - fu) * (1 - fv)
        + T[v0 % s, (u0 + 1) % s] * fu * (1 - fv)
        + T[(v0 + 1) % s, u0 % s] * (1 - fu) * fv
        + T[(v0 + 1) % s, (u0 + 1) % s] * fu * fv
    )
    got = img[np.round(px[:, 1]).astype(int), np.round(px[:, 0]).astype(int)].astype(float)
    # Texels are ~7 px across here: half-resolution drawing blurs them by a fraction only.
    assert np.median(np.abs(got - t)) < 3.0


def test_the_far_ground_below_the_horizon_is_textured_and_the_sky_is_above_it():
    r = _renderer()
    R_NC = R_NC_from_gimbal(0.0, math.radians(-3))
    img, _ = r.render(np.array([0.0, 0.0, -12.0]), R_NC, [])
    sky = np.all(img == SKY_BGR, axis=2)
    rows = np.flatnonzero(~sky.all(axis=1))
    top = rows[0]
    assert sky[: top - 1].all() and not sky[top + 2 :].any()
    # Ground from ~200 m to the horizon (coarse mip levels) still varies along the row.
    far = img[top + 3 : top + 15].astype(float)
    assert far.std(axis=1).mean() > 1.5


def test_a_nearer_actor_hides_part_of_one_behind_it(clean, look_at):
    far = ActorConfig(start_n_m=20.0, start_e_m=0.0, is_subject=True)
    near = ActorConfig(start_n_m=16.0, start_e_m=0.15, shape="box", width_m=0.6, height_m=1.2)
    world = World([far, near], np.random.default_rng(1))
    cam_cfg = clean(CameraConfig())
    r = _renderer(cam=cam_cfg)
    a = world.actors[0]
    pos, R_NC = look_at(a.centre_ned_m(), back_m=10, up_m=1.5, from_deg=180)
    _, (alone,) = r.render(pos, R_NC, world.actors[:1])
    _, (hidden, front) = r.render(pos, R_NC, world.actors)
    assert alone.visible_fraction > 0.97 and front.visible_fraction > 0.97
    assert 0.05 < hidden.visible_fraction < 0.8
    assert hidden.box_xywh_px.tolist() == alone.box_xywh_px.tolist()


def test_the_default_raster_edge_draws_an_actors_area_as_its_geometric_area():
    # A box seen face on: its drawn (antialiased) coverage equals its projected area.
    cfg = dataclasses.replace(CLEAN, hfov_deg=40.0)
    a = ActorConfig(
        shape="box",
        width_m=1.0,
        depth_m=0.2,
        height_m=1.6,
        shirt="red",
        start_n_m=10.0,
        heading_deg=0.0,
    )
    world = World([a], np.random.default_rng(1))
    r = _renderer(cam=cfg)
    R_NC = R_NC_from_gimbal(0.0, 0.0)
    pos = np.array([0.0, 0.0, -0.8])
    img, (t,) = r.render(pos, R_NC, world.actors)
    bg, _ = r.render(pos, R_NC, [])
    # Coverage α per pixel from the blend bg + α·(c − bg) on the red channel.
    c = float(img[int(t.centre_px[1]), int(t.centre_px[0]), 2])
    alpha = np.clip((img[..., 2].astype(float) - bg[..., 2]) / (c - bg[..., 2] + 1e-9), 0, 1)
    f = r.camera.fx_px
    area = (f * 1.0 / 9.9) * (f * 1.6 / 9.9)  # the near face, 9.9 m away
    assert alpha.sum() == pytest.approx(area, rel=0.03)


def test_a_distorted_lens_draws_objects_in_a_block_as_in_the_whole_image(monkeypatch, look_at):
    import chasecam.sim.render.renderer as renderer_mod

    cam = CameraConfig(noise_sigma=0.0, hfov_deg=80, k1=-0.2, k2=0.05)
    a = ActorConfig(start_n_m=20.0, start_e_m=5.0, marker_id=7, marker_size_m=0.3)
    world = World([a], np.random.default_rng(1))
    act = world.actors[0]
    pos, R_NC = look_at(act.centre_ned_m(), back_m=9, up_m=4, from_deg=150)
    r = _renderer(cam=cam)
    calls = []
    block = r.ground.block
    monkeypatch.setattr(r.ground, "block", lambda *a: calls.append(1) or block(*a))
    img_block, (t_block,) = r.render(pos, R_NC, world.actors)
    assert calls  # the objects were drawn in a block
    monkeypatch.setattr(renderer_mod, "BLOCK_MAX_SHARE", -1.0)  # always the whole image
    img_full, (t_full,) = r.render(pos, R_NC, world.actors)
    x, y, w, h = (int(round(v)) for v in t_full.box_xywh_px)
    assert w > 10 and h > 20
    box = (slice(y - 3, y + h + 3), slice(x - 3, x + w + 3))
    diff = np.abs(img_block[box].astype(int) - img_full[box].astype(int))
    assert diff.mean() < 1.0 and diff.max() <= 12
    assert t_block.visible_fraction == t_full.visible_fraction
    # Away from the horizon the two ground paths agree too.
    rest = np.abs(img_block[240:].astype(int) - img_full[240:].astype(int))
    assert rest.mean() < 1.0


def test_hills_through_a_distorted_lens_are_cast_into_the_real_image_as_remapped(look_at):
    # The height map is ray-cast straight into the real (distorted) image; the reference is
    # the virtual image's ground remapped through the lens. They sample the texture at
    # different points, so compare them smoothed; the sky, and the actor pasted by its
    # mask, must agree too.
    cam = CameraConfig(noise_sigma=0.0, hfov_deg=80, k1=-0.2, k2=0.05)
    wcfg = WorldConfig(terrain="hills", hills_amplitude_m=3.0, hills_wavelength_m=90.0)
    a = ActorConfig(start_n_m=20.0, start_e_m=5.0, shirt="red", marker_id=7)
    world = World([a], np.random.default_rng(1), wcfg)
    act = world.actors[0]
    pos, _ = look_at(act.centre_ned_m(), back_m=12, up_m=4, from_deg=200)
    d = act.centre_ned_m() - pos
    R_NC = R_NC_from_gimbal(math.atan2(d[1], d[0]), math.radians(-8))  # horizon in view
    r = _renderer(wcfg, cam=cam)
    assert r._real_ground
    real, (t_real,) = r.render(pos, R_NC, world.actors)
    r._real_ground = False
    ref, (t_ref,) = r.render(pos, R_NC, world.actors)
    assert t_real.in_image and t_real.visible_fraction == t_ref.visible_fraction
    assert t_real.box_xywh_px.tolist() == t_ref.box_xywh_px.tolist()
    sky_real, sky_ref = (np.all(im == SKY_BGR, axis=2) for im in (real, ref))
    assert sky_real[:5].all() and not sky_real[-100:].any()
    assert np.mean(sky_real != sky_ref) < 0.01  # only along the horizon
    blur = [cv2.GaussianBlur(im, (9, 9), 3).astype(int) for im in (real, ref)]
    ground = ~(sky_real | sky_ref)
    ground[: np.flatnonzero(sky_real.any(axis=1))[-1] + 10] = False
    assert np.abs(blur[0] - blur[1])[ground].mean() < 4.0
    red = [(im[..., 2] > 120) & (im[..., 1] < 80) & (im[..., 0] < 80) for im in (real, ref)]
    assert red[0].sum() > 50
    assert (red[0] & red[1]).sum() / (red[0] | red[1]).sum() > 0.85
