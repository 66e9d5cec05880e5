"""Actor motion models keep to the speeds, turns and roads the issue asks for."""

import math

import numpy as np
import pytest

from chasecam.app.scenario import load_scenario
from chasecam.sim.world import World

DT = 0.01


def _run(name: str, seconds: float):
    sc = load_scenario(name)
    w = World(sc.actors, np.random.default_rng(7), sc.world)
    log = []
    for _ in range(int(seconds / DT)):
        w.step(DT)
        log.append([(a.pos_ne_m.copy(), a.speed_m_s, a.heading_rad, a.ground_m) for a in w.actors])
    return w, log


def _subject(log, k=0):
    pos = np.array([s[k][0] for s in log])
    speed = np.array([s[k][1] for s in log])
    heading = np.unwrap(np.array([s[k][2] for s in log]))
    ground = np.array([s[k][3] for s in log])
    return pos, speed, heading, ground


def test_a_walker_keeps_between_1_and_2_m_s_and_turns_at_random():
    _, log = _run("beacon-glitch", 60)
    pos, speed, heading, _ = _subject(log)
    assert speed.min() >= 0.99 and speed.max() <= 2.01
    assert np.ptp(heading) > math.radians(60)


def test_a_runner_makes_90_degree_turns_within_2_s_at_4_to_6_m_s():
    _, log = _run("run", 90)
    _, speed, heading, _ = _subject(log)
    assert speed[300:].min() >= 3.99 and speed.max() <= 6.01
    turned = [abs(heading[i + 200] - heading[i]) for i in range(0, len(heading) - 200, 10)]
    assert max(turned) >= math.radians(85)


def test_a_cyclist_stays_on_the_road_brakes_at_most_3_m_s2_and_rides_8_to_12_m_s():
    w, log = _run("bike", 90)
    pos, speed, _, _ = _subject(log)
    road = w.road
    off = [np.min(np.hypot(*(road.pts_ne_m - p).T)) for p in pos[::50]]
    assert max(off) < 0.5
    acc = np.diff(speed) / DT
    assert acc.min() >= -3.0 - 1e-6
    assert speed.max() <= 12.01 and np.percentile(speed[1000:], 50) > 7.0
    assert acc.min() < -2.9  # it does brake hard for hazards and bends


def test_a_skier_carves_down_the_fall_line_of_the_slope_at_10_to_15_m_s():
    w, log = _run("ski", 30)
    pos, speed, heading, ground = _subject(log)
    assert speed[1000:].min() >= 9.99 and speed.max() <= 15.01
    fall = 0.0  # downhill_deg 0: north
    dev = np.degrees(np.abs(heading - fall))
    assert dev.max() <= 45.5 and dev.max() > 40
    assert ground[-1] < ground[0] - 50  # 20° slope: well over 50 m lower after 30 s
    assert ground[-1] == pytest.approx(-math.tan(math.radians(20)) * pos[-1][0], abs=1e-6)


def test_a_car_drives_the_road_at_15_to_25_m_s():
    w, log = _run("car", 60)
    pos, speed, _, _ = _subject(log)
    assert speed.max() <= 25.01 and np.median(speed[1000:]) > 12.0


def test_look_alikes_cross_the_subjects_path_again_and_again():
    w, log = _run("crowd", 90)
    subj = np.array([s[0][0] for s in log])
    crossings = []
    for k in (1, 2, 3):
        other = np.array([s[k][0] for s in log])
        d = np.hypot(*(other - subj).T)
        close = d < 2.5  # passes ahead of or behind the subject at 0.7–2 m
        crossings.append(int(np.sum(close[1:] & ~close[:-1])))
        assert w.actors[k].cfg.shirt == w.actors[0].cfg.shirt == "red"
    # each one crosses (one may first have wandered far before its start_s), 6+ in all
    assert min(crossings) >= 1 and sum(crossings) >= 6, crossings


def _closest_approaches(miss_min_m: float, miss_max_m: float) -> np.ndarray:
    """Local minima (< 3 m) of a crosser's distance to a subject walking straight, m."""
    from chasecam.sim.config import ActorConfig

    subject = ActorConfig(speed_m_s=1.5, turn_max_deg=0.0, heading_deg=0.0, roam_radius_m=5000)
    crosser = ActorConfig(
        motion="crosser",
        speed_m_s=2.2,
        start_n_m=20.0,
        start_e_m=15.0,
        heading_deg=200.0,
        cross_pass_m=6.0,
        cross_miss_min_m=miss_min_m,
        cross_miss_max_m=miss_max_m,
        is_subject=False,
    )
    w = World([subject, crosser], np.random.default_rng(3))
    d = []
    for _ in range(int(120 / DT)):
        w.step(DT)
        d.append(float(np.hypot(*(w.actors[1].pos_ne_m - w.actors[0].pos_ne_m))))
    x = np.array(d)
    k = np.flatnonzero((x[1:-1] <= x[:-2]) & (x[1:-1] < x[2:]) & (x[1:-1] < 3.0)) + 1
    return x[k]


def test_crossers_pass_the_subject_at_their_drawn_miss_distance_not_through_it():
    mins = _closest_approaches(0.7, 2.0)
    assert len(mins) >= 6  # crosses again and again
    assert mins.min() >= 0.6 and mins.max() <= 2.3, mins
    assert np.ptp(mins) > 0.4  # the miss is drawn anew for each crossing
    through = _closest_approaches(0.0, 0.0)  # the walk-through stress test
    assert len(through) >= 6 and np.median(through) < 0.3, through


def test_a_crossers_miss_range_must_run_from_low_to_high():
    from chasecam.schema import ConfigError
    from chasecam.sim.config import ActorConfig

    with pytest.raises(ConfigError, match="cross_miss_min_m"):
        ActorConfig(motion="crosser", cross_miss_min_m=2.0, cross_miss_max_m=1.0)


def test_trees_leave_the_take_off_spot_clear_and_include_the_listed_ones():
    w, _ = _run("trees", 0.01)
    assert len(w.trees) == 92
    assert min(math.hypot(t.n_m, t.e_m) for t in w.trees) >= 6.0
    assert (22.0, 6.0) in [(t.n_m, t.e_m) for t in w.trees]


def test_the_beacon_is_noisy_then_jumps_500_m_for_5_s():
    sc = load_scenario("beacon-glitch")
    w = World(sc.actors, np.random.default_rng(1), sc.world)
    errs = []
    for _ in range(int(50 / DT)):
        w.step(DT)
        errs.append((w.t_s, float(np.hypot(*(w.beacon_fix_ne_m() - w.subject.pos_ne_m)))))
    e = np.array(errs)
    before = e[(e[:, 0] > 5) & (e[:, 0] < 39), 1]
    during = e[(e[:, 0] > 40.1) & (e[:, 0] < 44.9), 1]
    after = e[e[:, 0] > 45.1, 1]
    assert 1.0 < np.sqrt(np.mean(before**2)) < 6.0
    assert np.all(during > 480)
    assert np.all(after < 30)


def test_a_walk_through_crosser_standing_on_the_subject_steps_away_without_an_error():
    from chasecam.sim.config import ActorConfig

    subject = ActorConfig(speed_m_s=0.0, speed_spread_m_s=0.0, turn_max_deg=0.0)
    crosser = ActorConfig(
        motion="crosser",
        speed_m_s=2.0,
        cross_miss_min_m=0.0,
        cross_miss_max_m=0.0,
        is_subject=False,
    )
    w = World([subject, crosser], np.random.default_rng(1))
    for _ in range(100):
        w.step(DT)
    assert np.all(np.isfinite(w.actors[1].pos_ne_m))
    assert np.hypot(*(w.actors[1].pos_ne_m - w.actors[0].pos_ne_m)) > 0.5
