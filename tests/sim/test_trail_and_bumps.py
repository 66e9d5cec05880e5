"""The look-alike scenes' world: the trail with switchbacks, road users that keep a gap or
overtake, a bumpy slope, helmets, and the scenarios built from them."""

import dataclasses
import math

import numpy as np
import pytest

from chasecam.app.scenario import load_scenario
from chasecam.sim.config import COLOURS_BGR, ActorConfig, RoadConfig, WorldConfig
from chasecam.sim.render.hills import march_height_map
from chasecam.sim.world import World
from chasecam.sim.world.bodies import SKIN_BGR, body_parts
from chasecam.sim.world.terrain import Road, Terrain

TRAIL = RoadConfig(
    kind="trail", legs=3, leg_length_m=100, switchback_radius_m=8, heading_deg=90,
    centre_n_m=10, centre_e_m=-50,
)  # fmt: skip


def test_a_trail_is_open_with_hairpins_of_its_radius_and_road_users_turn_at_its_ends():
    road = Road(TRAIL)
    assert road.length_m == pytest.approx(3 * 100 + 2 * math.pi * 8, rel=2e-3)
    np.testing.assert_allclose(road.pose(0.0)[0], [10, -50], atol=1e-9)
    # the legs run east, then west 16 m north, then east again 32 m north
    end, h_end, _ = road.pose(road.length_m - 1e-6)
    np.testing.assert_allclose(end, [10 + 32, 50], atol=1e-3)
    assert road.pose(150.0)[0][0] == pytest.approx(26.0, abs=1e-6)
    assert max(road.pose(s)[2] for s in np.linspace(95, 130, 200)) == pytest.approx(1 / 8, rel=0.05)
    # past the end: back along the trail, turned round
    p, h, _ = road.pose(road.length_m + 20.0)
    np.testing.assert_allclose(p, road.pose(road.length_m - 20.0)[0], atol=1e-9)
    assert math.cos(h - road.pose(road.length_m - 20.0)[1]) == pytest.approx(-1.0)


def _two_riders(overtake: bool, seconds: float = 40.0):
    straight = dataclasses.replace(TRAIL, legs=1, leg_length_m=1500)
    rider = ActorConfig(
        motion="cyclist", speed_m_s=6.0, gap_m=6.0, overtake=overtake, lane_m=0.5,
        turn_interval_s=600, is_subject=True,
    )  # fmt: skip
    slow = dataclasses.replace(rider, speed_m_s=4.0, start_road_m=20.0, is_subject=False)
    w = World([rider, slow], np.random.default_rng(3), WorldConfig(road=straight))
    log = []
    for _ in range(int(seconds / 0.05)):
        w.step(0.05)
        a, b = w.actors
        log.append((a.road_s_m - b.road_s_m, a.lane_m - b.lane_m, a.speed_m_s))
    return np.array(log)


def test_a_road_user_keeps_its_gap_behind_a_slower_one_or_overtakes_it():
    keep = _two_riders(overtake=False)
    assert keep[:, 0].max() < 0.0  # never passes
    assert keep[-100:, 0].max() < -3.0  # settles behind, about its gap
    assert abs(keep[-1, 2] - 4.0) < 0.3  # at the slower one's speed
    over = _two_riders(overtake=True)
    assert over[-1, 0] > 20.0  # passed it
    beside = np.abs(over[:, 0]) < 2.0
    assert beside.any() and np.abs(over[beside, 1]).min() > 1.0  # beside it, a lane apart
    assert abs(over[-1, 1]) < 0.05  # and back in its lane


def test_a_bumpy_slope_is_the_slope_plus_bounded_bumps_and_rays_land_on_it():
    cfg = WorldConfig(terrain="bumps", slope_deg=20, bumps_amplitude_m=0.5, bumps_wavelength_m=10)
    bumps, slope = Terrain(cfg), Terrain(dataclasses.replace(cfg, terrain="slope"))
    rng = np.random.default_rng(1)
    n, e = rng.uniform(-200, 200, 500), rng.uniform(-200, 200, 500)
    diff = bumps.height_m(n, e) - slope.height_m(n, e)
    assert np.abs(diff).max() <= 0.5 + 1e-12 and np.abs(diff).max() > 0.45
    a_n, a_e, c = bumps.plane_coeffs()
    np.testing.assert_allclose(a_n * n + a_e * e + c, slope.height_m(n, e), atol=1e-9)
    # rays from a camera 15 m above the snow, looking down the slope more steeply than it
    # falls (tan 20° = 0.36), hit the bumps where the height map has them
    cam = np.array([0.0, 0.0, -15.0])
    d = np.stack([np.ones(300), rng.uniform(-0.6, 0.6, 300), rng.uniform(0.5, 1.2, 300)], 1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = march_height_map(d, cam, bumps)
    hit = cam + t[:, None] * d
    ok = t < 2000.0
    assert ok.all()
    err = np.abs(-hit[:, 2] - bumps.height_m(hit[:, 0], hit[:, 1]))
    # (the renderer's march: 8 samples across the bumps' slab and 3 regula falsi steps,
    # as for the hills; the texture's placement only, actors stand on the exact height)
    assert np.median(err) < 0.03 and np.percentile(err, 90) < 0.2


def test_a_helmet_or_cap_colours_the_head_and_a_bare_head_is_skin():
    assert body_parts(ActorConfig())[-1].bgr == SKIN_BGR
    assert body_parts(ActorConfig(head="yellow"))[-1].bgr == COLOURS_BGR["yellow"]
    assert body_parts(ActorConfig(motion="cyclist", head="white"))[-1].bgr == COLOURS_BGR["white"]


@pytest.mark.parametrize("name", ["bike-lookalikes", "trail-run", "ski-crossing"])
def test_the_look_alike_scenes_have_one_subject_and_look_alikes_in_its_shirt(name):
    sc = load_scenario(name)
    (subj,) = [a for a in sc.actors if a.is_subject]
    others = [a for a in sc.actors if not a.is_subject]
    assert len(others) >= 1 and all(a.shirt == subj.shirt for a in others)
    # each look-alike differs from the subject somewhere a body-part descriptor can see
    assert all((a.trousers, a.head) != (subj.trousers, subj.head) for a in others)
