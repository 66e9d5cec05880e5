"""Truth boxes hold every actor's rendered pixels, in every scenario of the library."""

import dataclasses
import math

import numpy as np
import pytest

from chasecam.app.scenario import LIBRARY, load_scenario
from chasecam.sim import sdd
from chasecam.sim.config import ActorConfig, TreesConfig, WorldConfig
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.render.renderer import _LIGHT, _box_normals
from chasecam.sim.world import World

MAX_ACTORS_CHECKED = 6


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def _colour_mask(img: np.ndarray, without: np.ndarray, actor) -> np.ndarray:
    """Pixels more than half covered by one of the actor's face colours.

    Each changed pixel is fitted as a blend bg + α·(c − bg) of the scene behind it and each
    face colour c of the actor; the best-fitting colour's α > 0.5 puts it in the mask.
    """
    x = img.astype(float)
    bg = without.astype(float)
    dx = x - bg
    normals = _box_normals(actor.heading_rad)
    shade = 0.55 + 0.45 * np.maximum(0.0, -normals @ _LIGHT)
    best_res = np.full(x.shape[:2], np.inf)
    best_alpha = np.zeros(x.shape[:2])
    for part in actor.parts:
        for s in shade:
            c = np.minimum(255, np.array(part.bgr, float) * s).astype(int).astype(float)
            dc = c - bg
            alpha = np.clip(
                np.sum(dx * dc, axis=2) / np.maximum(np.sum(dc * dc, axis=2), 1e-9), 0.0, 1.0
            )
            res = np.linalg.norm(dx - alpha[..., None] * dc, axis=2)
            better = res < best_res
            best_res = np.where(better, res, best_res)
            best_alpha = np.where(better, alpha, best_alpha)
    return (best_alpha > 0.5) & (np.linalg.norm(dx, axis=2) > 12.0)


def _world_and_renderer(name: str, clean):
    sc = load_scenario(name)
    if name.startswith("sdd") and not sdd.available(sc.world.sdd.data_dir):
        pytest.skip(
            f"Stanford Drone Dataset not found at {sdd.resolve_data_dir(None)}: "
            "the sdd-* scenarios need it (see docs/world.md)"
        )
    cam_cfg = clean(sc.camera)
    world = World(sc.actors, np.random.default_rng(3), sc.world)
    renderer = Renderer(camera_from_config(cam_cfg), np.random.default_rng(4), cam_cfg, sc.world)
    return world, renderer


@pytest.mark.parametrize("name", LIBRARY)
def test_each_actors_rendered_pixels_lie_in_its_truth_box(name, clean, look_at):
    world, r = _world_and_renderer(name, clean)
    for _ in range(300):  # 3 s in: crossers and recorded crowds have moved
        world.step(0.01)
    actors = world.present_actors()
    checked = 0
    for a in actors[:MAX_ACTORS_CHECKED]:
        pos, R_NC = look_at(
            a.centre_ned_m(), back_m=8.0, up_m=5.6, from_deg=200.0 + 37 * a.actor_id
        )
        img, truths = r.render(pos, R_NC, actors, world.trees)
        others = [b for b in actors if b is not a]
        img_without, _ = r.render(pos, R_NC, others, world.trees)
        t = next(t for t in truths if t.actor_id == a.actor_id)
        diff = _colour_mask(img, img_without, a)
        ys, xs = np.nonzero(diff)
        x, y, w, h = t.box_xywh_px
        if len(xs):
            # Every clearly changed pixel (centres at integer coordinates) lies in the
            # truth box, give or take one pixel of antialiased edge.
            assert xs.min() >= x - 1.5 and xs.max() <= x + w + 1.5
            assert ys.min() >= y - 1.5 and ys.max() <= y + h + 1.5
        if t.visible_fraction >= 0.8 and min(w, h) >= 12:
            mask_box = np.array(
                [xs.min() - 0.5, ys.min() - 0.5, xs.max() + 1 - xs.min(), ys.max() + 1 - ys.min()],
                float,
            )
            assert _iou(mask_box, t.box_xywh_px) >= 0.9, (
                a.actor_id,
                a.kind,
                mask_box,
                t.box_xywh_px,
            )
            checked += 1
    assert checked >= 1


def test_a_tree_between_camera_and_actor_lowers_its_visible_fraction(clean, look_at):
    a = ActorConfig(start_n_m=20, start_e_m=0)
    cfg = WorldConfig(
        trees=TreesConfig(
            at_ne_m=[(14.0, 0.0)], canopy_radius_m=2.5, height_m=6.0, clear_radius_m=0
        )
    )
    world = World([a], np.random.default_rng(1), cfg)
    sc = load_scenario("walk")
    cam_cfg = clean(sc.camera)
    r = Renderer(camera_from_config(cam_cfg), np.random.default_rng(2), cam_cfg, cfg)
    act = world.actors[0]
    pos, R_NC = look_at(act.centre_ned_m(), back_m=20, up_m=4, from_deg=180)
    _, (open_view,) = r.render(pos, R_NC, world.actors, [])
    _, (hidden,) = r.render(pos, R_NC, world.actors, world.trees)
    assert open_view.visible_fraction > 0.97
    assert hidden.visible_fraction < 0.3
    assert hidden.box_xywh_px.tolist() == open_view.box_xywh_px.tolist()


def test_an_actor_half_out_of_the_frame_is_about_half_visible(clean, look_at):
    sc = load_scenario("walk")
    cam_cfg = clean(sc.camera)
    world = World([ActorConfig(start_n_m=20, start_e_m=0)], np.random.default_rng(1))
    r = Renderer(camera_from_config(cam_cfg), np.random.default_rng(2), cam_cfg)
    act = world.actors[0]
    pos, R_NC = look_at(act.centre_ned_m(), back_m=12, up_m=3, from_deg=180)
    # Turn the camera right until the actor's centre sits on the image's left edge.
    from chasecam.geometry import R_NC_from_gimbal

    d = act.centre_ned_m() - pos
    pitch = math.atan2(-d[2], math.hypot(d[0], d[1]))
    lo, hi = math.atan2(d[1], d[0]), math.atan2(d[1], d[0]) + 1.2
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        _, (t,) = r.render(pos, R_NC_from_gimbal(mid, pitch), world.actors)
        lo, hi = (mid, hi) if t.centre_px[0] > 0 else (lo, mid)
    del R_NC
    assert abs(t.centre_px[0]) < 0.5
    assert 0.35 < t.visible_fraction < 0.65


def test_truth_lists_only_the_actors_present_in_the_scene(clean, look_at):
    world, r = _world_and_renderer("crowd", clean)
    present = world.present_actors()
    pos, R_NC = look_at(present[0].centre_ned_m())
    _, truths = r.render(pos, R_NC, present, world.trees)
    assert [t.actor_id for t in truths] == [a.actor_id for a in present]
    assert sum(t.is_subject for t in truths) == 1
    assert {t.kind for t in truths} == {"walker", "crosser"}


def test_every_library_scenario_is_60_to_180_s_and_fast_enough_to_chase():
    for name in LIBRARY:
        sc = load_scenario(name)
        assert 60 <= sc.duration_s <= 180, name
        subj = next(a for a in sc.actors if a.is_subject)
        top = subj.speed_m_s + subj.speed_spread_m_s
        assert sc.vehicle.params["WPNAV_ACCEL"] == 500, name
        if subj.motion != "recorded":
            assert sc.vehicle.params["WPNAV_SPEED"] / 100 >= 1.25 * top, name


def test_the_walk_subject_keeps_a_red_shirt_for_the_colour_detector():
    sc = load_scenario("walk")
    assert next(a for a in sc.actors if a.is_subject).shirt == "red"
    assert dataclasses.asdict(sc.world) == dataclasses.asdict(WorldConfig())
