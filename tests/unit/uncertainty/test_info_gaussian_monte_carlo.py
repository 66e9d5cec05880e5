"""InfoGaussian operations against Monte Carlo sample statistics (20 000 samples)."""

from __future__ import annotations

import numpy as np
import pytest
from uncertainty_strategies import ray, rel_frobenius

from chasecam.uncertainty import InfoGaussian, nees, rot_z

N = 20_000
TOL = 0.10


def _sample_cov(x: np.ndarray) -> np.ndarray:
    return np.cov(x, rowvar=False)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


@pytest.fixture
def estimate_a() -> InfoGaussian:
    return InfoGaussian.from_mean_cov(
        [10.0, -4.0, 2.0], [[4.0, 1.2, 0.3], [1.2, 2.0, -0.4], [0.3, -0.4, 1.0]]
    )


@pytest.fixture
def estimate_b() -> InfoGaussian:
    return InfoGaussian.from_mean_cov(
        [9.0, -3.0, 2.5], [[1.0, -0.2, 0.0], [-0.2, 3.0, 0.5], [0.0, 0.5, 0.5]]
    )


def test_samples_reproduce_the_mean_and_covariance(rng, estimate_a):
    x = estimate_a.sample(rng, N)
    assert x.shape == (N, 3)
    assert rel_frobenius(_sample_cov(x), estimate_a.cov()) < TOL
    assert np.all(
        np.abs(x.mean(axis=0) - estimate_a.mean()) < 4 * np.sqrt(np.diag(estimate_a.cov()) / N)
    )


def test_sampling_is_reproducible_from_the_generator_seed(estimate_a):
    a = estimate_a.sample(np.random.default_rng(7), 5)
    b = estimate_a.sample(np.random.default_rng(7), 5)
    np.testing.assert_array_equal(a, b)


def test_fused_covariance_is_the_spread_of_fusing_noisy_measurements(rng, estimate_a, estimate_b):
    truth = np.array([1.0, 2.0, 3.0])
    za = truth + estimate_a.sample(rng, N) - estimate_a.mean()
    zb = truth + estimate_b.sample(rng, N) - estimate_b.mean()
    fused_cov = estimate_a.fuse(estimate_b).cov()
    # each trial: x̂ = (A₁ + A₂)⁻¹ (A₁ z₁ + A₂ z₂)
    xhat = (fused_cov @ (estimate_a.info @ za.T + estimate_b.info @ zb.T)).T
    assert rel_frobenius(_sample_cov(xhat), fused_cov) < TOL
    covs = np.broadcast_to(fused_cov, (N, 3, 3))
    assert abs(float(np.mean(nees(xhat, covs, np.broadcast_to(truth, (N, 3))))) - 3.0) < 0.1


def test_linearly_mapped_covariance_matches_mapped_samples(rng, estimate_a):
    mat = np.array([[1.0, 2.0, 0.0], [0.0, -1.0, 3.0], [0.5, 0.0, 1.0]])
    b = np.array([100.0, -20.0, 5.0])
    out = estimate_a.linear_map(mat, b)
    y = estimate_a.sample(rng, N) @ mat.T + b
    assert rel_frobenius(_sample_cov(y), out.cov()) < TOL
    assert np.linalg.norm(y.mean(axis=0) - out.mean()) < 0.1


def test_wide_linearly_mapped_covariance_matches_mapped_samples(rng, estimate_a):
    mat = np.array([[1.0, 1.0, 1.0], [0.0, 2.0, -1.0]])
    out = estimate_a.linear_map(mat)
    y = estimate_a.sample(rng, N) @ mat.T
    assert rel_frobenius(_sample_cov(y), out.cov()) < TOL


def test_rotated_covariance_matches_rotated_samples(rng, estimate_a):
    r = rot_z(0.7) @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    out = estimate_a.rotate(r)
    y = estimate_a.sample(rng, N) @ r.T
    assert rel_frobenius(_sample_cov(y), out.cov()) < TOL
    # and not the transposed convention, which a wrong formula would give
    assert rel_frobenius(_sample_cov(y), r.T @ estimate_a.cov() @ r) > 3 * TOL


def test_scaled_covariance_matches_scaled_samples(rng, estimate_a):
    s = np.array([3.0, -0.5, 2.0])
    out = estimate_a.scale(s)
    y = estimate_a.sample(rng, N) * s
    assert rel_frobenius(_sample_cov(y), out.cov()) < TOL


def test_vector_sum_covariance_matches_sums_of_independent_samples(rng, estimate_a, estimate_b):
    out = estimate_a.vector_sum(estimate_b)
    y = estimate_a.sample(rng, N) + estimate_b.sample(rng, N)
    assert rel_frobenius(_sample_cov(y), out.cov()) < TOL
    assert np.linalg.norm(y.mean(axis=0) - out.mean()) < 0.1


def test_covariance_intersection_is_consistent_for_strongly_correlated_inputs(rng):
    # two sensors sharing a common error source (correlation ~0.8), treated as unknown
    truth = np.zeros(2)
    common = rng.multivariate_normal(np.zeros(2), np.diag([4.0, 1.0]), N)
    ea = common + rng.multivariate_normal(np.zeros(2), np.diag([1.0, 0.25]), N)
    eb = common + rng.multivariate_normal(np.zeros(2), np.diag([0.25, 1.0]), N)
    a = InfoGaussian.from_mean_cov(truth, np.diag([5.0, 1.25]))
    b = InfoGaussian.from_mean_cov(truth, np.diag([4.25, 2.0]))
    ci = a.covariance_intersection(b)
    ci_cov = ci.cov()
    w = float(
        (a.info - b.info).ravel() @ (ci.info - b.info).ravel() / np.sum((a.info - b.info) ** 2)
    )
    xhat = (ci_cov @ (w * a.info @ (truth + ea).T + (1 - w) * b.info @ (truth + eb).T)).T
    true_cov = _sample_cov(xhat)
    # CI's covariance bounds the real spread; naive fusion claims far less than it
    assert np.linalg.eigvalsh(ci_cov - true_cov)[0] > -0.02 * np.abs(true_cov).max()
    naive = a.fuse(b).cov()
    xnaive = (naive @ (a.info @ (truth + ea).T + b.info @ (truth + eb).T)).T
    assert np.linalg.eigvalsh(naive - _sample_cov(xnaive))[0] < -0.5


def test_two_noisy_bearings_triangulate_consistently(rng):
    # two cameras 40 m apart see a point; each ray is rank 2 with 0.2 m transverse σ
    truth = np.array([20.0, 30.0, -5.0])
    cams = [np.array([0.0, 0.0, -10.0]), np.array([40.0, 0.0, -10.0])]
    sigma = 0.2
    estimates, covs = [], []
    for _ in range(2000):
        fused = InfoGaussian.vacuous(3)
        for cam in cams:
            d = (truth - cam) / np.linalg.norm(truth - cam)
            perp = np.linalg.svd(np.eye(3) - np.outer(d, d))[0][:, :2]
            seen = truth + perp @ rng.normal(0.0, sigma, 2)
            fused = fused.fuse(ray(seen, d, sigma))
        estimates.append(fused.mean())
        covs.append(fused.cov())
    values = nees(np.array(estimates), np.array(covs), np.broadcast_to(truth, (2000, 3)))
    assert 2.8 < float(np.mean(values)) < 3.2
