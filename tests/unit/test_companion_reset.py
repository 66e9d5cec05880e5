"""EKF position resets through the companion: camera frames of a walker, the vehicle's
estimate jumping, the subject's track carried across the jump.

The camera sees the truth (a red blob drawn where the true walker projects from the true
camera pose); the companion knows only the vehicle's estimate, which jumps at the reset
by a horizontal step and a height step, as the simulated EKF does when it resets onto a
glitched (or recovered) GPS (drone-glitch: 16.2 m N with 4.9 m of height, 26.0 m with
0.8 m).
"""

import math

import numpy as np
import pytest

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.companion import Companion
from chasecam.companion.config import ConnectionConfig, DeploymentConfig
from chasecam.control import ConsentConfig, Supervisor
from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.localisation import GroundConfig
from chasecam.msgs import Frame, GimbalState, Track, VehicleState
from chasecam.msgs import topics as T
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig
from chasecam.tracking import MultiTargetTracker, TrackerConfig
from chasecam.tracking.frame_reset import reset_transform

CAM = PinholeCamera.from_hfov(640, 480, 70.0)
TRUE_VEHICLE = np.array([0.0, 0.0, -12.0])
PITCH = math.radians(-22.0)
RESET_S = 2.0


def _vehicle(t, pos, vel=(0.0, 0.0, 0.0)):
    return VehicleState(
        t, t, t, 0.0, 0.0, 32.0, np.array(pos, float), np.array(vel, float), np.eye(3) * 0.25,
        0.0, 0.0, 0.0, math.radians(0.2), 4, True, False, 3, ekf_flags=1 | 2 | 4 | 8 | 16 | 32,
    )  # fmt: skip


def _frame(t, seq, subject_ned):
    img = np.full((480, 640, 3), (40, 120, 40), np.uint8)
    R_NC = R_NC_from_gimbal(0.0, PITCH, 0.0)
    px, _ = CAM.project((R_NC.T @ (subject_ned - TRUE_VEHICLE))[None])
    u, v = (int(round(c)) for c in px[0])
    img[v - 12 : v + 12, u - 5 : u + 5] = (30, 30, 210)
    return Frame(t, img, seq)


def _chase_across_a_reset(step_ned_m, latency_s=0.0):
    """4 s of a walker 27 m ahead; the vehicle's estimate jumps by ``step_ned_m`` at 2 s;
    each frame reaches the companion ``latency_s`` after its exposure. Returns the
    companion, the subject's track after each frame and every observation (t, NED m)."""
    bus, clock = Bus(), SimClock()
    ground = GroundConfig()
    cfg = DeploymentConfig(
        connection=ConnectionConfig(vehicle_sysid=1, timesync=False, statustext=False),
        consent=ConsentConfig(takeoff=True),
        ground=ground,
    )
    comp = Companion(bus, clock, CAM, cfg)
    h = ground.target_height_m
    after, obs = [], []
    bus.subscribe(
        T.OBSERVATIONS, lambda o: obs.extend((o.stamp_s, x.pos_ned_m) for x in o.observations)
    )
    seq = 0
    for k in range(int(4.0 / 0.01)):
        t = round(k * 0.01, 2)
        clock.set(t)
        offset = np.asarray(step_ned_m, float) if t >= RESET_S else np.zeros(3)
        if k % 5 == 0:  # position and attitude at 20 Hz
            bus.publish(T.VEHICLE_STATE, _vehicle(t, TRUE_VEHICLE + offset))
            bus.publish(T.GIMBAL_STATE, GimbalState(t, PITCH, 0.0, 0.0, True, 0.005))
        if k % 3 == 0 and t > 0.0:  # frames at 33 Hz
            te = t - latency_s  # exposure
            subject = np.array([27.0 + 1.0 * te, 0.5 * te, -h])
            seq += 1
            bus.publish(T.FRAME, _frame(te, seq, subject))
            subj = comp.tracker.track_set().subject()
            after.append((te, subj))
    return comp, after, obs


@pytest.mark.parametrize("step", [(-26.0, -0.2, -0.8), (16.2, -3.8, 4.9)])
def test_the_subject_track_stays_confirmed_on_the_ground_across_a_reset_with_a_height_step(
    step,
):
    comp, seen, _ = _chase_across_a_reset(step)
    assert [round(float(np.hypot(*d[:2])), 1) for _, d in comp.position_resets] == [
        round(math.hypot(*step[:2]), 1)
    ]
    before = [s for t, s in seen if 1.0 <= t < RESET_S]
    assert before and all(s is not None and s.status == "confirmed" for s in before)
    sid = before[-1].track_id
    later = [s for t, s in seen if t >= RESET_S]
    # the same track takes the walker's observations at once, and keeps them
    assert all(s is not None and s.track_id == sid for s in later)
    assert sum(s.status == "confirmed" for s in later) >= len(later) - 1
    # on the ground, with no velocity invented by the jump (walker: 1.0, 0.5, 0 m/s)
    zs = np.array([s.pos_ned_m[2] for s in later])
    assert np.all(np.abs(zs + GroundConfig().target_height_m) < 0.3)
    assert max(abs(float(s.vel_ned_m_s[2])) for s in later) < 0.5
    assert max(float(np.hypot(*(s.vel_ned_m_s[:2] - [1.0, 0.5]))) for s in later[-20:]) < 0.6


def test_a_frame_exposed_before_the_reset_and_localised_after_it_is_in_the_new_frame():
    # frames reach the companion 40 ms after exposure: the first ones localised after
    # the reset sample was exposed before it, between an old-frame and a new-frame pose
    step = np.array([-26.0, -0.2, 0.0])
    comp, seen, obs = _chase_across_a_reset(step, latency_s=0.04)
    assert len(comp.position_resets) == 1
    late = [p for t, p in obs if RESET_S - 0.05 < t < RESET_S]
    assert late  # exposed before, handled after the jump
    expect = lambda t: np.array([27.0 + t, 0.5 * t]) + step[:2]  # noqa: E731
    assert all(np.hypot(*(p[:2] - expect(t))) < 0.5 for t, p in obs if t >= RESET_S - 0.05)
    sid = next(s for t, s in seen if t < RESET_S and s is not None).track_id
    assert all(s is not None and s.track_id == sid for t, s in seen if t >= RESET_S - 0.05)


def test_a_reset_lands_a_ground_track_where_the_camera_will_next_put_it():
    # vehicle estimate at (0, 0, -12) → (-26, 0, -12.8); a track 27 m north at 1.15 m
    x = np.array([[27.0, 3.0, -1.15, 1.0, 0.0, 0.0]])
    v0, d = np.array([0.0, 0.0, -12.0]), np.array([-26.0, 0.0, -0.8])
    xn, J = reset_transform(x, d, v0)
    s = (12.8 - 1.15) / (12.0 - 1.15)
    # the same ray from the new position meets the same height plane here
    assert xn[0, :3] == pytest.approx([-26.0 + 27.0 * s, 3.0 * s, -1.15])
    assert xn[0, 3:] == pytest.approx([s, 0.0, 0.0])
    # the Jacobian is the map's derivative (central differences)
    eps = 1e-6
    num = np.zeros((6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = eps
        num[:, i] = (reset_transform(x + e, d, v0)[0] - reset_transform(x - e, d, v0)[0])[0] / (
            2 * eps
        )
    assert J[0] == pytest.approx(num, abs=1e-6)
    # without the vehicle's position: a plain translation (the old behaviour)
    assert reset_transform(x, d)[0][0, :3] == pytest.approx(x[0, :3] + d)


def test_the_tracker_and_the_supervisor_move_the_subject_the_same_way():
    trk = MultiTargetTracker(TrackerConfig())
    for k in range(6):
        t = 0.1 * k
        trk.step_arrays(t, np.array([[27.0 + 0.1 * k, 3.0, -1.15]]), np.eye(3)[None] * 0.04)
    sup = Supervisor(ChaseConfig(), Envelope(EnvelopeConfig()), consent=ConsentConfig(takeoff=True))
    ts = trk.track_set()
    sup.on_tracks(ts, 0.5)
    assert sup.subject is not None
    v0, d = np.array([0.0, 0.0, -12.0]), np.array([-26.0, 0.0, -0.8])
    trk.shift(d, v0)
    sup.shift(d, v0)
    moved = trk.track_set().subject()
    assert moved.pos_ned_m == pytest.approx(sup.subject.pos_ned_m)
    assert moved.cov == pytest.approx(sup.subject.cov)
    assert moved.pos_ned_m[2] == pytest.approx(ts.subject().pos_ned_m[2])  # on the ground
    assert np.all(np.linalg.eigvalsh(moved.cov) > 0)


def test_a_held_position_moves_by_the_whole_step_height_included():
    sup = Supervisor(ChaseConfig(), Envelope(EnvelopeConfig()), consent=ConsentConfig(takeoff=True))
    sup._hold = np.array([5.0, 5.0, -12.0])
    x = np.array([27.0, 3.0, -1.15, 1.0, 0.0, 0.0])
    sup.subject = Track(0.0, 1, x, np.eye(6), "confirmed", is_subject=True)
    sup.shift(np.array([-26.0, 0.0, -0.8]), np.array([0.0, 0.0, -12.0]))
    assert sup._hold == pytest.approx([-21.0, 5.0, -12.8])
    assert sup.subject.pos_ned_m[2] == pytest.approx(-1.15)
