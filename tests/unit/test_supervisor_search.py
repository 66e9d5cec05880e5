"""The search after the subject is lost: fly to its last known position predicted on,
look there, then turn on the spot; every setpoint inside the envelope."""

import math

import numpy as np
import pytest

from chasecam.control import ConsentConfig, Supervisor
from chasecam.msgs import CommandRequest, CommandResult, Setpoint, Track, TrackSet, VehicleState
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig, cone_vantage

GOOD = 1 | 2 | 4 | 8 | 16 | 32
GLITCH = GOOD | 32768


def _state(t, pos=(0.0, 0.0, -12.0), flags=GOOD):
    return VehicleState(
        t, t, t, 0.0, 0.0, 32.0, np.array(pos, float), np.zeros(3), np.eye(3), 0.0, 0.0, 0.0,
        0.01, 4, True, False, 3, ekf_flags=flags,
    )  # fmt: skip


def _airborne(chase=None, envelope=None):
    sup = Supervisor(
        chase or ChaseConfig(),
        Envelope(envelope or EnvelopeConfig()),
        consent=ConsentConfig(takeoff=True),
    )
    t = 0.0
    for _ in range(10):
        sup.on_vehicle(_state(t, (0.0, 0.0, -12.0) if t else (0.0, 0.0, 0.0)), t)
        for m in sup.tick(t):
            if isinstance(m, CommandRequest):
                sup.on_command_result(CommandResult(t, m.kind, True, 0))
        t += 0.1
    assert sup.state == "ACQUIRE"
    return sup, t


def _walker(t, n=20.0, e=0.0, vn=1.5, ve=0.0):
    x = np.array([n, e, -1.15, vn, ve, 0.0])
    return TrackSet(t, (Track(t, 1, x, np.eye(6) * 0.1, "confirmed", is_subject=True),))


def _run(sup, t0, t1, pos=(0.0, 0.0, -12.0), flags=lambda t: GOOD, tracks=None):
    """Tick at 10 Hz from t0 to t1; returns [(t, state, setpoint or None)]."""
    out = []
    for k in range(int(round((t1 - t0) * 10))):
        t = t0 + 0.1 * k
        sup.on_vehicle(_state(t, pos, flags(t)), t)
        if tracks is not None and tracks(t) is not None:
            sup.on_tracks(tracks(t), t)
        msgs = sup.tick(t)
        sp = next((m for m in msgs if isinstance(m, Setpoint)), None)
        out.append((round(t, 1), sup.state, sp))
    return out


def test_after_losing_the_subject_acquire_flies_to_its_prediction_then_sweeps_about_it():
    chase = ChaseConfig()
    sup, t = _airborne(chase)
    seen_until = t + 1.0
    log = _run(
        sup,
        t,
        t + 20.0,
        tracks=lambda tk: _walker(tk, 20.0 + 1.5 * (tk - t)) if tk < seen_until else None,
    )
    t_seen = max(tk for tk, *_ in log if tk < seen_until)
    acq = [(tk, sp) for tk, s, sp in log if s == "ACQUIRE" and tk > seen_until and sp]
    assert acq, "the lost subject is searched for"
    horizon = chase.search_predict_s + chase.lost_hold_s
    directed = [(tk, sp) for tk, sp in acq if tk - t_seen <= horizon - 1e-6]
    turning = [(tk, sp) for tk, sp in acq if tk - t_seen > horizon + 1e-6]
    assert directed and turning
    last_pos = 20.0 + 1.5 * (t_seen - t)
    # from the hold (the vehicle's spot) the target moves toward the prediction's vantage
    # at most join_speed_m_s beyond its motion (planning/join.py), then is on it
    caught = False
    for (tk, sp), (_, prev) in zip(directed, [(None, None), *directed[:-1]], strict=True):
        pred = np.array([last_pos + 1.5 * min(tk - t_seen, chase.search_predict_s), 0.0, -1.15])
        want = cone_vantage(pred, np.array([0.0, 0.0, -12.0]), chase)
        caught = caught or bool(np.allclose(sp.pos_ned_m, want, atol=1e-6))
        if caught:
            assert sp.pos_ned_m == pytest.approx(want, abs=1e-6)
        else:
            assert 0.0 <= sp.pos_ned_m[0] < want[0] and abs(sp.pos_ned_m[1]) < 1e-6
        if prev is not None:
            assert np.hypot(*(sp.pos_ned_m[:2] - prev.pos_ned_m[:2])) <= 1.2 + 1e-6
        assert sp.yaw_rad == pytest.approx(0.0, abs=1e-9)  # looking at it, north
    assert caught
    # the prediction stops at search_predict_s: 9 m on, not without end
    assert directed[-1][1].pos_ned_m[0] == pytest.approx(
        cone_vantage(np.array([last_pos + 9.0, 0, -1.15]), np.zeros(3) + [0, 0, -12.0], chase)[0]
    )
    # then it holds where it is and sweeps a sector about the prediction's bearing
    # (north), ±90° widening by 3°/s
    assert all(np.allclose(sp.pos_ned_m, [0.0, 0.0, -12.0]) for _, sp in turning)
    for tk, sp in turning:
        assert abs(sp.yaw_rad) <= math.radians(90.0 + 3.0 * (tk - t_seen - horizon)) + 1e-6
    assert max(abs(sp.yaw_rad) for _, sp in turning) > math.radians(80.0)


def test_a_nav_hold_that_loses_the_subject_resumes_into_a_search_at_its_prediction():
    sup, t = _airborne()
    # following a walker going east at 1.5 m/s; the EKF glitches for 5 s; the camera
    # loses the walker at the start of the glitch
    tracks = lambda tk: _walker(tk, 20.0, 1.5 * (tk - t), 0.0, 1.5) if tk < t + 1.5 else None  # noqa: E731
    flags = lambda tk: GLITCH if t + 1.0 <= tk < t + 6.0 else GOOD  # noqa: E731
    log = _run(sup, t, t + 12.0, flags=flags, tracks=tracks)
    states = [s for _, s, _ in log]
    assert "NAV_HOLD" in states
    tk, sp = next((tk, sp) for tk, s, sp in log if s == "ACQUIRE" and tk > t + 6.0 and sp)
    # not the hold, not the spot: toward the walker's predicted position (east of him),
    # reached from the hold at most join_speed_m_s (planning/join.py): a second on
    later = [sp for tk2, s, sp in log if s == "ACQUIRE" and tk + 1.0 <= tk2 and sp]
    assert sp.pos_ned_m[1] > 0.0 and later and later[0].pos_ned_m[1] > 1.5 * 1.4
    assert not np.allclose(later[0].pos_ned_m[:2], 0.0)
    assert math.degrees(sp.yaw_rad) == pytest.approx(
        math.degrees(math.atan2(1.5 * 1.4 + 1.5 * 6.0, 20.0)), abs=8.0
    )


def test_a_search_target_beyond_the_fence_is_clamped_into_the_envelope():
    env = EnvelopeConfig(fence_radius_m=50.0, fence_margin_m=5.0, alt_min_m=4.0, alt_max_m=100.0)
    sup, t = _airborne(envelope=env)
    log = _run(
        sup, t, t + 12.0, tracks=lambda tk: _walker(tk, 40.0, 0.0, 8.0) if tk < t + 0.5 else None
    )
    sps = [sp for _, s, sp in log if s == "ACQUIRE" and sp is not None]
    assert sps
    for sp in sps:
        assert math.hypot(*sp.pos_ned_m[:2]) <= 45.0 + 1e-6
        assert 4.0 <= -sp.pos_ned_m[2] <= 100.0 and all(map(math.isfinite, sp.pos_ned_m))


def test_without_search_predict_acquire_turns_on_the_spot_at_once():
    sup, t = _airborne(ChaseConfig(search_predict_s=0.0))
    log = _run(sup, t, t + 8.0, tracks=lambda tk: _walker(tk) if tk < t + 0.5 else None)
    acq = [sp for _, s, sp in log if s == "ACQUIRE" and sp is not None]
    assert acq and all(np.allclose(sp.pos_ned_m, [0.0, 0.0, -12.0], atol=1e-6) for sp in acq)
