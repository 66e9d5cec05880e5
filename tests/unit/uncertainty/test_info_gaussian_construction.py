"""InfoGaussian construction, inspection and input checking."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from uncertainty_strategies import mean_vector, psd, ray

from chasecam.uncertainty import InfoGaussian, SingularInformationError


def test_from_mean_cov_stores_inverse_covariance_and_information_vector():
    cov = np.array([[4.0, 1.0], [1.0, 2.0]])
    g = InfoGaussian.from_mean_cov([1.0, -2.0], cov)
    np.testing.assert_allclose(g.info, np.linalg.inv(cov), rtol=1e-12)
    np.testing.assert_allclose(g.eta, np.linalg.inv(cov) @ [1.0, -2.0], rtol=1e-12)
    np.testing.assert_allclose(g.mean(), [1.0, -2.0], rtol=1e-12)
    np.testing.assert_allclose(g.cov(), cov, rtol=1e-12)


@settings(deadline=None)
@given(mean=mean_vector(4), cov=psd(4))
def test_mean_and_cov_round_trip_through_information_form(mean, cov):
    g = InfoGaussian.from_mean_cov(mean, cov)
    np.testing.assert_allclose(g.mean(), mean, atol=1e-7 * (1 + np.abs(mean).max()))
    np.testing.assert_allclose(g.cov(), cov, atol=1e-8 * np.abs(cov).max())
    assert g.is_proper() and g.rank() == 4 and g.nullspace().shape == (4, 0)


def test_vacuous_estimate_has_rank_zero_and_no_mean():
    g = InfoGaussian.vacuous(3)
    assert g.dim == 3 and g.rank() == 0
    assert g.nullspace().shape == (3, 3)
    with pytest.raises(SingularInformationError, match="rank 0 < 3"):
        g.mean()
    np.testing.assert_array_equal(g.mean_lstsq(), np.zeros(3))


def test_a_ray_is_rank_two_with_its_direction_as_null_space():
    g = ray(np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 1.0]), 0.5)
    assert g.rank() == 2 and not g.is_proper()
    null = g.nullspace()
    assert null.shape == (3, 1)
    np.testing.assert_allclose(np.abs(null[:, 0]), [0.0, 0.0, 1.0], atol=1e-12)


def test_singular_mean_raises_a_value_error_subclass_and_cov_too():
    g = ray(np.zeros(3), np.array([1.0, 1.0, 0.0]), 1.0)
    with pytest.raises(ValueError, match="rank 2 < 3"):
        g.mean()
    with pytest.raises(SingularInformationError):
        g.cov()
    with pytest.raises(SingularInformationError):
        g.sample(np.random.default_rng(0), 10)


def test_mean_lstsq_of_a_ray_is_its_point_closest_to_the_origin():
    g = ray(np.array([5.0, 3.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.1)
    np.testing.assert_allclose(g.mean_lstsq(), [0.0, 3.0, 0.0], atol=1e-10)


def test_mahalanobis_of_points_on_a_ray_is_zero_and_grows_off_it():
    g = ray(np.zeros(3), np.array([1.0, 0.0, 0.0]), 2.0)
    d2 = g.mahalanobis_sq([[100.0, 0.0, 0.0], [-7.0, 2.0, 0.0], [0.0, 0.0, 4.0]])
    np.testing.assert_allclose(d2, [0.0, 1.0, 4.0], atol=1e-9)


def test_arrays_are_read_only_after_construction():
    g = InfoGaussian.from_mean_cov([0.0, 0.0], np.eye(2))
    with pytest.raises(ValueError):
        g.info[0, 0] = 5.0


@pytest.mark.parametrize(
    ("info", "eta", "message"),
    [
        (np.eye(3), np.zeros(2), "eta must have length 3"),
        (np.ones((3, 2)), np.zeros(3), "must be square"),
        (np.eye(3)[None], np.zeros(3), "2-D matrix"),
        ([[1.0, np.nan], [np.nan, 1.0]], np.zeros(2), "NaN or inf"),
        (np.eye(2), [0.0, np.inf], "NaN or inf"),
        ([[1.0, 0.5], [0.0, 1.0]], np.zeros(2), "not symmetric"),
        (np.diag([1.0, -1.0]), np.zeros(2), "not positive semi-definite"),
        (np.diag([1.0, 0.0]), [1.0, 1.0], "null space of info"),
    ],
)
def test_bad_information_input_raises_a_value_error_naming_the_problem(info, eta, message):
    with pytest.raises(ValueError, match=message):
        InfoGaussian(np.asarray(info, dtype=float), np.asarray(eta, dtype=float))


@pytest.mark.parametrize(
    ("mean", "cov", "message"),
    [
        ([0.0, 0.0], np.diag([1.0, 0.0]), "cov is not positive definite"),
        ([0.0, 0.0, 0.0], np.eye(2), "mean must have length 2"),
        ([[0.0, 0.0]], np.eye(2), "mean must be a vector"),
        ([0.0, np.nan], np.eye(2), "mean contains NaN"),
        ([0.0, 0.0], [[1.0, 2.0], [0.0, 1.0]], "cov is not symmetric"),
    ],
)
def test_bad_moment_input_raises_a_value_error_naming_the_problem(mean, cov, message):
    with pytest.raises(ValueError, match=message):
        InfoGaussian.from_mean_cov(mean, cov)


def test_vacuous_of_zero_dimension_is_rejected():
    with pytest.raises(ValueError, match="k must be >= 1"):
        InfoGaussian.vacuous(0)


def test_dimension_mismatch_in_fusion_is_rejected():
    with pytest.raises(ValueError, match="dimension mismatch: 2 vs 3"):
        InfoGaussian.vacuous(2).fuse(InfoGaussian.vacuous(3))


def test_rank_tolerance_is_absolute_when_given():
    g = InfoGaussian.from_mean_info(np.zeros(2), np.diag([1.0, 1e-6]))
    assert g.rank() == 2
    assert g.rank(tol=1e-3) == 1
    assert not g.is_proper(tol=1e-3)


@settings(deadline=None)
@given(mean=mean_vector(3), cov=psd(3))
def test_least_squares_mean_equals_the_mean_of_a_proper_estimate(mean, cov):
    g = InfoGaussian.from_mean_cov(mean, cov)
    np.testing.assert_allclose(g.mean_lstsq(), g.mean(), atol=1e-6 * (1 + np.abs(mean).max()))


def test_scale_factors_of_the_wrong_length_are_rejected():
    with pytest.raises(ValueError, match="scale factors must have length 3"):
        InfoGaussian.vacuous(3).scale([1.0, 2.0])
