"""Bearing cones from pixels and normalised image points."""

from __future__ import annotations

import numpy as np
import pytest
from uncertainty_strategies import rel_frobenius

from chasecam.uncertainty import (
    R_NC,
    BearingCone,
    InfoGaussian,
    NoObservation,
    NoObservationReason,
    R_NB_from_euler,
    bearing_from_image_point,
    bearing_from_pixel,
    nees,
    triangulate,
)

K = np.array([[500.0, 0.0, 320.0], [0.0, 480.0, 240.0], [0.0, 0.0, 1.0]])
APEX = np.array([5.0, -3.0, -30.0])


def test_centre_pixel_of_a_downward_camera_gives_a_vertical_cone_of_pixel_over_focal_width():
    cone = bearing_from_pixel(APEX, R_NC(0.0, -np.pi / 2), [320.0, 240.0], K, np.diag([4.0, 9.0]))
    np.testing.assert_allclose(cone.axis, [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(cone.ang_cov_rad2, np.diag([4.0 / 500**2, 9.0 / 480**2]), rtol=1e-12)
    # basis columns are image right (east, at yaw 0 looking down) and image down (south)
    np.testing.assert_allclose(cone.basis, [[0.0, -1.0], [1.0, 0.0], [0.0, 0.0]], atol=1e-15)


def test_off_centre_pixel_noise_matches_monte_carlo_of_exact_rays():
    rng = np.random.default_rng(11)
    r_nc = R_NC(0.3, -0.6, 0.05, R_NB=R_NB_from_euler(0.1, -0.05, 1.2))
    uv = np.array([610.0, 40.0])
    cov_px = np.array([[9.0, 3.0], [3.0, 4.0]])
    cone = bearing_from_pixel(APEX, r_nc, uv, K, cov_px)
    pix = rng.multivariate_normal(uv, cov_px, 20_000)
    rays_c = np.linalg.solve(K, np.column_stack([pix, np.ones(len(pix))]).T).T
    rays_n = rays_c @ r_nc.T
    theta = (rays_n @ cone.basis) / (rays_n @ cone.axis)[:, None]
    assert rel_frobenius(np.cov(theta, rowvar=False), cone.ang_cov_rad2) < 0.05
    assert np.all(np.abs(theta.mean(axis=0)) < 4 * np.sqrt(np.diag(cone.ang_cov_rad2) / 20_000))
    # the noiseless pixel's ray is the axis
    exact = r_nc @ np.linalg.solve(K, [uv[0], uv[1], 1.0])
    np.testing.assert_allclose(cone.axis, exact / np.linalg.norm(exact), atol=1e-12)


def test_image_point_and_pixel_constructors_agree():
    r_nc = R_NC(0.0, -0.4)
    a = bearing_from_pixel(APEX, r_nc, [100.0, 300.0], K, np.eye(2))
    xy = [(100.0 - 320.0) / 500.0, (300.0 - 240.0) / 480.0]
    b = bearing_from_image_point(APEX, r_nc, xy, np.diag([1 / 500**2, 1 / 480**2]))
    np.testing.assert_allclose(a.quadratic_form, b.quadratic_form, rtol=1e-10)


@pytest.mark.parametrize(
    ("k", "message"),
    [
        (np.eye(3) * [500.0, 500.0, 2.0], "camera_matrix must be"),
        (np.array([[-500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]]), "f > 0"),
        (np.eye(2), "shape"),
    ],
)
def test_bad_intrinsics_are_rejected(k, message):
    with pytest.raises(ValueError, match=message):
        bearing_from_pixel(APEX, np.eye(3), [0.0, 0.0], k, np.eye(2))


def test_non_rotation_camera_attitude_is_rejected():
    with pytest.raises(ValueError, match="R_NC must be a rotation"):
        bearing_from_image_point(APEX, 2 * np.eye(3), [0.0, 0.0], np.eye(2) * 1e-6)


def _noisy_bearing(truth, apex, sigma_rad, rng):
    exact = BearingCone(apex, truth - apex, np.eye(2))
    seen = exact.axis + exact.basis @ rng.normal(0.0, sigma_rad, 2)
    return BearingCone(apex, seen, sigma_rad**2 * np.eye(2))


CAMS = [np.array([0.0, 0.0, -20.0]), np.array([30.0, -10.0, -25.0]), np.array([5.0, 40.0, -15.0])]


def test_noiseless_bearings_triangulate_to_the_point_they_see():
    truth = np.array([20.0, 15.0, -1.5])
    cones = [BearingCone(c, truth - c, np.eye(2) * 1e-4) for c in CAMS]
    est = triangulate(cones)
    assert isinstance(est, InfoGaussian)
    np.testing.assert_allclose(est.mean(), truth, atol=1e-6)


def test_triangulated_estimates_of_noisy_bearings_have_nees_near_three():
    rng = np.random.default_rng(21)
    truth = np.array([20.0, 15.0, -1.5])
    means, covs = [], []
    for _ in range(1000):
        est = triangulate([_noisy_bearing(truth, c, 0.01, rng) for c in CAMS[:2]])
        assert isinstance(est, InfoGaussian)
        means.append(est.mean())
        covs.append(est.cov())
    values = nees(np.array(means), np.array(covs), np.broadcast_to(truth, (1000, 3)))
    assert 2.75 < float(np.mean(values)) < 3.25


def test_parallel_bearings_do_not_triangulate_without_a_prior():
    cones = [BearingCone([0.0, y, -20.0], [1.0, 0.0, 0.0], np.eye(2) * 1e-4) for y in (0.0, 5.0)]
    obs = triangulate(cones)
    assert isinstance(obs, NoObservation) and obs.reason is NoObservationReason.NO_INTERSECTION
    prior = InfoGaussian.from_mean_cov([50.0, 2.5, -20.0], np.eye(3) * 100.0)
    assert isinstance(triangulate(cones, prior=prior), InfoGaussian)


def test_bearings_that_meet_behind_a_camera_give_no_observation():
    cones = [
        BearingCone([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], np.eye(2) * 1e-4),
        BearingCone([10.0, 0.0, 0.0], [1.0, -1.0, 0.0], np.eye(2) * 1e-4),
    ]
    obs = triangulate(cones)
    assert isinstance(obs, NoObservation) and obs.reason is NoObservationReason.BEHIND_CAMERA


def test_triangulate_needs_two_views_or_a_prior():
    with pytest.raises(ValueError, match="two or more cones"):
        triangulate([BearingCone(APEX, [1.0, 0.0, 0.0], np.eye(2) * 1e-4)])
