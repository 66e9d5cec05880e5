"""The information form used the way tracking will: 6-state predict and partial updates."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from uncertainty_strategies import proper_gaussian, rel_frobenius

from chasecam.uncertainty import InfoGaussian


def _cv_model(dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    """Constant-velocity transition F and white-acceleration process noise Q (6-state)."""
    eye = np.eye(3)
    f = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
    qm = q * np.block([[dt**3 / 3 * eye, dt**2 / 2 * eye], [dt**2 / 2 * eye, dt * eye]])
    return f, qm


@settings(deadline=None, max_examples=40)
@given(prior=proper_gaussian(6), dt=st.floats(0.01, 2.0), q=st.floats(0.01, 10.0))
def test_predict_by_linear_map_and_vector_sum_is_the_kalman_predict(prior, dt, q):
    f, qm = _cv_model(dt, q)
    pred = prior.linear_map(f).vector_sum(InfoGaussian.from_mean_cov(np.zeros(6), qm))
    # P' = F P Fᵀ + Q,  x' = F x
    assert rel_frobenius(pred.cov(), f @ prior.cov() @ f.T + qm) < 1e-7
    np.testing.assert_allclose(pred.mean(), f @ prior.mean(), atol=1e-6 * 200)


@settings(deadline=None, max_examples=40)
@given(prior=proper_gaussian(6), z=st.tuples(*[st.floats(-50.0, 50.0)] * 3))
def test_fusing_a_linear_measurement_is_the_kalman_update(prior, z):
    h = np.hstack([np.eye(3), np.zeros((3, 3))])
    r = np.diag([0.5, 0.5, 2.0])
    post = prior.fuse(InfoGaussian.from_linear_measurement(h, z, r))
    p = prior.cov()
    # K = P Hᵀ (H P Hᵀ + R)⁻¹;  x⁺ = x + K (z − H x);  P⁺ = (I − K H) P
    gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
    mean = prior.mean() + gain @ (np.asarray(z) - h @ prior.mean())
    cov = (np.eye(6) - gain @ h) @ p
    assert rel_frobenius(post.cov(), 0.5 * (cov + cov.T)) < 1e-6
    np.testing.assert_allclose(post.mean(), mean, atol=1e-5 * (1 + np.abs(mean).max()))


def test_two_position_fixes_make_an_unknown_velocity_known():
    h = np.hstack([np.eye(3), np.zeros((3, 3))])
    r = np.eye(3) * 0.25
    f, qm = _cv_model(1.0, 1e-3)
    noise = InfoGaussian.from_mean_cov(np.zeros(6), qm)
    est = InfoGaussian.from_linear_measurement(h, [0.0, 0.0, -10.0], r)
    assert est.rank() == 3  # position known, velocity not
    est = est.linear_map(f).vector_sum(noise)
    assert est.rank() == 3  # still blind to velocity: noise adds no information
    est = est.fuse(InfoGaussian.from_linear_measurement(h, [2.0, 1.0, -10.0], r))
    assert est.is_proper()
    np.testing.assert_allclose(est.mean()[3:], [2.0, 1.0, 0.0], atol=1e-3)
    # velocity variance ≈ (σ₁² + σ₂²)/dt² for two fixes
    assert np.diag(est.cov())[3:] == pytest.approx([0.5, 0.5, 0.5], rel=0.01)


def test_a_barometric_altitude_is_rank_one_in_position():
    baro = InfoGaussian.from_linear_measurement([[0.0, 0.0, 1.0]], [-30.0], [[4.0]])
    assert baro.rank() == 1
    np.testing.assert_allclose(baro.mean_lstsq(), [0.0, 0.0, -30.0])
    with pytest.raises(ValueError, match="noise_cov is not positive definite"):
        InfoGaussian.from_linear_measurement([[0.0, 0.0, 1.0]], [-30.0], [[0.0]])
    with pytest.raises(ValueError, match="H must have shape"):
        InfoGaussian.from_linear_measurement([[0.0, 0.0, 1.0]], [-30.0, 1.0], np.eye(2))
