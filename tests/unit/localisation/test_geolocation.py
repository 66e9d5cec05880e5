"""Geolocation against simulated truth: honest (NEES-consistent) single observations,
accurate fused tracks, terrain that matters, triangulation, sensors and bad input."""

import math

import numpy as np
import pytest
from scipy.stats import chi2

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.localisation import CameraPose, GroundConfig, GroundLocaliser, Terrain
from chasecam.localisation.ground import NoObservation
from chasecam.localisation.sensors import beacon_observation, range_observation
from chasecam.localisation.triangulate import triangulate
from chasecam.msgs import BeaconFix, Detection, ObservationSet, RangeReading
from chasecam.planning import framing
from chasecam.sim.config import ActorConfig
from chasecam.sim.world import World
from chasecam.tracking import SingleTargetTracker

CAM = PinholeCamera.from_hfov(640, 480, 70.0)
DEG = math.radians(1.0)
POS_SIGMA_M = 0.3
HEIGHT_M, HEIGHT_SIGMA_M = 1.146, 0.1
SLOPE = math.tan(math.radians(20.0))


def _slope(n, e):
    return SLOPE * np.asarray(n, float)


def _walker_points(n, rng, terrain=None):
    """Torso points of a simulated walker over time, with each frame's height spread."""
    world = World([ActorConfig(speed_m_s=1.5, start_n_m=0.0)], rng)
    pts = []
    for _ in range(n):
        world.step(0.1)
        a = world.actors[0]
        g = 0.0 if terrain is None else float(terrain(a.pos_ne_m[0], a.pos_ne_m[1]))
        h = HEIGHT_M + rng.normal(0.0, HEIGHT_SIGMA_M)
        pts.append(np.array([a.pos_ne_m[0], a.pos_ne_m[1], -(g + h)]))
    return pts


def _sight(truth, rng, slant=(20.0, 40.0)):
    """A vehicle pose 20–40 m from ``truth`` looking near it; the detection with 1 px noise;
    the pose as the flight controller would report it (1° attitude/gimbal, 0.3 m position)."""
    while True:
        r = rng.uniform(*slant)
        elev = math.radians(rng.uniform(25.0, 60.0))
        az = rng.uniform(-math.pi, math.pi)
        cam = truth + r * np.array(
            [math.cos(elev) * math.cos(az), math.cos(elev) * math.sin(az), -math.sin(elev)]
        )
        yaw, pitch = framing(cam, truth + rng.normal(0, 1.5, 3))
        R = R_NC_from_gimbal(yaw, pitch, 0.0)
        px, front = CAM.project((R.T @ (truth - cam))[None])
        if front[0] and CAM.in_image(px)[0]:
            break
    det = Detection(0.0, 1, px[0] + rng.normal(0, 1.0, 2), np.eye(2), np.zeros(4), 1.0, "sim")
    reported = CameraPose(
        0.0,
        cam + rng.normal(0, POS_SIGMA_M, 3),
        np.eye(3) * POS_SIGMA_M**2,
        yaw + rng.normal(0, DEG),
        pitch + rng.normal(0, DEG),
        rng.normal(0, DEG),
        DEG,
        DEG,
        DEG,
    )
    return det, reported


def _nees_stats(localiser, points, rng):
    nees, err = [], []
    for truth in points:
        det, pose = _sight(truth, rng)
        obs, bad = localiser.localise((det,), pose)
        assert not bad, bad
        e = obs[0].pos_ned_m - truth
        nees.append(float(e @ np.linalg.solve(obs[0].cov_ned_m2, e)))
        err.append(e)
    nees = np.array(nees)
    return nees, np.sqrt(np.mean(np.sum(np.square(err), axis=1)))


GROUND = GroundConfig(target_height_m=HEIGHT_M, target_height_sigma_m=HEIGHT_SIGMA_M)


def test_single_ground_observations_are_nees_consistent_over_2000_samples():
    rng = np.random.default_rng(11)
    nees, _ = _nees_stats(GroundLocaliser(CAM, GROUND), _walker_points(2000, rng), rng)
    assert 2.7 <= nees.mean() <= 3.3
    assert 0.93 <= np.mean(nees < chi2.ppf(0.95, 3)) <= 0.97


def test_fused_subject_position_is_within_a_metre():
    rng = np.random.default_rng(12)
    loc, trk = GroundLocaliser(CAM, GROUND), SingleTargetTracker()
    errs = []
    for k, truth in enumerate(_walker_points(600, rng)):
        det, pose = _sight(truth, rng)
        t = 0.1 * k
        det = Detection(t, k, det.centre_px, det.cov_px2, det.box_xywh_px, 1.0, "sim")
        obs, _ = loc.localise((det,), pose)
        track = trk.step(ObservationSet(t, tuple(obs))).subject()
        if k > 50 and track is not None:
            errs.append(track.pos_ned_m - truth)
    rmse = float(np.sqrt(np.mean(np.sum(np.square(errs), axis=1))))
    assert rmse <= 1.0


def test_on_a_20_degree_slope_the_height_map_is_honest_and_flat_ground_is_not():
    rng = np.random.default_rng(13)
    points = _walker_points(2000, rng, terrain=_slope)
    with_map = GroundLocaliser(CAM, GROUND, Terrain(_slope, sigma_m=0.0))
    nees, rmse = _nees_stats(with_map, points, rng)
    assert 2.7 <= nees.mean() <= 3.3 and 0.93 <= np.mean(nees < chi2.ppf(0.95, 3)) <= 0.97
    assert rmse < 2.0
    # The flat-ground assumption puts the subject metres off and is grossly over-confident.
    flat = GroundLocaliser(CAM, GROUND)
    nees_f, err_f = [], []
    for truth in points[:400]:
        det, pose = _sight(truth, rng)
        obs, bad = flat.localise((det,), pose)
        if obs:
            e = obs[0].pos_ned_m - truth
            nees_f.append(e @ np.linalg.solve(obs[0].cov_ned_m2, e))
            err_f.append(np.linalg.norm(e))
    assert np.mean(err_f) > 3 * rmse and np.mean(nees_f) > 30.0


def test_two_bearings_30_degrees_apart_triangulate_within_half_a_metre_honestly():
    # 1 px pixel noise, 0.5° pointing error (a brushless gimbal on an EKF attitude), 0.1 m
    # position: at 20 m each ray is ±0.2 m across; a 30° baseline stretches that along it.
    rng = np.random.default_rng(14)
    deg = math.radians(0.5)
    nees, errs = [], []
    for _ in range(1000):
        truth = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), -1.0])
        sightings = []
        az0 = rng.uniform(-math.pi, math.pi)
        for az in (az0, az0 + math.radians(rng.uniform(30, 90))):
            cam = truth + 20.0 * np.array(
                [math.cos(0.5) * math.cos(az), math.cos(0.5) * math.sin(az), -math.sin(0.5)]
            )
            yaw, pitch = framing(cam, truth)
            R = R_NC_from_gimbal(yaw, pitch, 0.0)
            px, _ = CAM.project((R.T @ (truth - cam))[None])
            det = Detection(0.0, 1, px[0] + rng.normal(0, 1.0, 2), np.eye(2), np.zeros(4), 1, "sim")
            pose = CameraPose(
                0.0,
                cam + rng.normal(0, 0.1, 3),
                np.eye(3) * 0.01,
                yaw + rng.normal(0, deg),
                pitch + rng.normal(0, deg),
                rng.normal(0, deg),
                deg,
                deg,
                deg,
            )
            sightings.append((pose, det))
        obs = triangulate(sightings, CAM)
        assert not isinstance(obs, NoObservation), obs
        e = obs.pos_ned_m - truth
        errs.append(e)
        nees.append(e @ np.linalg.solve(obs.cov_ned_m2, e))
    assert float(np.sqrt(np.mean(np.sum(np.square(errs), axis=1)))) <= 0.5
    assert 2.7 <= np.mean(nees) <= 3.3


def test_parallel_bearings_do_not_triangulate():
    pose = CameraPose(0.0, np.array([0.0, 0, -10]), np.eye(3) * 0.01, 0.0, -0.5, 0.0, DEG, DEG, DEG)
    det = Detection(0.0, 1, np.array([320.0, 240]), np.eye(2), np.zeros(4), 1.0, "t")
    out = triangulate([(pose, det), (pose, det)], CAM)
    assert isinstance(out, NoObservation) and "parallel" in out.reason
    assert isinstance(triangulate([(pose, det)], CAM), NoObservation)


def test_beacon_fix_becomes_an_observation_with_its_accuracy():
    home = (-31.98, 115.82, 20.0)
    obs = beacon_observation(BeaconFix(1.0, -31.9799, 115.82, 21.0, 3.0, 5.0), home)
    assert not isinstance(obs, NoObservation)
    assert abs(obs.pos_ned_m[0] - 11.09) < 0.05 and abs(obs.pos_ned_m[2] + 1.0) < 0.01
    assert np.allclose(np.diag(obs.cov_ned_m2), [9.0, 9.0, 25.0])


@pytest.mark.parametrize(
    "fix",
    [
        BeaconFix(1.0, math.nan, 115.82, 21.0, 3.0, 5.0),
        BeaconFix(1.0, 95.0, 115.82, 21.0, 3.0, 5.0),
        BeaconFix(1.0, -31.98, 115.82, 21.0, 0.0, 5.0),
        BeaconFix(1.0, -27.0, 115.82, 21.0, 3.0, 5.0),  # 500 km away
    ],
)
def test_bad_beacon_fixes_give_no_observation_with_a_reason(fix):
    out = beacon_observation(fix, (-31.98, 115.82, 20.0))
    assert isinstance(out, NoObservation) and out.reason


def test_rangefinder_return_lies_along_the_camera_axis():
    pose = CameraPose(
        0.0, np.array([0.0, 0, -10]), np.zeros((3, 3)), 0.0, -math.pi / 4, 0.0, DEG, DEG, DEG
    )
    obs = range_observation(RangeReading(0.0, 10 * math.sqrt(2), 0.05, math.radians(1.5)), pose)
    assert np.allclose(obs.pos_ned_m, [10.0, 0.0, 0.0], atol=1e-9)
    axis = np.array([1.0, 0, 1]) / math.sqrt(2)
    assert math.isclose(axis @ obs.cov_ned_m2 @ axis, 0.05**2, rel_tol=1e-6)
    assert isinstance(range_observation(RangeReading(0.0, -1.0, 0.05, 0.02), pose), NoObservation)


def test_nan_pose_gives_no_observation_not_an_exception():
    pose = CameraPose(0.0, np.array([math.nan, 0, -10]), np.eye(3), 0.0, -0.5, 0.0, DEG, DEG, DEG)
    det = Detection(0.0, 1, np.array([320.0, 240]), np.eye(2), np.zeros(4), 1.0, "t")
    obs, bad = GroundLocaliser(CAM).localise((det,), pose)
    assert obs == [] and "non-finite" in bad[0].reason


def test_each_observation_says_how_large_its_box_is_at_its_range():
    """The tracker's size consistency: a box's longer side × range / focal length."""
    R = R_NC_from_gimbal(0.0, math.radians(-40.0), 0.0)
    cam = np.array([0.0, 0.0, -20.0])
    target = np.array([20.0 / math.tan(math.radians(40.0)), 0.0, -HEIGHT_M])
    px, _ = CAM.project((R.T @ (target - cam))[None])
    pose = CameraPose(0.0, cam, np.eye(3) * 0.01, 0.0, math.radians(-40.0), 0.0, DEG, DEG, DEG)
    m_per_px = float(np.linalg.norm(target - cam)) / CAM.fx_px

    def det(w_px, h_px):
        box = np.array([px[0, 0] - w_px / 2, px[0, 1] - h_px / 2, w_px, h_px])
        return Detection(0.0, 1, px[0], np.eye(2), box, 1.0, "t")

    loc = GroundLocaliser(CAM, GroundConfig(target_height_m=HEIGHT_M))
    speck, shirt = det(0.15 / m_per_px, 0.1 / m_per_px), det(0.5 / m_per_px, 0.8 / m_per_px)
    obs, bad = loc.localise((speck, shirt, det(0.0, 0.0)), pose)
    assert not bad and len(obs) == 3  # none refused for its size: the tracker judges it
    assert obs[0].extent_m == pytest.approx(0.15, rel=0.02)
    assert obs[1].extent_m == pytest.approx(0.8, rel=0.02)
    assert math.isnan(obs[2].extent_m)  # no box: unknown
