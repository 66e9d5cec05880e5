"""Batched Bhattacharyya/Mahalanobis distances, NEES and chi-square helpers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chasecam.uncertainty import (
    InfoGaussian,
    bhattacharyya,
    bhattacharyya_matrix,
    chi2_gate,
    is_nees_consistent,
    mahalanobis_sq_info,
    mahalanobis_sq_matrix,
    mahalanobis_sq_matrix_info,
    nees,
    nees_interval,
    stack_moments,
)


def _random_set(rng: np.random.Generator, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    x = rng.standard_normal((n, k, k))
    covs = x @ np.swapaxes(x, 1, 2) + 0.05 * np.eye(k)
    return rng.normal(0.0, 5.0, (n, k)), covs


def _bhattacharyya_ref(m1, c1, m2, c2) -> float:
    s = 0.5 * (c1 + c2)
    d = m1 - m2
    _, ld_s = np.linalg.slogdet(s)
    _, ld_1 = np.linalg.slogdet(c1)
    _, ld_2 = np.linalg.slogdet(c2)
    return float(d @ np.linalg.solve(s, d) / 8.0 + 0.5 * (ld_s - 0.5 * ld_1 - 0.5 * ld_2))


@settings(deadline=None, max_examples=25)
@given(
    seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12), m=st.integers(1, 12), k=st.integers(1, 6)
)
def test_batched_distances_equal_a_per_pair_reference_loop(seed, n, m, k):
    rng = np.random.default_rng(seed)
    ma, ca = _random_set(rng, n, k)
    mb, cb = _random_set(rng, m, k)
    bd = bhattacharyya_matrix(ma, ca, mb, cb)
    md = mahalanobis_sq_matrix(ma, ca, mb, cb)
    assert bd.shape == md.shape == (n, m)
    for i in range(n):
        for j in range(m):
            d = ma[i] - mb[j]
            ref_m = d @ np.linalg.solve(ca[i] + cb[j], d)
            assert abs(md[i, j] - ref_m) <= 1e-9 * max(1.0, abs(ref_m))
            ref_b = _bhattacharyya_ref(ma[i], ca[i], mb[j], cb[j])
            assert abs(bd[i, j] - ref_b) <= 1e-9 * max(1.0, abs(ref_b))


def test_hundred_by_hundred_matrices_equal_the_reference_loop():
    rng = np.random.default_rng(100)
    ma, ca = _random_set(rng, 100, 3)
    mb, cb = _random_set(rng, 100, 3)
    bd = bhattacharyya_matrix(ma, ca, mb, cb)
    ref = np.array(
        [[_bhattacharyya_ref(ma[i], ca[i], mb[j], cb[j]) for j in range(100)] for i in range(100)]
    )
    np.testing.assert_allclose(bd, ref, rtol=1e-9, atol=1e-9)


def test_bhattacharyya_of_a_gaussian_with_itself_is_zero_and_distance_is_symmetric():
    a = InfoGaussian.from_mean_cov([1.0, 2.0, 3.0], np.diag([1.0, 2.0, 3.0]))
    b = InfoGaussian.from_mean_cov(
        [2.0, 2.0, 1.0], [[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]]
    )
    assert bhattacharyya(a, a) == pytest.approx(0.0, abs=1e-14)
    assert bhattacharyya(a, b) == pytest.approx(bhattacharyya(b, a), rel=1e-12)
    assert bhattacharyya(a, b) > 0.1


def test_bhattacharyya_of_equal_covariances_is_an_eighth_of_the_mahalanobis_distance():
    cov = np.array([[[2.0, 0.3], [0.3, 1.0]]])
    ma, mb = np.array([[0.0, 0.0]]), np.array([[3.0, -1.0]])
    bd = bhattacharyya_matrix(ma, cov, mb, cov)[0, 0]
    d = mb[0] - ma[0]
    assert bd == pytest.approx(d @ np.linalg.solve(cov[0], d) / 8.0, rel=1e-12)
    # Mahalanobis uses Σ₁ + Σ₂
    md = mahalanobis_sq_matrix(ma, cov, mb, cov)[0, 0]
    assert md == pytest.approx(d @ np.linalg.solve(2 * cov[0], d), rel=1e-12)


def test_stack_moments_feeds_the_batched_functions():
    gs = [InfoGaussian.from_mean_cov([float(i), 0.0], np.eye(2) * (i + 1)) for i in range(3)]
    means, covs = stack_moments(gs)
    assert means.shape == (3, 2) and covs.shape == (3, 2, 2)
    np.testing.assert_allclose(np.diag(mahalanobis_sq_matrix(means, covs, means, covs)), 0.0)


def _case(ma, ca, mb, cb):
    return tuple(np.asarray(x, dtype=float) for x in (ma, ca, mb, cb))


EYE3, EYE2 = np.eye(3)[None], np.eye(2)[None]
NOT_SYM = np.array([[[1.0, 1.0], [0.0, 1.0]]])
INDEF = np.diag([1.0, -1.0])[None]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            _case(np.zeros((2, 3)), np.repeat(EYE3, 2, 0), np.zeros((1, 2)), EYE2),
            "dimension mismatch",
        ),
        (_case(np.zeros(3), EYE3, np.zeros((1, 3)), EYE3), "means_a must have shape"),
        (
            _case(np.zeros((2, 3)), EYE3, np.zeros((1, 3)), EYE3),
            r"covs_a must have shape \(2, 3, 3\)",
        ),
        (_case(np.zeros((1, 3)), EYE3, np.full((1, 3), np.nan), EYE3), "means_b contains NaN"),
        (_case(np.zeros((1, 2)), NOT_SYM, np.zeros((1, 2)), EYE2), r"covs_a\[0\] is not symmetric"),
        (_case(np.zeros((1, 2)), INDEF, np.zeros((1, 2)), INDEF), "not positive definite"),
    ],
)
def test_bad_distance_input_raises_a_value_error_naming_the_problem(args, message):
    with pytest.raises(ValueError, match=message):
        bhattacharyya_matrix(*args)


def test_nees_is_the_squared_mahalanobis_error_per_estimate():
    mean = np.array([[0.0, 0.0], [1.0, 1.0]])
    cov = np.array([np.diag([1.0, 4.0]), np.diag([0.25, 1.0])])
    truth = np.array([[1.0, 2.0], [1.5, 1.0]])
    np.testing.assert_allclose(nees(mean, cov, truth), [2.0, 1.0], rtol=1e-12)


def test_nees_of_a_consistent_estimator_averages_to_the_dimension():
    rng = np.random.default_rng(3)
    cov = np.array([[2.0, 0.5, 0.1], [0.5, 1.0, 0.0], [0.1, 0.0, 0.5]])
    err = rng.multivariate_normal(np.zeros(3), cov, 5000)
    values = nees(np.zeros((5000, 3)), np.broadcast_to(cov, (5000, 3, 3)), err)
    assert abs(float(values.mean()) - 3.0) < 0.1
    assert is_nees_consistent(values, 3)
    # an estimator that claims half the covariance is caught
    assert not is_nees_consistent(
        nees(np.zeros((5000, 3)), np.broadcast_to(cov / 2, (5000, 3, 3)), err), 3
    )


def test_nees_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="shape"):
        nees(np.zeros((2, 3)), np.stack([np.eye(3)] * 2), np.zeros((3, 3)))


def test_chi_square_gate_and_nees_interval_have_textbook_values():
    assert chi2_gate(3, 0.95) == pytest.approx(7.814727903, rel=1e-8)
    assert chi2_gate(2, 0.99) == pytest.approx(9.210340372, rel=1e-8)
    lo, hi = nees_interval(3, 50, 0.95)
    assert lo == pytest.approx(2.36, abs=0.01) and hi == pytest.approx(3.72, abs=0.01)
    with pytest.raises(ValueError, match="prob must be in"):
        chi2_gate(3, 1.0)


def test_information_form_distance_equals_the_covariance_form_for_proper_estimates():
    rng = np.random.default_rng(8)
    ma, ca = _random_set(rng, 7, 3)
    mb, cb = _random_set(rng, 5, 3)
    ia, ib = np.linalg.inv(ca), np.linalg.inv(cb)
    np.testing.assert_allclose(
        mahalanobis_sq_matrix_info(ma, ia, mb, ib), mahalanobis_sq_matrix(ma, ca, mb, cb), rtol=1e-8
    )


def test_distance_from_a_ray_to_a_point_is_its_perpendicular_offset_over_the_summed_variance():
    from uncertainty_strategies import ray

    obs = ray(np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.5)
    track = InfoGaussian.from_mean_cov([40.0, 3.0, -4.0], np.eye(3) * 2.0)
    # perpendicular offset 5 m; variance across the ray 0.25 + 2
    assert mahalanobis_sq_info(obs, track) == pytest.approx(25.0 / 2.25, rel=1e-10)
    assert mahalanobis_sq_info(track, obs) == pytest.approx(25.0 / 2.25, rel=1e-10)


def test_information_form_distance_of_estimates_blind_in_a_common_direction_is_rejected():
    from uncertainty_strategies import ray

    a = ray(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.5)
    b = ray(np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.5)
    with pytest.raises(ValueError, match="singular"):
        mahalanobis_sq_info(a, b)


def test_nearly_singular_pair_covariance_is_rejected_rather_than_trusted():
    cov = np.array([[[1.0, 1.0 - 1e-15], [1.0 - 1e-15, 1.0]]])
    with pytest.raises(ValueError, match="singular"):
        mahalanobis_sq_matrix(np.zeros((1, 2)), cov, np.ones((1, 2)), cov)


def test_pairs_of_very_different_scale_are_each_judged_on_their_own_scale():
    covs = np.array([np.eye(2) * 1e-14, np.eye(2) * 1e6])
    means = np.array([[0.0, 0.0], [1.0, 0.0]])
    d = mahalanobis_sq_matrix(means, covs, means, covs)
    np.testing.assert_allclose(np.diag(d), 0.0)
    assert d[0, 1] == pytest.approx(1.0 / (1e-14 + 1e6))
