"""Motion models and the Kalman update (batched, and against filterpy)."""

import numpy as np
from filterpy.kalman import KalmanFilter

from chasecam.tracking import ConstantAcceleration, ConstantVelocity, kalman_update
from chasecam.tracking.kalman import kalman_update_batch


def _spd(rng, k):
    a = rng.normal(size=(k, k))
    return a @ a.T + k * np.eye(k)


def test_cv_prediction_moves_position_by_velocity_and_adds_white_acceleration_noise():
    m = ConstantVelocity(accel_sigma_m_s2=2.0)
    x = np.array([1.0, 2, 3, 0.5, -1, 0])
    xp, Pp = m.predict(x, np.zeros((6, 6)), 0.5)
    np.testing.assert_allclose(xp, [1.25, 1.5, 3, 0.5, -1, 0])
    # Q = σ² [[dt³/3, dt²/2], [dt²/2, dt]] per axis
    np.testing.assert_allclose(Pp[0, 0], 4 * 0.125 / 3)
    np.testing.assert_allclose(Pp[0, 3], 4 * 0.125)
    np.testing.assert_allclose(Pp[3, 3], 4 * 0.5)


def test_cv_noise_matches_monte_carlo_of_random_accelerations():
    rng = np.random.default_rng(1)
    sigma, dt, sub = 1.5, 1.0, 200
    h = dt / sub
    # white acceleration of spectral density σ²: per sub-step a ~ N(0, σ²/h)
    a = rng.normal(0, sigma / np.sqrt(h), (20000, sub))
    v = np.cumsum(a * h, axis=1)
    p = np.sum(v * h, axis=1)
    _, P = ConstantVelocity(sigma).predict(np.zeros(6), np.zeros((6, 6)), dt)
    assert abs(np.var(p) / P[0, 0] - 1) < 0.05
    assert abs(np.var(v[:, -1]) / P[3, 3] - 1) < 0.05


def test_ca_prediction_is_exact_for_constant_acceleration_and_batched():
    m = ConstantAcceleration(0.5)
    x = np.zeros((2, 9))
    x[:, 6] = [2.0, -1.0]  # a_n
    xp, Pp = m.predict(x, np.tile(np.eye(9), (2, 1, 1)), 2.0)
    np.testing.assert_allclose(xp[:, 0], [4.0, -2.0])  # ½ a t²
    np.testing.assert_allclose(xp[:, 3], [4.0, -2.0])  # a t
    assert Pp.shape == (2, 9, 9) and np.allclose(Pp, np.swapaxes(Pp, 1, 2))


def test_kalman_update_equals_filterpy_to_1e9_single_and_batched():
    rng = np.random.default_rng(3)
    xs, Ps, zs, Rs = [], [], [], []
    for _ in range(20):
        x, P, z, R = rng.normal(size=6), _spd(rng, 6), rng.normal(size=3), _spd(rng, 3)
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.x, kf.P, kf.R = x.copy(), P.copy(), R.copy()
        kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])
        kf.update(z)
        x1, P1, _ = kalman_update(x, P, z, R)
        np.testing.assert_allclose(x1, kf.x, atol=1e-9, rtol=0)
        np.testing.assert_allclose(P1, kf.P, atol=1e-9, rtol=0)
        xs.append(x), Ps.append(P), zs.append(z), Rs.append(R)
        last = (kf.x.copy(), kf.P.copy())
    xb, Pb = kalman_update_batch(np.array(xs), np.array(Ps), np.array(zs), np.array(Rs))
    np.testing.assert_allclose(xb[-1], last[0], atol=1e-9, rtol=0)
    np.testing.assert_allclose(Pb[-1], last[1], atol=1e-9, rtol=0)
    for i in range(20):
        xi, Pi, _ = kalman_update(xs[i], Ps[i], zs[i], Rs[i])
        np.testing.assert_allclose(xb[i], xi, atol=1e-9, rtol=0)
        np.testing.assert_allclose(Pb[i], Pi, atol=1e-9, rtol=0)
