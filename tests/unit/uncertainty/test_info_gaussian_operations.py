"""InfoGaussian operations against their covariance-form formulas (property tests)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from uncertainty_strategies import (
    mean_vector,
    proper_gaussian,
    ray,
    rel_frobenius,
    rotation,
    singular_gaussian,
)

from chasecam.uncertainty import InfoGaussian, joint

PROPS = settings(deadline=None, max_examples=60)
scale_factor = st.floats(0.1, 10.0).flatmap(lambda v: st.sampled_from([v, -v]))


@PROPS
@given(a=proper_gaussian(3), b=proper_gaussian(3))
def test_fusion_matches_the_covariance_form_product_of_gaussians(a, b):
    f = a.fuse(b)
    # Σ = (Σ₁⁻¹ + Σ₂⁻¹)⁻¹,  μ = Σ (Σ₁⁻¹μ₁ + Σ₂⁻¹μ₂)
    cov = np.linalg.inv(np.linalg.inv(a.cov()) + np.linalg.inv(b.cov()))
    mean = cov @ (np.linalg.solve(a.cov(), a.mean()) + np.linalg.solve(b.cov(), b.mean()))
    assert rel_frobenius(f.cov(), cov) < 1e-8
    np.testing.assert_allclose(f.mean(), mean, atol=1e-6 * (1 + np.abs(mean).max()))


@PROPS
@given(a=proper_gaussian(3), data=st.data())
def test_fusing_an_estimate_with_the_vacuous_one_changes_nothing(a, data):
    f = a.fuse(InfoGaussian.vacuous(3))
    np.testing.assert_array_equal(f.info, a.info)
    np.testing.assert_array_equal(f.eta, a.eta)


def test_two_skew_rays_fuse_into_a_proper_estimate_at_their_closest_point():
    # ray 1 along x through (0, 0, 0); ray 2 along y through (0, 0, 2): closest points
    # (0, 0, 0) and (0, 0, 2), so equal-σ fusion lands on the midpoint (0, 0, 1).
    r1 = ray(np.array([3.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.5)
    r2 = ray(np.array([0.0, -4.0, 2.0]), np.array([0.0, 1.0, 0.0]), 0.5)
    assert r1.rank() == 2 and r2.rank() == 2
    f = r1.fuse(r2)
    assert f.is_proper()
    np.testing.assert_allclose(f.mean(), [0.0, 0.0, 1.0], atol=1e-12)
    # along z both rays inform: σ² = 0.25/2; along x only ray 2, along y only ray 1
    np.testing.assert_allclose(np.diag(f.cov()), [0.25, 0.25, 0.125], rtol=1e-12)


def test_unequal_rays_fuse_at_the_information_weighted_closest_point():
    r1 = ray(np.zeros(3), np.array([1.0, 0.0, 0.0]), 1.0)
    r2 = ray(np.array([0.0, 0.0, 3.0]), np.array([0.0, 1.0, 0.0]), 2.0)
    # z: weights 1 and 1/4 → z = (0·1 + 3·0.25) / 1.25 = 0.6
    np.testing.assert_allclose(r1.fuse(r2).mean(), [0.0, 0.0, 0.6], atol=1e-12)


def test_parallel_rays_stay_singular_after_fusion():
    r1 = ray(np.zeros(3), np.array([1.0, 0.0, 0.0]), 1.0)
    r2 = ray(np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]), 1.0)
    f = r1.fuse(r2)
    assert f.rank() == 2
    np.testing.assert_allclose(f.mean_lstsq(), [0.0, 0.5, 0.0], atol=1e-12)


@PROPS
@given(g=proper_gaussian(3), m=st.data(), b=mean_vector(3))
def test_square_linear_map_matches_m_sigma_m_transpose(g, m, b):
    mat = m.draw(rotation(3)) @ np.diag(m.draw(st.tuples(*[scale_factor] * 3)))
    out = g.linear_map(mat, b)
    assert rel_frobenius(out.cov(), mat @ g.cov() @ mat.T) < 1e-8
    np.testing.assert_allclose(out.mean(), mat @ g.mean() + b, atol=1e-6 * (1 + np.abs(b).max()))


@PROPS
@given(g=proper_gaussian(4), m=st.data())
def test_wide_linear_map_of_a_proper_estimate_matches_m_sigma_m_transpose(g, m):
    mat = m.draw(rotation(4))[:2] * 3.0
    out = g.linear_map(mat)
    assert out.dim == 2
    assert rel_frobenius(out.cov(), mat @ g.cov() @ mat.T) < 1e-8
    np.testing.assert_allclose(out.mean(), mat @ g.mean(), atol=1e-6 * (1 + np.abs(g.mean()).max()))


@PROPS
@given(g=singular_gaussian(3, rank=2), r=rotation(3), b=mean_vector(3))
def test_rotating_a_singular_estimate_rotates_its_null_space_and_valley(g, r, b):
    out = g.linear_map(r, b)
    assert out.rank() == 2
    null_in, null_out = g.nullspace()[:, 0], out.nullspace()[:, 0]
    assert abs(abs(null_out @ (r @ null_in)) - 1.0) < 1e-8
    # every point of the input valley maps to a point of the output valley
    p = g.mean_lstsq() + 17.0 * null_in
    assert out.mahalanobis_sq(r @ p + b) < 1e-6 * (1.0 + np.abs(p).max() ** 2)


@PROPS
@given(g=singular_gaussian(3, rank=2), r=rotation(3))
def test_wide_map_of_a_singular_estimate_equals_marginal_of_the_rotated_one(g, r):
    # y = first two rows of R x: the same as rotating then marginalising
    expected = g.rotate(r).marginal([0, 1])
    out = g.linear_map(r[:2])
    np.testing.assert_allclose(out.info, expected.info, atol=1e-8 * np.abs(g.info).max())
    np.testing.assert_allclose(out.eta, expected.eta, atol=1e-6 * (1 + np.abs(g.eta).max()))


def test_projecting_a_ray_along_its_direction_gives_a_proper_two_dimensional_point():
    g = ray(np.array([0.0, 2.0, -1.0]), np.array([1.0, 0.0, 0.0]), 0.3)
    out = g.linear_map([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(out.mean(), [2.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(out.cov(), 0.09 * np.eye(2), rtol=1e-10)


def test_projecting_a_ray_across_its_direction_knows_nothing():
    g = ray(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.3)
    out = g.linear_map([[1.0, 0.0, 0.0]])
    assert out.rank() == 0


@pytest.mark.parametrize(
    ("mat", "message"),
    [
        (np.ones((4, 3)), "into a larger space"),
        ([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], "rank-deficient"),
        (np.ones((3, 2)), "shape"),
        ([[np.nan, 0.0, 0.0]], "NaN"),
    ],
)
def test_degenerate_linear_maps_raise_a_value_error_naming_the_problem(mat, message):
    g = InfoGaussian.from_mean_cov(np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match=message):
        g.linear_map(mat)


@PROPS
@given(g=proper_gaussian(3), r=rotation(3))
def test_rotation_matches_r_sigma_r_transpose_and_eq_13(g, r):
    out = g.rotate(r)
    assert rel_frobenius(out.cov(), r @ g.cov() @ r.T) < 1e-8
    np.testing.assert_allclose(out.mean(), r @ g.mean(), atol=1e-6 * (1 + np.abs(g.mean()).max()))
    # thesis eq. 12 with its R taken as the inverse map: C' = R_t⁻¹ C R_t, R_t = Rᵀ
    np.testing.assert_allclose(out.info, r @ g.info @ r.T, atol=1e-9 * np.abs(g.info).max())


def test_rotate_rejects_reflections_and_non_orthonormal_matrices():
    g = InfoGaussian.from_mean_cov(np.zeros(2), np.eye(2))
    with pytest.raises(ValueError, match="reflection"):
        g.rotate(np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="not orthonormal"):
        g.rotate(2.0 * np.eye(2))


@PROPS
@given(g=proper_gaussian(3), s=st.tuples(*[scale_factor] * 3))
def test_scale_matches_s_sigma_s_and_eq_10(g, s):
    sm = np.diag(s)
    out = g.scale(np.array(s))
    assert rel_frobenius(out.cov(), sm @ g.cov() @ sm) < 1e-8
    np.testing.assert_allclose(out.mean(), sm @ g.mean(), atol=1e-6 * (1 + np.abs(g.mean()).max()))


def test_isotropic_scale_reproduces_thesis_eq_9():
    g = InfoGaussian.from_mean_cov([1.0, 2.0], [[2.0, 0.3], [0.3, 1.0]])
    np.testing.assert_allclose(g.scale(3.0).info, g.info / 9.0, rtol=1e-12)


def test_scale_by_zero_is_rejected():
    with pytest.raises(ValueError, match="non-zero"):
        InfoGaussian.vacuous(2).scale([1.0, 0.0])


@PROPS
@given(a=proper_gaussian(3), b=proper_gaussian(3))
def test_vector_sum_adds_covariances_and_means(a, b):
    out = a.vector_sum(b)
    assert rel_frobenius(out.cov(), a.cov() + b.cov()) < 1e-8
    np.testing.assert_allclose(out.mean(), a.mean() + b.mean(), atol=1e-6 * 200)


@PROPS
@given(a=singular_gaussian(3, rank=2), b=proper_gaussian(3))
def test_vector_sum_with_a_ray_keeps_the_unknown_direction_unknown(a, b):
    out = a.vector_sum(b)
    assert out.rank() == 2
    null = a.nullspace()[:, 0]
    assert abs(abs(out.nullspace()[:, 0] @ null) - 1.0) < 1e-6
    # across the ray, covariances add: compare on the informative plane
    basis = np.linalg.svd(np.eye(3) - np.outer(null, null))[0][:, :2]
    across_a = np.linalg.inv(basis.T @ a.info @ basis)
    across_out = np.linalg.inv(basis.T @ out.info @ basis)
    assert rel_frobenius(across_out, across_a + basis.T @ b.cov() @ basis) < 1e-6


@PROPS
@given(g=proper_gaussian(4))
def test_marginal_takes_the_covariance_sub_block(g):
    out = g.marginal([2, 0])
    assert rel_frobenius(out.cov(), g.cov()[np.ix_([2, 0], [2, 0])]) < 1e-8
    np.testing.assert_allclose(out.mean(), g.mean()[[2, 0]], atol=1e-6 * 200)


@PROPS
@given(y=proper_gaussian(3), r=rotation(4), z=st.floats(-50.0, 50.0))
def test_marginal_of_singular_estimate_matches_the_infinite_variance_limit(y, r, z):
    # x = R [y; z] with z unknown: x_a = C-distributed plus an unbounded term along t
    x = joint([y, InfoGaussian.vacuous(1)]).rotate(r)
    assert x.rank() == 3
    c = r[:2, :3] @ y.cov() @ r[:2, :3].T
    t = r[:2, 3]
    # (t → 0 is a genuine discontinuity: the unknown direction stops reaching x_a)
    assume(np.linalg.norm(t) > 0.05)
    # lim_{λ→∞} (C + λ t tᵀ)⁻¹ = C⁻¹ − C⁻¹ t tᵀ C⁻¹ / (tᵀ C⁻¹ t)
    ci = np.linalg.inv(c)
    expected = ci - np.outer(ci @ t, ci @ t) / (t @ ci @ t)
    out = x.marginal([0, 1])
    np.testing.assert_allclose(out.info, expected, atol=1e-7 * np.abs(ci).max())
    # any value of the unknown z lies in the marginal's valley
    point = r[:2, :3] @ y.mean() + t * z
    assert out.mahalanobis_sq(point) < 1e-6 * (1.0 + point @ point)


@PROPS
@given(g=proper_gaussian(4), value=mean_vector(2))
def test_conditional_matches_the_schur_complement_formula(g, value):
    cov, mu = g.cov(), g.mean()
    a, b = [1, 3], [0, 2]
    gain = cov[np.ix_(b, a)] @ np.linalg.inv(cov[np.ix_(a, a)])
    exp_cov = cov[np.ix_(b, b)] - gain @ cov[np.ix_(a, b)]
    exp_mean = mu[b] + gain @ (value - mu[a])
    out = g.conditional(a, value)
    assert rel_frobenius(out.cov(), exp_cov) < 1e-7
    np.testing.assert_allclose(out.mean(), exp_mean, atol=1e-5 * (1 + np.abs(exp_mean).max()))


def test_conditioning_a_ray_on_its_x_coordinate_pins_the_point():
    g = ray(np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0, 0.0]), 0.1)
    out = g.conditional([0], [3.0])
    np.testing.assert_allclose(out.mean(), [4.0, 2.0], atol=1e-9)


@pytest.mark.parametrize("idx", [[], [0, 0], [5], [-1]])
def test_bad_indices_are_rejected(idx):
    with pytest.raises(ValueError, match="ind"):
        InfoGaussian.vacuous(3).marginal(idx)


@PROPS
@given(a=proper_gaussian(3), b=proper_gaussian(3), crit=st.sampled_from(["det", "trace"]))
def test_covariance_intersection_is_no_tighter_than_either_input_alone_is_loose(a, b, crit):
    ci = a.covariance_intersection(b, crit)
    cov = ci.cov()
    # the chosen ω beats both end points (which return one input unchanged)
    score = (lambda c: np.linalg.det(c)) if crit == "det" else np.trace
    assert score(cov) <= min(score(a.cov()), score(b.cov())) * (1 + 1e-6)
    # and is never tighter than the naive (independent) fusion
    naive = a.fuse(b).cov()
    assert np.linalg.eigvalsh(cov - naive)[0] >= -1e-8 * np.abs(cov).max()


@PROPS
@given(a=proper_gaussian(3), b=proper_gaussian(3), data=st.data())
def test_covariance_intersection_bounds_the_true_error_for_any_correlation(a, b, data):
    # errors e₁, e₂ with covariances Σ₁, Σ₂ and an arbitrary cross-covariance
    # Σ₁₂ = L₁ K L₂ᵀ, ‖K‖₂ ≤ 1, which keeps the joint covariance PSD
    q = data.draw(rotation(3))
    rho = data.draw(st.floats(-1.0, 1.0))
    l1, l2 = np.linalg.cholesky(a.cov()), np.linalg.cholesky(b.cov())
    cross = l1 @ (rho * q) @ l2.T
    joint_cov = np.block([[a.cov(), cross], [cross.T, b.cov()]])
    ci = a.covariance_intersection(b)
    w = _omega(ci, a, b)
    gain = ci.cov() @ np.hstack([w * a.info, (1.0 - w) * b.info])
    true_cov = gain @ joint_cov @ gain.T
    assert np.linalg.eigvalsh(ci.cov() - true_cov)[0] >= -1e-7 * np.abs(true_cov).max()


def _omega(ci: InfoGaussian, a: InfoGaussian, b: InfoGaussian) -> float:
    """Recover ω from A_ci = ω A₁ + (1 − ω) A₂ by least squares."""
    diff = (a.info - b.info).ravel()
    if np.linalg.norm(diff) == 0:
        return 0.5
    return float(diff @ (ci.info - b.info).ravel() / (diff @ diff))


def test_naive_fusion_of_fully_correlated_estimates_is_overconfident_but_ci_is_not():
    a = InfoGaussian.from_mean_cov(np.zeros(2), np.diag([1.0, 4.0]))
    b = InfoGaussian.from_mean_cov(np.zeros(2), np.diag([4.0, 1.0]))
    # identical errors in both estimates (correlation 1 through a common source)
    common = np.diag([1.0, 1.0])
    naive = a.fuse(b).cov()
    ci = a.covariance_intersection(b).cov()
    # the true error of the naive estimate: K [Σ₁ C; Cᵀ Σ₂] Kᵀ with C the cross term
    cross = np.sqrt(np.diag([1.0, 4.0])) @ common @ np.sqrt(np.diag([4.0, 1.0]))
    joint_cov = np.block([[a.cov(), cross], [cross.T, b.cov()]])
    gain = naive @ np.hstack([a.info, b.info])
    true_naive = gain @ joint_cov @ gain.T
    assert np.linalg.eigvalsh(naive - true_naive)[0] < -0.1
    assert np.linalg.eigvalsh(ci - naive)[0] > 0.0


def test_covariance_intersection_of_complementary_rays_is_proper():
    r1 = ray(np.zeros(3), np.array([1.0, 0.0, 0.0]), 1.0)
    r2 = ray(np.zeros(3), np.array([0.0, 1.0, 0.0]), 1.0)
    ci = r1.covariance_intersection(r2, "trace")
    assert ci.is_proper()
    np.testing.assert_allclose(ci.mean(), np.zeros(3), atol=1e-9)


def test_covariance_intersection_rejects_unknown_criteria():
    g = InfoGaussian.from_mean_cov(np.zeros(2), np.eye(2))
    with pytest.raises(ValueError, match="criterion"):
        g.covariance_intersection(g, "volume")  # type: ignore[arg-type]


def test_joint_is_block_diagonal_and_marginals_recover_the_parts():
    a = InfoGaussian.from_mean_cov([1.0], [[2.0]])
    b = InfoGaussian.from_mean_cov([2.0, 3.0], np.diag([1.0, 5.0]))
    j = joint([a, b])
    assert j.dim == 3
    np.testing.assert_allclose(j.marginal([1, 2]).cov(), b.cov(), rtol=1e-12)
    np.testing.assert_allclose(j.marginal([0]).mean(), a.mean(), rtol=1e-12)
