"""Perception, localisation, tracking and planning cores, each on exact inputs."""

import math

import numpy as np
import pytest
from scipy.stats import chi2

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.localisation import CameraPose, GroundConfig, GroundLocaliser
from chasecam.msgs import Detection, Frame, Observation, ObservationSet
from chasecam.perception import ColourBlobDetector
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig, cone_vantage, framing
from chasecam.tracking import ConstantVelocity, SingleTargetTracker, kalman_update

CAM = PinholeCamera.from_hfov(640, 480, 70.0)


SIGMA = math.radians(1.0)


def _pose(pos=(0.0, 0.0, -12.0), yaw=0.0, pitch=-0.6, sigma=SIGMA):
    return CameraPose(0.0, np.array(pos), np.eye(3) * 0.09, yaw, pitch, 0.0, sigma, sigma, sigma)


def test_colour_detector_finds_a_red_patch_where_it_is():
    img = np.full((480, 640, 3), (40, 120, 40), np.uint8)
    img[200:230, 300:320] = (30, 30, 210)
    dets = ColourBlobDetector().detect(Frame(1.0, img, 5)).detections
    assert len(dets) == 1
    assert np.allclose(dets[0].centre_px, [309.5, 214.5], atol=0.01)
    assert dets[0].box_xywh_px.tolist() == [300, 200, 20, 30]


def test_colour_detector_wraps_hue_through_red():
    img = np.zeros((100, 100, 3), np.uint8)
    img[10:20, 10:20] = (60, 20, 200)  # hue ≈ 175 (magenta-red)
    img[50:60, 50:60] = (20, 40, 200)  # hue ≈ 3
    assert len(ColourBlobDetector().detect(Frame(0.0, img, 1)).detections) == 2


def test_colour_detector_on_an_empty_frame_returns_a_missed_detection():
    img = np.full((480, 640, 3), (40, 120, 40), np.uint8)
    ds = ColourBlobDetector().detect(Frame(0.0, img, 1))
    assert ds.detections == () and ds.width_px == 640


def _det_at(point_ned, pose):
    R_NC = R_NC_from_gimbal(pose.yaw_rad, pose.pitch_rad, pose.roll_rad)
    pc = R_NC.T @ (np.asarray(point_ned) - pose.pos_ned_m)
    px, _ = CAM.project(pc[None])
    return Detection(
        0.0, 1, px[0], np.eye(2), np.array([px[0][0] - 5, px[0][1] - 9, 10, 18.0]), 1.0, "test"
    )


def test_ground_localiser_recovers_a_point_on_the_height_plane():
    pose = _pose()
    truth = np.array([14.0, 3.0, -1.15])
    obs, bad = GroundLocaliser(CAM).localise((_det_at(truth, pose),), pose)
    assert not bad
    assert np.allclose(obs[0].pos_ned_m, truth, atol=1e-6)
    assert np.all(np.linalg.eigvalsh(obs[0].cov_ned_m2) > 0)


def test_ground_localiser_refuses_rays_above_the_horizon_and_outside_pixels():
    pose = _pose(pitch=0.2)
    up = Detection(0.0, 1, np.array([320.0, 100.0]), np.eye(2), np.zeros(4), 1.0, "t")
    out = Detection(0.0, 1, np.array([-5.0, 100.0]), np.eye(2), np.zeros(4), 1.0, "t")
    obs, bad = GroundLocaliser(CAM).localise((up, out), pose)
    assert obs == []
    assert [b.reason.split()[0] for b in bad] == ["ray", "pixel"]


def test_ground_localiser_uncertainty_is_consistent_with_its_own_noise_model():
    # Perturb the inputs with the noise the localiser assumes; NEES must average ≈ 3.
    rng = np.random.default_rng(7)
    loc = GroundLocaliser(CAM, GroundConfig(target_height_m=1.15, target_height_sigma_m=0.1))
    base = _pose()
    nees = []
    for _ in range(400):
        truth = np.array([rng.uniform(10, 25), rng.uniform(-6, 6), -1.15 - rng.normal(0, 0.1)])
        det = _det_at(truth, base)
        noisy = Detection(
            0.0, 1, det.centre_px + rng.normal(0, 1.0, 2), np.eye(2), np.zeros(4), 1.0, "t"
        )
        s = base.yaw_sigma_rad
        pose = _pose(
            pos=base.pos_ned_m + rng.normal(0, 0.3, 3),
            yaw=base.yaw_rad + rng.normal(0, s),
            pitch=base.pitch_rad + rng.normal(0, s),
        )
        pose = CameraPose(
            0.0,
            pose.pos_ned_m,
            pose.pos_cov_ned_m2,
            pose.yaw_rad,
            pose.pitch_rad,
            rng.normal(0, s),
            s,
            s,
            s,
        )
        obs, _ = loc.localise((noisy,), pose)
        e = obs[0].pos_ned_m - truth
        nees.append(e @ np.linalg.solve(obs[0].cov_ned_m2, e))
    assert 2.6 < np.mean(nees) < 3.4
    assert 0.90 < np.mean(np.array(nees) < chi2.ppf(0.95, 3)) < 0.98


def test_constant_velocity_prediction_moves_the_mean_and_grows_the_covariance():
    x = np.array([0, 0, 0, 1.0, 2.0, 0])
    P = np.eye(6)
    x2, P2 = ConstantVelocity(1.0).predict(x, P, 2.0)
    assert np.allclose(x2[:3], [2.0, 4.0, 0.0])
    # var(p) = σp² + dt²·σv² + q·dt³/3 ; cov(p, v) = dt·σv² + q·dt²/2 ; var(v) = σv² + q·dt
    assert np.allclose(np.diag(P2), [1 + 4 + 8 / 3] * 3 + [1 + 2] * 3)
    assert np.isclose(P2[0, 3], 2 + 2) and np.isclose(P2[0, 1], 0.0)


def test_kalman_update_is_the_precision_weighted_mean_in_one_axis():
    x = np.zeros(6)
    P = np.diag([4.0, 4, 4, 1, 1, 1])
    x2, P2, d2 = kalman_update(x, P, np.array([2.0, 0, 0]), np.eye(3) * 4.0)
    assert math.isclose(x2[0], 1.0) and math.isclose(P2[0, 0], 2.0) and math.isclose(d2, 0.5)


def test_single_tracker_follows_a_moving_point_and_estimates_its_velocity():
    rng = np.random.default_rng(1)
    trk = SingleTargetTracker()
    for k in range(90):
        t = k / 30
        truth = np.array([1.5 * t, 0.5 * t, -1.0])
        z = truth + rng.normal(0, 0.3, 3)
        ts = trk.step(ObservationSet(t, (Observation(t, z, np.eye(3) * 0.09, "camera"),)))
    track = ts.subject()
    assert track is not None and track.status == "confirmed"
    assert np.allclose(track.vel_ned_m_s[:2], [1.5, 0.5], atol=0.35)


def test_single_tracker_ignores_an_observation_outside_the_gate_and_coasts():
    trk = SingleTargetTracker()
    for k in range(10):
        trk.step(
            ObservationSet(
                k * 0.1, (Observation(k * 0.1, np.zeros(3), np.eye(3) * 0.01, "camera"),)
            )
        )
    ts = trk.step(
        ObservationSet(1.0, (Observation(1.0, np.array([50.0, 0, 0]), np.eye(3) * 0.01, "camera"),))
    )
    assert ts.tracks[0].status == "coasting"
    assert abs(ts.tracks[0].pos_ned_m[0]) < 1.0


def test_single_tracker_ignores_time_going_backwards():
    trk = SingleTargetTracker()
    trk.step(ObservationSet(1.0, (Observation(1.0, np.zeros(3), np.eye(3), "camera"),)))
    ts = trk.step(ObservationSet(0.5, (Observation(0.5, np.ones(3), np.eye(3), "camera"),)))
    assert ts.stamp_s == 1.0 and np.allclose(ts.tracks[0].pos_ned_m, 0.0)


def test_cone_vantage_is_on_the_cone_at_the_chase_altitude_toward_the_vehicle():
    cfg = ChaseConfig(altitude_m=12.0, elevation_deg=45.0)
    v = cone_vantage(np.array([10.0, 0.0, -2.0]), np.array([-30.0, 0.0, -20.0]), cfg)
    assert np.allclose(v, [0.0, 0.0, -12.0])


def test_framing_points_yaw_and_pitch_at_the_subject():
    yaw, pitch = framing(np.array([0.0, 0.0, -10.0]), np.array([0.0, 10.0, 0.0]))
    assert math.isclose(yaw, math.pi / 2) and math.isclose(pitch, -math.pi / 4)


def test_envelope_pulls_targets_inside_the_fence_and_altitude_band():
    env = Envelope(EnvelopeConfig(fence_radius_m=100, fence_margin_m=5, alt_min_m=4, alt_max_m=50))
    p = env.clamp(np.array([300.0, 400.0, -80.0]))
    assert p is not None and math.isclose(math.hypot(p[0], p[1]), 95.0) and p[2] == -50.0
    assert env.clamp(np.array([1.0, 2.0, -1.0]))[2] == -4.0
    assert env.clamp(np.array([math.nan, 0.0, -10.0])) is None
    assert env.contains(p)


def test_envelope_refuses_an_inverted_altitude_band():
    with pytest.raises(ValueError, match="alt_min_m"):
        Envelope(EnvelopeConfig(alt_min_m=50, alt_max_m=40))
