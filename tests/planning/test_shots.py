"""Shots: the vantage of each shot, the smoothed heading, and changes without a jump."""

import math

import numpy as np
import pytest

from chasecam.planning import ChaseConfig
from chasecam.planning.shots import HeadingFilter, ShotPlanner, cone_radius_m, with_shot
from chasecam.schema import ConfigError

DT = 0.1
SUBJ_Z = -1.15  # the tracked torso, m above home (down negative)


def _fly(planner, subject_at, vel, steps, t0=0.0, vehicle=None):
    """Step the planner with the subject at ``subject_at(t)``; the vehicle flies each
    vantage exactly (or stays at ``vehicle``). Returns [(t, subject, vantage, ff)]."""
    out, veh = [], np.array([0.0, 0.0, -12.0]) if vehicle is None else vehicle
    for k in range(steps):
        t = t0 + k * DT
        s = subject_at(t)
        planner.observe(vel, t)
        pos, ff = planner.vantage(s, vel, veh, t)
        out.append((t, s, pos, ff))
        veh = pos
    return out


def _bearing_deg(s, p):
    return math.degrees(math.atan2(p[1] - s[1], p[0] - s[0]))


def test_behind_sits_the_cone_radius_opposite_the_heading_at_the_chase_altitude():
    cfg = ChaseConfig(shot_trim_s=0.0, shot="behind", altitude_m=12.0, shot_change_speed_m_s=100.0)
    vel = np.array([0.0, 1.5, 0.0])  # walking east
    run = _fly(ShotPlanner(cfg), lambda t: np.array([20.0, 1.5 * t, SUBJ_Z]), vel, 40)
    _, s, p, ff = run[-1]
    assert _bearing_deg(s, p) == pytest.approx(-90.0, abs=1e-6)  # west of it
    assert math.hypot(*(p[:2] - s[:2])) == pytest.approx(cone_radius_m(cfg, 12.0 + SUBJ_Z))
    assert p[2] == pytest.approx(-12.0)
    np.testing.assert_allclose(ff, [0.0, 1.5, 0.0], atol=1e-6)


@pytest.mark.parametrize(
    ("shot", "side", "want_deg"),
    [("ahead", "right", 0.0), ("side", "right", 90.0), ("side", "left", -90.0)],
)
def test_ahead_and_side_hold_their_angle_to_the_heading(shot, side, want_deg):
    cfg = ChaseConfig(
        shot_trim_s=0.0,
        shot=shot,
        shot_side=side,
        shot_distance_m=10.0,
        shot_change_speed_m_s=100.0,
    )
    vel = np.array([2.0, 0.0, 0.0])  # north
    _, s, p, _ = _fly(ShotPlanner(cfg), lambda t: np.array([2.0 * t, 0.0, SUBJ_Z]), vel, 30)[-1]
    assert _bearing_deg(s, p) == pytest.approx(want_deg, abs=1e-6)
    assert math.hypot(*(p[:2] - s[:2])) == pytest.approx(10.0)


def test_the_heading_is_low_passed_and_held_when_the_subject_stops():
    f = HeadingFilter(tau_s=1.5, min_speed_m_s=0.5)
    for k in range(50):
        f.step(np.array([1.5, 0.0, 0.0]), k * DT)
    assert f.heading_rad == pytest.approx(0.0)
    f.step(np.array([0.0, 1.5, 0.0]), 5.0)  # one step of a turn east barely moves it
    assert math.degrees(f.heading_rad) < 5.0
    for k in range(1, 100):
        f.step(np.zeros(3), 5.0 + k * DT)  # stopped: the heading stays where it was
    assert float(np.hypot(*f.vel_ne_m_s)) < 0.5
    assert 0.0 < math.degrees(f.heading_rad) < 10.0


def test_a_swaying_walker_does_not_swing_the_behind_vantage():
    cfg = ChaseConfig(shot_trim_s=0.0, shot="behind", shot_change_speed_m_s=100.0)
    p = ShotPlanner(cfg)
    bearings = []
    for k in range(200):
        t = k * DT
        sway = 0.6 * math.sin(2 * math.pi * 1.0 * t)  # ±0.6 m/s across at each step (1 Hz)
        vel = np.array([1.5, sway, 0.0])
        s = np.array([1.5 * t, 0.0, SUBJ_Z])
        p.observe(vel, t)
        pos, _ = p.vantage(s, vel, np.array([-15.0, 0.0, -12.0]), t)
        if t > 5.0:
            bearings.append(_bearing_deg(s, pos))
    raw_swing = math.degrees(math.atan2(0.6, 1.5))
    assert max(abs(abs(b) - 180.0) for b in bearings) < raw_swing / 4


def test_orbit_circles_at_its_rate_and_radius_in_its_direction():
    cfg = ChaseConfig(
        shot_trim_s=0.0,
        shot="orbit",
        orbit_radius_m=15.0,
        orbit_rate_deg_s=10.0,
        orbit_direction="ccw",
    )
    s0 = np.array([0.0, 0.0, SUBJ_Z])
    run = _fly(
        ShotPlanner(cfg), lambda t: s0, np.zeros(3), 101, vehicle=np.array([15.0, 0.0, -12.0])
    )
    b0, b1 = _bearing_deg(s0, run[0][2]), _bearing_deg(s0, run[-1][2])
    assert math.remainder(b1 - b0, 360.0) == pytest.approx(-100.0, abs=1e-6)  # anticlockwise
    for _, _, p, _ in run:
        assert math.hypot(p[0], p[1]) == pytest.approx(15.0)
    tangential = float(np.hypot(*run[-1][3][:2]))
    assert tangential == pytest.approx(15.0 * math.radians(10.0), rel=1e-3)


def test_offset_and_look():
    cfg = ChaseConfig(
        shot_trim_s=0.0, shot="offset", offset_n_m=-8.0, offset_e_m=6.0, shot_change_speed_m_s=100.0
    )
    s = np.array([5.0, 5.0, SUBJ_Z])
    _, _, p, _ = _fly(ShotPlanner(cfg), lambda t: s, np.zeros(3), 20)[-1]
    np.testing.assert_allclose(p, [-3.0, 11.0, -12.0], atol=1e-9)
    look = ShotPlanner(ChaseConfig(shot_trim_s=0.0, shot="look"))
    veh = np.array([3.0, 4.0, -12.0])
    run = _fly(look, lambda t: np.array([t, 0.0, SUBJ_Z]), np.array([1.0, 0, 0]), 20, vehicle=veh)
    for _, _, p, ff in run:
        np.testing.assert_allclose(p, veh)
        assert ff is None


def test_a_shot_change_moves_round_the_subject_no_faster_than_the_change_speed():
    """Behind → ahead swings the vantage 180° round the subject on an arc, never through it,
    at most shot_change_speed_m_s relative to the subject."""
    cfg = ChaseConfig(shot_trim_s=0.0, shot="behind", shot_change_speed_m_s=3.0)
    p = ShotPlanner(cfg)
    vel = np.array([1.5, 0.0, 0.0])
    subject = lambda t: np.array([1.5 * t, 0.0, SUBJ_Z])  # noqa: E731
    run = _fly(p, subject, vel, 200, vehicle=np.array([-16.0, 0.0, -12.0]))
    p.set_config(with_shot(cfg, {"shot": "ahead"}))
    run += _fly(p, subject, vel, 200, t0=20.0, vehicle=run[-1][2])
    r = cone_radius_m(cfg, 12.0 + SUBJ_Z)
    for (t0, s0, p0, _), (t1, s1, p1, _) in zip(run, run[1:], strict=False):
        rel_step = np.hypot(*((p1 - s1)[:2] - (p0 - s0)[:2]))
        assert rel_step <= 3.0 * (t1 - t0) + 1e-6
        assert np.hypot(*(p1 - s1)[:2]) > 0.9 * r  # never through the subject
    assert _bearing_deg(run[-1][1], run[-1][2]) == pytest.approx(0.0, abs=1e-6)
    swing_s = math.pi * r / 3.0
    changed = [t for t, s, q, _ in run if t >= 20.0 and abs(_bearing_deg(s, q)) < 0.01]
    assert changed[0] - 20.0 == pytest.approx(swing_s, abs=0.2)


def test_the_first_vantage_is_on_the_vehicles_bearing_at_the_shots_radius():
    cfg = ChaseConfig(shot_trim_s=0.0, shot="side", shot_distance_m=10.0, shot_change_speed_m_s=3.0)
    p = ShotPlanner(cfg)
    veh = np.array([-30.0, 0.0, -12.0])  # far south of a subject heading north
    p.observe(np.array([1.0, 0.0, 0.0]), 0.0)
    pos, _ = p.vantage(np.array([0.0, 0.0, SUBJ_Z]), np.array([1.0, 0, 0]), veh, 0.0)
    np.testing.assert_allclose(pos[:2], [-10.0, 0.0], atol=1e-9)


def test_a_change_back_to_the_cone_blends_then_hands_over_to_the_plain_cone():
    cfg = ChaseConfig(shot_trim_s=0.0, shot="orbit", orbit_radius_m=25.0, shot_change_speed_m_s=3.0)
    p = ShotPlanner(cfg)
    s = lambda t: np.array([0.0, 0.0, SUBJ_Z])  # noqa: E731
    run = _fly(p, s, np.zeros(3), 50, vehicle=np.array([25.0, 0.0, -12.0]))
    p.set_config(with_shot(cfg, {"shot": "cone"}))
    assert not p.plain_cone
    run = _fly(p, s, np.zeros(3), 60, t0=5.0, vehicle=run[-1][2])
    assert p.plain_cone
    radii = [math.hypot(q[0], q[1]) for _, _, q, _ in run]
    assert max(abs(b - a) for a, b in zip(radii, radii[1:], strict=False)) <= 0.3 + 1e-9


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"shot": "spiral"}, r"shot\.shot: 'spiral' is not one of"),
        (
            {"shot": "orbit", "orbit_rate_deg_s": 500},
            r"shot\.orbit_rate_deg_s: 500.0 \(deg/s\) is out of range",
        ),
        ({"altitude_m": 50}, r"shot\.altitude_m: not a shot key"),
        ({"shot_distance_m": "far"}, r"shot\.shot_distance_m: expected a number"),
    ],
)
def test_bad_shot_changes_are_refused_naming_the_key(changes, message):
    with pytest.raises(ConfigError, match=message):
        with_shot(ChaseConfig(), changes)


def test_the_trim_brings_a_vehicle_that_runs_wide_back_to_the_shots_radius():
    """A vehicle that always ends up 10 % outside its target (a position loop on a curve)
    is brought to the orbit's radius by the trim."""
    cfg = ChaseConfig(shot="orbit", orbit_radius_m=15.0, orbit_rate_deg_s=10.0, shot_trim_s=4.0)
    p = ShotPlanner(cfg)
    s = np.array([0.0, 0.0, SUBJ_Z])
    veh = np.array([15.0, 0.0, -12.0])
    for k in range(600):
        t = k * DT
        p.observe(np.zeros(3), t)
        pos, _ = p.vantage(s, np.zeros(3), veh, t)
        veh = np.array([1.1 * pos[0], 1.1 * pos[1], pos[2]])  # runs 10 % wide
    assert math.hypot(veh[0], veh[1]) == pytest.approx(15.0, abs=0.05)


def test_from_look_to_behind_the_vantage_starts_at_the_hover_point_without_a_jump():
    cfg = ChaseConfig(shot_trim_s=0.0, shot="look", shot_change_speed_m_s=3.0)
    p = ShotPlanner(cfg)
    vel = np.array([1.5, 0.0, 0.0])
    subject = lambda t: np.array([1.5 * t, 0.0, SUBJ_Z])  # noqa: E731
    run = _fly(p, subject, vel, 100, vehicle=np.array([0.0, 8.0, -12.0]))  # hovering at (0, 8)
    p.set_config(with_shot(cfg, {"shot": "behind"}))
    run += _fly(p, subject, vel, 300, t0=10.0, vehicle=run[-1][2])
    steps = [np.hypot(*(b[2] - a[2])[:2]) for a, b in zip(run[99:], run[100:], strict=False)]
    assert max(steps) < (3.0 + 1.5 + 3.0) * DT  # change speed + the subject's + the swing
    assert _bearing_deg(run[-1][1], run[-1][2]) == pytest.approx(180.0, abs=1e-6)
