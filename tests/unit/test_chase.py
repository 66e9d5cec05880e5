"""Keeping up with a fast subject: ground prediction, velocity feed-forward, climb and loss."""

import math

import numpy as np
from builders import vehicle
from link_rig import Rig

from chasecam.control import ConsentConfig, Supervisor
from chasecam.msgs import (
    CommandRequest,
    CommandResult,
    GimbalCommand,
    Setpoint,
    Track,
    TrackSet,
)
from chasecam.msgs import topics as T
from chasecam.planning import (
    ChaseConfig,
    Envelope,
    EnvelopeConfig,
    cone_vantage,
    predict_on_ground,
    vantage_velocity,
)


def slope(n, e):
    """A 20 % ramp rising to the north (up, m)."""
    return 0.2 * n


def test_a_ground_prediction_runs_on_horizontally_and_follows_the_terrain_not_vertical_velocity():
    p = np.array([10.0, 5.0, -1.0])
    v = np.array([4.0, -2.0, -30.0])  # a wild vertical velocity (grazing-angle track)
    flat = predict_on_ground(p, v, 0.5)
    assert np.allclose(flat, [12.0, 4.0, -1.0])
    hill = predict_on_ground(p, v, 0.5, slope)
    assert np.allclose(hill, [12.0, 4.0, -1.0 - 0.2 * 2.0])


def test_the_vantage_moves_with_the_subject_horizontally_and_with_the_ground_under_it_vertically():
    cfg = ChaseConfig(altitude_m=12.0, elevation_deg=35.0)
    subj = np.array([50.0, 0.0, -(0.2 * 50.0 + 1.15)])
    veh = np.array([30.0, 0.0, -(0.2 * 30.0 + 12.0)])
    v = np.array([5.0, 1.0, 0.0])
    vel = vantage_velocity(subj, v, veh, cfg)
    assert np.allclose(vel, [5.0, 1.0, 0.0], atol=1e-9)
    vel_hill = vantage_velocity(subj, v, veh, cfg, slope)
    assert np.allclose(vel_hill[:2], [5.0, 1.0], atol=1e-6)
    # The vantage sits 12 m above the ramp and goes north at 5 m/s: it climbs 1 m/s.
    assert math.isclose(-vel_hill[2], 1.0, abs_tol=1e-6)
    before = cone_vantage(subj, veh, cfg, slope)
    assert math.isclose(-before[2] - slope(before[0], before[1]), 12.0, abs_tol=1e-6)


def test_the_envelope_drops_a_feedforward_that_would_carry_the_vehicle_out_of_it():
    env = Envelope(EnvelopeConfig(fence_radius_m=100.0, fence_margin_m=5.0))
    inside = np.array([50.0, 0.0, -12.0])
    v = np.array([5.0, 0.0, 0.0])
    assert np.allclose(env.feedforward(inside, env.clamp(inside), v), v)
    near = np.array([90.0, 0.0, -12.0])  # 2 s at 5 m/s ends 5 m outside the 95 m circle
    assert env.feedforward(near, env.clamp(near), v) is None
    outside = np.array([120.0, 0.0, -12.0])  # clamped: the vehicle must stop at the fence
    assert env.feedforward(outside, env.clamp(outside), -v) is None
    assert env.feedforward(inside, inside, np.array([math.nan, 0.0, 0.0])) is None
    assert env.feedforward(inside, inside, None) is None


def _state(t, alt, pos_ne=(0.0, 0.0), armed=True, landed=False):
    return vehicle(t, alt=alt, pos_ne=pos_ne, armed=armed, landed=landed)


def _climbing(sup, alt):
    """Drive the supervisor through GUIDED, arm and take-off to TAKEOFF at ``alt``."""
    t = 0.0
    for _ in range(10):
        sup.on_vehicle(_state(t, 0.0, armed=True, landed=True), t)
        for m in sup.tick(t):
            if isinstance(m, CommandRequest):
                sup.on_command_result(CommandResult(t, m.kind, True, 0))
        t += 0.1
    assert sup.state == "TAKEOFF"
    sup.on_vehicle(_state(t, alt), t)
    return t


def _runner(t, pos=(30.0, 0.0), vel=(5.0, 0.0)):
    x = np.array([pos[0], pos[1], -1.15, vel[0], vel[1], 0.0])
    return TrackSet(t, (Track(t, 1, x, np.eye(6) * 0.1, "confirmed", True),))


def test_a_subject_seen_during_the_climb_is_chased_from_half_the_altitude_with_its_velocity():
    sup = Supervisor(
        ChaseConfig(altitude_m=12.0, feedforward_share=1.0),  # the whole velocity fed forward
        Envelope(EnvelopeConfig()),
        consent=ConsentConfig(takeoff=True),
    )
    t = _climbing(sup, 3.0)
    sup.on_tracks(_runner(t), t)
    out = sup.tick(t)
    assert sup.state == "TAKEOFF" and not any(isinstance(m, Setpoint) for m in out)
    gimbal = [m for m in out if isinstance(m, GimbalCommand)]
    assert gimbal and gimbal[0].pitch_rad > math.radians(-40.0)  # framing the runner, 30 m off
    t += 0.1
    sup.on_vehicle(_state(t, 6.5), t)
    sup.on_tracks(_runner(t), t)
    sps = [m for m in sup.tick(t) if isinstance(m, Setpoint)]
    assert sup.state == "FOLLOW" and len(sps) == 1
    assert -sps[0].pos_ned_m[2] == 12.0  # the rest of the climb on the way
    # from where the vehicle is at join_speed_m_s (planning/join.py), then as planned
    for _ in range(40):
        t += 0.1
        sup.on_vehicle(_state(t, 6.5), t)
        sup.on_tracks(_runner(t), t)
        sps = [m for m in sup.tick(t) if isinstance(m, Setpoint)]
    assert -sps[0].pos_ned_m[2] == 12.0
    assert np.allclose(sps[0].vel_ned_m_s, [5.0, 0.0, 0.0])


def test_a_lost_subject_is_followed_to_its_predicted_vantage_for_lost_predict_s_then_held():
    cfg = ChaseConfig(altitude_m=12.0, lost_predict_s=2.0, lost_hold_s=3.0)
    sup = Supervisor(cfg, Envelope(EnvelopeConfig()), consent=ConsentConfig(takeoff=True))
    t = _climbing(sup, 12.0)
    sup.on_tracks(_runner(t), t)
    sup.tick(t)
    assert sup.state == "FOLLOW"
    targets, states = [], []
    for k in range(1, 41):
        tk = t + 0.1 * k
        sup.on_vehicle(_state(tk, 12.0), tk)
        for m in sup.tick(tk):
            if isinstance(m, Setpoint):
                targets.append((tk, m.pos_ned_m[0], m.vel_ned_m_s))
        states.append(sup.state)
    assert "LOST" in states and states[-1] == "ACQUIRE"
    lost_at = t + 0.1 * (states.index("LOST") + 1)
    predicting = [n for tk, n, _ in targets if lost_at < tk < lost_at + 1.9]
    # on north from the last sighting, for at most lost_predict_s after it (the first one
    # joins the last FOLLOW target to the prediction's: planning/join.py)
    assert len(predicting) > 5 and all(np.diff(predicting[1:]) >= 0)
    assert predicting[-1] - predicting[0] > 4.0
    assert all(v is None for tk, _, v in targets if tk > lost_at)  # no feed-forward when lost
    held = [n for tk, n, _ in targets if lost_at + 2.1 < tk < lost_at + 2.9]
    assert held and max(held) - min(held) < 1e-9


def _trailing_distance(feedforward):
    """Chase a target moving east at 5 m/s for 15 s; how far behind the vehicle ends, m."""
    rig = Rig()
    rig.vehicle.params["WPNAV_SPEED"] = 900.0
    rig.vehicle.params["WPNAV_ACCEL"] = 500.0
    rig.run(1.0)
    for kind, value in (("set_mode", 4.0), ("arm", 1.0), ("takeoff", 10.0)):
        rig.command(kind, value)
    rig.run(6.0)
    v = np.array([0.0, 5.0, 0.0])
    start = rig.vehicle.body.state.pos_ned_m.copy()
    start[2] = -10.0
    for k in range(150):
        target = start + v * 0.1 * k
        sp = Setpoint(rig.clock.now_s(), target, 0.0, v if feedforward else None)
        rig.bus.publish(T.SETPOINT, sp)
        rig.run(0.1)
    return float(np.linalg.norm((target - rig.vehicle.body.state.pos_ned_m)[:2]))


def test_a_velocity_feedforward_over_mavlink_keeps_the_vehicle_on_a_moving_target():
    # Position only, ArduPilot's position loop trails a 5 m/s target by about
    # v²/(2·0.6·WPNAV_ACCEL) + its linear zone (≈ 5.7 m); with the pos+vel target, the
    # vehicle flies the target's velocity and corrects only the small error.
    behind = _trailing_distance(feedforward=False)
    with_ff = _trailing_distance(feedforward=True)
    assert behind > 4.0
    assert with_ff < 1.0


def test_the_simulators_truth_velocity_of_a_skier_sinks_with_the_slope():
    from chasecam.app.scenario import load_scenario
    from chasecam.sim.world import World

    sc = load_scenario("ski")
    w = World(sc.actors, np.random.default_rng(7), sc.world)
    dt, heights, vd = 0.01, [], []
    for _ in range(300):
        w.step(dt)
        t = next(a for a in w.truth() if a.is_subject)
        heights.append(-t.torso_ned_m[2])
        vd.append(t.vel_ned_m_s[2])
    sink = -np.diff(heights) / dt  # m/s down, from the torso's own height
    assert np.allclose(vd[1:], sink, atol=1e-6)
    assert np.mean(vd) > 2.5  # ≈ 10 m/s down a 20° slope, carving ±45°
