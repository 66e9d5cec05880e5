"""Bearing cones from pixels and normalised image points."""

from __future__ import annotations

import numpy as np
import pytest
from uncertainty_strategies import rel_frobenius

from chasecam.uncertainty import R_NC, R_NB_from_euler, bearing_from_image_point, bearing_from_pixel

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
