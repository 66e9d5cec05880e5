"""Unscented transform against exact linear results and Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from uncertainty_strategies import proper_gaussian, rel_frobenius

from chasecam.uncertainty import InfoGaussian, SingularInformationError, unscented_transform


@settings(derandomize=True, deadline=None, max_examples=30)
@given(g=proper_gaussian(3))
def test_a_linear_function_is_propagated_exactly(g):
    mat = np.array([[1.0, 2.0, 0.0], [0.0, -1.0, 3.0]])
    out = unscented_transform(g, lambda x: mat @ x + 1.0)
    assert rel_frobenius(out.cov(), mat @ g.cov() @ mat.T) < 1e-8
    np.testing.assert_allclose(out.mean(), mat @ g.mean() + 1.0, atol=1e-6 * 300)


def test_range_and_bearing_to_position_matches_monte_carlo():
    rng = np.random.default_rng(4)
    # 50 m at bearing 30° with 2 m and 8° σ: visibly curved ("banana") in x, y
    polar = InfoGaussian.from_mean_cov(
        [50.0, np.radians(30.0)], np.diag([2.0, np.radians(8.0)]) ** 2
    )

    def to_xy(p):
        return np.array([p[0] * np.cos(p[1]), p[0] * np.sin(p[1])])

    out = unscented_transform(polar, to_xy)
    samples = polar.sample(rng, 20_000)
    xy = np.column_stack(
        [samples[:, 0] * np.cos(samples[:, 1]), samples[:, 0] * np.sin(samples[:, 1])]
    )
    assert rel_frobenius(out.cov(), np.cov(xy, rowvar=False)) < 0.1
    # the unscented mean catches the inward bias that linearisation misses
    mc_mean = xy.mean(axis=0)
    assert np.linalg.norm(out.mean() - mc_mean) < 0.25 * np.linalg.norm(
        to_xy(polar.mean()) - mc_mean
    )


def test_additive_noise_is_added_to_the_output_covariance():
    g = InfoGaussian.from_mean_cov([0.0], [[1.0]])
    out = unscented_transform(g, lambda x: 2.0 * x, noise_cov=[[0.5]])
    assert out.cov()[0, 0] == pytest.approx(4.5)


def test_degenerate_or_non_finite_outputs_are_rejected():
    g = InfoGaussian.from_mean_cov([0.0], [[1.0]])
    with pytest.raises(ValueError, match="finite"):
        unscented_transform(g, lambda x: np.array([np.nan]))
    with pytest.raises(ValueError, match="cov is not positive definite"):
        unscented_transform(g, lambda x: np.array([x[0], x[0], x[0]]))
    with pytest.raises(SingularInformationError):
        unscented_transform(InfoGaussian.vacuous(2), lambda x: x)
