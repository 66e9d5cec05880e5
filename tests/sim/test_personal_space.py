"""Pedestrians keep a personal radius from everyone present (``actors[].personal_radius_m``)."""

import dataclasses
import hashlib
import math

import numpy as np
import pytest

from chasecam.app.scenario import load_scenario
from chasecam.schema import ConfigError, load
from chasecam.sim.config import ActorConfig
from chasecam.sim.world import World
from chasecam.sim.world.avoid import straight_collision_s

DT = 0.01
TOL_M = 0.05  # the predicted paths are sampled every 0.05 s


def _walker(n_m: float, e_m: float, heading_deg: float, **kw) -> ActorConfig:
    """A walker going straight (no random turns within a test) at 1.5 m/s."""
    base = dict(
        speed_m_s=1.5,
        turn_max_deg=0.0,
        turn_interval_s=600.0,
        roam_radius_m=5000.0,
        start_n_m=n_m,
        start_e_m=e_m,
        heading_deg=heading_deg,
        is_subject=False,
    )
    base.update(kw)
    return ActorConfig(**base)


def _distances(actors: list[ActorConfig], seconds: float, seed: int = 1) -> np.ndarray:
    """Centre-to-centre distance of every pair at every step, m, shape (steps, pairs)."""
    w = World(actors, np.random.default_rng(seed))
    out = []
    for _ in range(int(seconds / DT)):
        w.step(DT)
        p = [a.pos_ne_m for a in w.actors]
        out.append([math.dist(p[i], p[j]) for i in range(len(p)) for j in range(i + 1, len(p))])
    return np.array(out)


@pytest.mark.parametrize("radius_m", [0.7, 1.5])
@pytest.mark.parametrize("offset_m", [0.0, 0.3])
def test_two_walkers_on_a_head_on_course_never_come_closer_than_the_personal_radius(
    radius_m, offset_m
):
    d = _distances(
        [
            _walker(0.0, 0.0, 0.0, personal_radius_m=radius_m, is_subject=True),
            _walker(30.0, offset_m, 180.0, personal_radius_m=radius_m),
        ],
        20.0,
    )[:, 0]
    assert d[0] > 25.0 and d[-1] > 25.0  # they met and walked on past each other
    assert d.min() >= radius_m - TOL_M, d.min()
    assert d.min() <= radius_m + 1.0  # a dodge, not a detour


def test_with_radius_0_two_walkers_on_a_head_on_course_walk_through_each_other():
    d = _distances(
        [
            _walker(0.0, 0.0, 0.0, personal_radius_m=0.0, is_subject=True),
            _walker(30.0, 0.0, 180.0, personal_radius_m=0.0),
        ],
        20.0,
    )[:, 0]
    assert d.min() < 0.02


def test_a_walker_keeps_its_radius_from_a_standing_actor_that_does_not_yield():
    w = World(
        [
            _walker(0.0, 0.0, 0.0, is_subject=True),
            ActorConfig(motion="static", start_n_m=12.0, start_e_m=0.1, is_subject=False),
            ActorConfig(
                motion="static", shape="car", start_n_m=25.0, start_e_m=-0.2, is_subject=False
            ),
        ],
        np.random.default_rng(1),
    )
    walker, person, car = w.actors
    d_person, d_car = [], []
    for _ in range(int(30 / DT)):
        w.step(DT)
        d_person.append(math.dist(walker.pos_ne_m, person.pos_ne_m))
        d_car.append(math.dist(walker.pos_ne_m, car.pos_ne_m))
    assert min(d_person) >= 0.7 - TOL_M
    assert min(d_car) >= 0.7 + car.extra_m - TOL_M and car.extra_m > 1.0  # a car is larger
    assert walker.pos_ne_m[0] > 40.0  # got round both and walked on
    assert list(person.pos_ne_m) == [12.0, 0.1]  # the obstacle did not move


def test_three_walkers_converging_on_one_spot_all_keep_their_radius():
    d = _distances(
        [
            _walker(0.0, 0.0, 0.0, is_subject=True),
            _walker(10.0, 10.0, 270.0),
            _walker(10.0, -10.0, 90.0),
        ],
        20.0,
    )
    assert d.min() >= 0.7 - TOL_M, d.min(axis=0)


def test_the_avoidance_does_not_depend_on_the_order_the_world_steps_the_actors_in():
    cfgs = [
        _walker(0.0, 0.0, 0.0, is_subject=True),
        _walker(10.0, 10.0, 270.0),
        _walker(10.0, -10.0, 90.0),
    ]
    w1 = World(cfgs, np.random.default_rng(2))
    w2 = World(cfgs, np.random.default_rng(2))
    w2.actors.reverse()  # same actors, stepped last to first
    for _ in range(int(20 / DT)):
        w1.step(DT)
        w2.step(DT)
    by_id = {a.actor_id: a for a in w2.actors}
    straight = [
        np.array([a.cfg.start_n_m, a.cfg.start_e_m])
        + 30.0
        * np.array(
            [math.cos(math.radians(a.cfg.heading_deg)), math.sin(math.radians(a.cfg.heading_deg))]
        )
        for a in w1.actors
    ]
    dodged = [math.dist(a.pos_ne_m, s) for a, s in zip(w1.actors, straight, strict=True)]
    assert max(dodged) > 0.1  # they did have to steer round each other
    for a in w1.actors:
        assert np.array_equal(a.pos_ne_m, by_id[a.actor_id].pos_ne_m)
        assert a.heading_rad == by_id[a.actor_id].heading_rad


def test_the_same_seed_gives_the_same_crowd_paths():
    def paths(seed):
        sc = load_scenario("crowd")
        w = World(sc.actors, np.random.default_rng(seed), sc.world)
        out = []
        for _ in range(int(30 / DT)):
            w.step(DT)
            out.append([a.pos_ne_m.copy() for a in w.actors])
        return np.array(out)

    a, b = paths(5), paths(5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, paths(6))


def test_in_the_crowd_scenario_every_pair_keeps_its_radius_and_crossers_still_cross():
    sc = load_scenario("crowd")
    w = World(sc.actors, np.random.default_rng(np.random.SeedSequence(1).spawn(4)[0]), sc.world)
    n = len(w.actors)
    d = np.empty((int(90 / DT), n, n))
    for k in range(len(d)):
        w.step(DT)
        p = np.array([a.pos_ne_m for a in w.actors])
        d[k] = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
    iu = np.triu_indices(n, 1)
    assert d[:, iu[0], iu[1]].min() >= 0.7 - TOL_M
    passes = 0
    for j in range(1, n):  # the look-alikes' passes of the subject (actor 1) under 2.5 m
        x = d[:, 0, j]
        k = np.flatnonzero((x[1:-1] <= x[:-2]) & (x[1:-1] < x[2:]) & (x[1:-1] < 2.5)) + 1
        assert np.all(x[k] >= 0.7 - TOL_M)
        passes += len(k)
    assert passes >= 6


def _truth_digest(name: str, seconds: float, radius_m: float | None = None) -> str:
    """SHA-256 (16 hex digits) of the scenario's world truth, stepped as the closed loop does."""
    sc = load_scenario(name)
    actors = list(sc.actors)
    if radius_m is not None:
        actors = [dataclasses.replace(a, personal_radius_m=radius_m) for a in actors]
    w = World(actors, np.random.default_rng(np.random.SeedSequence(1).spawn(4)[0]), sc.world)
    h = hashlib.sha256()
    dt = 1.0 / sc.camera.fps / 3.0
    for _ in range(int(seconds / dt)):
        w.step(dt)
        for t in w.truth():
            h.update(t.centre_ned_m.tobytes() + t.vel_ned_m_s.tobytes())
            h.update(np.float64(t.heading_rad).tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize("name", ["walk", "trees", "run"])
def test_a_scenario_with_one_pedestrian_does_not_change_at_all(name):
    # with nobody to keep a distance from, no radius changes a step of the world (the
    # digest compares runs of this machine with each other, not with a pinned value)
    plain = _truth_digest(name, 30.0)
    assert plain == _truth_digest(name, 30.0, radius_m=0.0)
    assert plain == _truth_digest(name, 30.0, radius_m=3.0)


def test_bad_personal_space_values_are_rejected_with_the_key_named():
    with pytest.raises(ConfigError, match="personal_radius_m"):
        load(ActorConfig, {"personal_radius_m": -0.5}, "actors[1]")
    with pytest.raises(ConfigError, match="avoid_horizon_s"):
        load(ActorConfig, {"avoid_horizon_s": 0.0}, "actors[1]")
    with pytest.raises(ConfigError, match="personal_radius_m"):
        load(ActorConfig, {"personal_radius_m": "wide"}, "actors[1]")


def test_the_straight_line_time_to_collision_is_the_closed_form_one():
    # 10 m ahead closing at 2 m/s, keep 1 m: contact after 4.5 s
    assert straight_collision_s(10.0, 0.0, 2.0, 0.0, 1.0) == pytest.approx(4.5)
    assert straight_collision_s(10.0, 0.0, -2.0, 0.0, 1.0) == math.inf  # moving apart
    assert straight_collision_s(10.0, 3.0, 2.0, 0.0, 1.0) == math.inf  # passes 3 m off
    assert straight_collision_s(0.5, 0.0, 1.0, 0.0, 1.0) == 0.0  # inside and closing
