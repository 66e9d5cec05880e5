"""BearingCone: the hyperbolic form, its normalisations, slices and intersections."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation
from uncertainty_strategies import rel_frobenius

from chasecam.uncertainty import (
    BearingCone,
    InfoGaussian,
    NoObservation,
    NoObservationReason,
    density_axis_normalised,
    density_section_normalised,
    is_nees_consistent,
    nees,
)

N = 20_000
APEX = np.array([0.0, 0.0, -40.0])
TARGET = np.array([30.0, 10.0, 0.0])
ANG_COV = np.array([[0.01**2, 0.3 * 0.01 * 0.02], [0.3 * 0.01 * 0.02, 0.02**2]])


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(5)


@pytest.fixture
def cone() -> BearingCone:
    return BearingCone(APEX, TARGET - APEX, ANG_COV)


def _sample_directions(cone: BearingCone, rng: np.random.Generator, n: int) -> np.ndarray:
    """Unnormalised ray directions a + Pθ with θ ~ N(0, Σ_θ): a bearing with angular noise."""
    theta = rng.multivariate_normal(np.zeros(2), cone.ang_cov_rad2, n)
    return cone.axis + theta @ cone.basis.T


def _noisy_cone(truth, apex, sigma_rad, rng) -> BearingCone:
    """The cone a camera at apex reports for truth, with isotropic angular noise."""
    exact = BearingCone(apex, truth - apex, np.eye(2))
    seen = exact.axis + exact.basis @ rng.normal(0.0, sigma_rad, 2)
    return BearingCone(apex, seen, sigma_rad**2 * np.eye(2))


def test_axis_is_normalised_and_basis_is_orthonormal_and_perpendicular(cone):
    assert abs(np.linalg.norm(cone.axis) - 1.0) < 1e-15
    np.testing.assert_allclose(cone.basis.T @ cone.basis, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(cone.basis.T @ cone.axis, 0.0, atol=1e-15)


def test_quadratic_form_has_one_negative_eigenvalue_along_the_axis(cone):
    q = cone.quadratic_form
    eig, vec = np.linalg.eigh(q)
    assert eig[0] == pytest.approx(-1.0) and eig[1] > 0 and eig[2] > 0
    assert abs(abs(vec[:, 0] @ cone.axis) - 1.0) < 1e-12
    np.testing.assert_allclose(eig[1:], np.linalg.eigvalsh(np.linalg.inv(ANG_COV)), rtol=1e-10)


def test_cone_round_trips_through_its_quadratic_form(cone):
    back = BearingCone.from_quadratic_form(APEX, cone.quadratic_form, forward=TARGET - APEX)
    np.testing.assert_allclose(back.axis, cone.axis, atol=1e-12)
    np.testing.assert_allclose(back.quadratic_form, cone.quadratic_form, atol=1e-6)


def test_from_quadratic_form_rejects_a_definite_matrix():
    with pytest.raises(ValueError, match="exactly one negative"):
        BearingCone.from_quadratic_form(APEX, np.eye(3), forward=[1.0, 0.0, 0.0])


def test_axis_normalised_density_is_one_on_the_axis_and_e_to_minus_half_on_the_1_sigma_cone(cone):
    ranges = np.array([1.0, 10.0, 1000.0])
    on_axis = APEX + ranges[:, None] * cone.axis
    np.testing.assert_allclose(density_axis_normalised(cone, on_axis), 1.0, rtol=1e-12)
    # one σ along the first principal angular direction, at several ranges
    eig, vec = np.linalg.eigh(cone.ang_cov_rad2)
    offset = cone.basis @ vec[:, 0] * np.sqrt(eig[0])
    surface = APEX + ranges[:, None] * (cone.axis + offset)
    np.testing.assert_allclose(density_axis_normalised(cone, surface), np.exp(-0.5), rtol=1e-9)
    # the indefinite form vanishes exactly there
    d = surface - APEX
    q = np.einsum("ni,ij,nj->n", d, cone.quadratic_form, d)
    np.testing.assert_allclose(q / ranges**2, 0.0, atol=1e-9)


def test_section_normalised_density_integrates_to_one_over_every_cross_section(cone):
    for r in (5.0, 50.0, 500.0):
        half = 8.0 * r * 0.02
        u = np.linspace(-half, half, 401)
        du = u[1] - u[0]
        uu, vv = np.meshgrid(u, u, indexing="ij")
        pts = (
            APEX
            + r * cone.axis
            + uu[..., None] * cone.basis[:, 0]
            + vv[..., None] * cone.basis[:, 1]
        )
        total = float(np.sum(density_section_normalised(cone, pts)) * du * du)
        assert total == pytest.approx(1.0, abs=1e-6)


def test_density_is_zero_behind_the_camera_unless_two_sided(cone):
    behind = APEX - 10.0 * cone.axis
    assert cone.density(behind) == 0.0
    assert cone.density(behind, two_sided=True) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="normalisation"):
        cone.density(behind, normalisation="volume")  # type: ignore[arg-type]


def test_slice_at_range_matches_the_spread_of_noisy_rays_at_that_range(cone, rng):
    r = 60.0
    pts = APEX + r * _sample_directions(cone, rng, N)
    sl = cone.at_range(r)
    assert sl.rank() == 2
    expected = np.linalg.pinv(sl.info)
    assert rel_frobenius(np.cov(pts, rowvar=False), expected) < 0.1
    np.testing.assert_allclose(sl.mean_lstsq() @ cone.basis, (APEX + r * cone.axis) @ cone.basis)
    assert cone.section(r).cov() == pytest.approx(r**2 * ANG_COV)


def test_plane_intersection_matches_monte_carlo_of_exact_ray_plane_hits(cone, rng):
    plane_sigma = 0.3
    obs = cone.intersect_plane([0.0, 0.0, 1.0], 0.0, plane_sigma)
    assert isinstance(obs, InfoGaussian) and obs.is_proper()
    v = _sample_directions(cone, rng, N)
    offsets = rng.normal(0.0, plane_sigma, N)
    # exact hits: s = (d − n·c)/(n·v), with n = (0, 0, 1)
    s = (offsets - APEX[2]) / v[:, 2]
    hits = APEX + s[:, None] * v
    spread = np.sqrt(np.trace(obs.cov()))
    assert np.linalg.norm(hits.mean(axis=0) - obs.mean()) < 0.1 * spread
    assert rel_frobenius(np.cov(hits, rowvar=False), obs.cov()) < 0.1
    np.testing.assert_allclose(obs.mean(), TARGET, atol=1e-9)


def test_plane_intersection_of_noisy_bearings_has_nees_near_three(rng):
    apex = np.array([0.0, 0.0, -30.0])
    sigma_rad, plane_sigma = 0.01, 0.2
    means, covs, truths = [], [], []
    for _ in range(2000):
        truth = np.array([*rng.uniform(10.0, 50.0, 2), 0.0])
        truth[2] = rng.normal(0.0, plane_sigma)  # the real ground is off the model by σ
        obs = _noisy_cone(truth, apex, sigma_rad, rng).intersect_plane(
            [0.0, 0.0, 1.0], 0.0, plane_sigma
        )
        assert isinstance(obs, InfoGaussian)
        means.append(obs.mean())
        covs.append(obs.cov())
        truths.append(truth)
    values = nees(np.array(means), np.array(covs), np.array(truths))
    assert 2.8 < float(np.mean(values)) < 3.2
    assert is_nees_consistent(values, 3, prob=0.999)


def test_grazing_ray_gives_a_typed_no_observation(cone):
    flat = BearingCone(APEX, [1.0, 0.0, 0.01], ANG_COV)
    obs = flat.intersect_plane([0.0, 0.0, 1.0], 0.0, 0.1)
    assert isinstance(obs, NoObservation) and obs.reason is NoObservationReason.GRAZING
    # a wide cone grazes at an angle where a narrow one would not
    wide = BearingCone(APEX, [1.0, 0.0, 0.2], np.eye(2) * 0.1**2)
    assert wide.intersect_plane([0.0, 0.0, 1.0], 0.0, 0.1).reason is NoObservationReason.GRAZING
    narrow = BearingCone(APEX, [1.0, 0.0, 0.2], np.eye(2) * 0.001**2)
    assert isinstance(narrow.intersect_plane([0.0, 0.0, 1.0], 0.0, 0.1), InfoGaussian)


def test_plane_behind_the_camera_gives_a_typed_no_observation(cone):
    obs = cone.intersect_plane([0.0, 0.0, 1.0], -100.0, 0.1)
    assert isinstance(obs, NoObservation) and obs.reason is NoObservationReason.BEHIND_CAMERA
    up = BearingCone(APEX, [1.0, 0.0, -1.0], ANG_COV)
    assert up.intersect_plane([0.0, 0.0, 1.0], 0.0, 0.1).reason is NoObservationReason.BEHIND_CAMERA


@pytest.mark.parametrize("sigma", [0.0, -1.0, np.nan])
def test_plane_sigma_must_be_positive(cone, sigma):
    with pytest.raises(ValueError, match="plane_sigma_m must be a positive"):
        cone.intersect_plane([0.0, 0.0, 1.0], 0.0, sigma)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"axis": [0.0, 0.0, 0.0]}, "non-zero direction"),
        ({"axis": [1.0, np.nan, 0.0]}, "axis contains NaN"),
        ({"apex_m": [0.0, 0.0]}, "apex_m must have length 3"),
        ({"ang_cov_rad2": np.diag([1e-4, 0.0])}, "positive definite"),
        ({"ang_cov_rad2": np.eye(3)}, "shape"),
        ({"perp_basis": np.eye(3)[:, :2] * 2}, "orthonormal"),
        ({"perp_basis": np.eye(3)[:, 1:]}, "perpendicular"),
    ],
)
def test_bad_cone_input_raises_a_value_error_naming_the_problem(kwargs, message):
    args = {"apex_m": APEX, "axis": [0.0, 1.0, 0.0], "ang_cov_rad2": ANG_COV} | kwargs
    if "perp_basis" in kwargs:
        args["axis"] = [1.0, 0.0, 0.0] if message == "orthonormal" else [0.0, 1.0, 0.0]
    with pytest.raises(ValueError, match=message):
        BearingCone(**args)


def test_height_map_that_is_a_tilted_plane_equals_the_plane_intersection(cone):
    # h = 0.2 N + 0.1 E + 3 (up) ⇔ plane 0.2 N + 0.1 E + D = −3; a vertical σ of 0.5 m
    # is 0.5 m × cos(slope) along the plane's unit normal
    obs = cone.intersect_height_map(lambda n, e: 0.2 * n + 0.1 * e + 3.0, 0.5)
    ref = cone.intersect_plane([0.2, 0.1, 1.0], -3.0, 0.5 / np.linalg.norm([0.2, 0.1, 1.0]))
    assert isinstance(obs, InfoGaussian) and isinstance(ref, InfoGaussian)
    np.testing.assert_allclose(obs.mean(), ref.mean(), atol=1e-6)
    assert rel_frobenius(obs.cov(), ref.cov()) < 1e-4


def test_height_map_intersection_matches_monte_carlo_on_curved_terrain(cone, rng):
    def height(n, e):
        return 4.0 * np.sin(n / 25.0) + 0.05 * e

    sigma_h = 0.3
    obs = cone.intersect_height_map(height, sigma_h, height_above_ground_m=1.0)
    assert isinstance(obs, InfoGaussian)
    v = _sample_directions(cone, rng, N)
    dh = rng.normal(0.0, sigma_h, N)
    s0 = float((obs.mean() - APEX) @ cone.axis)
    lo, hi = np.full(N, 0.5 * s0), np.full(N, 1.5 * s0)
    for _ in range(60):  # vectorised bisection on f(s) = x_D + h + 1 + δh
        mid = 0.5 * (lo + hi)
        x = APEX + mid[:, None] * v
        f = x[:, 2] + height(x[:, 0], x[:, 1]) + 1.0 + dh
        lo, hi = np.where(f < 0, mid, lo), np.where(f < 0, hi, mid)
    hits = APEX + (0.5 * (lo + hi))[:, None] * v
    assert np.linalg.norm(hits.mean(axis=0) - obs.mean()) < 0.1 * np.sqrt(np.trace(obs.cov()))
    assert rel_frobenius(np.cov(hits, rowvar=False), obs.cov()) < 0.1


def test_height_map_with_an_analytic_gradient_agrees_with_finite_differences(cone):
    def height(n, e):
        return 4.0 * np.sin(n / 25.0)

    def grad(n, e):
        return 4.0 / 25.0 * np.cos(n / 25.0), 0.0

    a = cone.intersect_height_map(height, 0.3)
    b = cone.intersect_height_map(height, 0.3, gradient_fn=grad)
    np.testing.assert_allclose(a.mean(), b.mean(), atol=1e-4)


def test_height_map_above_an_upward_ray_gives_no_intersection():
    up = BearingCone(APEX, [1.0, 0.0, -0.5], ANG_COV)
    obs = up.intersect_height_map(lambda n, e: 0.0, 0.3)
    assert isinstance(obs, NoObservation)
    assert obs.reason is NoObservationReason.NO_INTERSECTION


def test_height_map_iteration_that_cannot_settle_reports_no_convergence(cone):
    # a surface of frequent steep ridges makes the tangent-plane iteration wander
    obs = cone.intersect_height_map(lambda n, e: 30.0 * np.sin(n), 0.3, max_iter=5)
    assert isinstance(obs, NoObservation)
    assert obs.reason is NoObservationReason.NO_CONVERGENCE


def test_fusing_with_a_flat_ground_ellipsoid_matches_the_plane_intersection(cone):
    ground = InfoGaussian.from_mean_cov([20.0, 20.0, 0.0], np.diag([1e8, 1e8, 0.3**2]))
    fused = cone.fuse_with(ground)
    ref = cone.intersect_plane([0.0, 0.0, 1.0], 0.0, 0.3)
    assert isinstance(fused, InfoGaussian) and isinstance(ref, InfoGaussian)
    np.testing.assert_allclose(fused.mean(), ref.mean(), atol=2e-3)
    assert rel_frobenius(fused.cov(), ref.cov()) < 0.01


def test_fusing_noisy_bearings_with_a_prior_is_consistent(rng):
    apex = np.array([0.0, 0.0, -20.0])
    prior_cov = np.diag([9.0, 9.0, 4.0])
    prior_mean = np.array([40.0, 15.0, 0.0])
    means, covs, truths = [], [], []
    for _ in range(2000):
        truth = rng.multivariate_normal(prior_mean, prior_cov)
        cone = _noisy_cone(truth, apex, 0.01, rng)
        fused = cone.fuse_with(InfoGaussian.from_mean_cov(prior_mean, prior_cov))
        assert isinstance(fused, InfoGaussian)
        means.append(fused.mean())
        covs.append(fused.cov())
        truths.append(truth)
    values = nees(np.array(means), np.array(covs), np.array(truths))
    assert 2.8 < float(np.mean(values)) < 3.2


def test_fusing_with_an_estimate_behind_the_camera_gives_no_observation(cone):
    behind = InfoGaussian.from_mean_cov(APEX - 20.0 * cone.axis, np.eye(3))
    obs = cone.fuse_with(behind)
    assert isinstance(obs, NoObservation) and obs.reason is NoObservationReason.BEHIND_CAMERA


def test_rotation_noise_widens_the_cone_as_monte_carlo_predicts(cone, rng):
    rot_cov = np.diag([0.01, 0.02, 0.015]) ** 2
    wider = cone.with_rotation_noise(rot_cov)
    dphi = rng.multivariate_normal(np.zeros(3), rot_cov, N)
    axes = Rotation.from_rotvec(dphi).apply(np.array(cone.axis))  # scipy needs writable
    # tangent-plane angles of the perturbed axes
    theta = (axes @ cone.basis) / (axes @ cone.axis)[:, None]
    assert rel_frobenius(np.cov(theta, rowvar=False), wider.ang_cov_rad2 - cone.ang_cov_rad2) < 0.1
    # rotation about the axis itself does not move the bearing
    roll_only = 1e-2 * np.outer(cone.axis, cone.axis)
    np.testing.assert_allclose(
        cone.with_rotation_noise(roll_only).ang_cov_rad2, ANG_COV, atol=1e-15
    )


@settings(deadline=None, max_examples=60)
@given(
    apex=arrays(np.float64, 3, elements=st.floats(-50.0, 50.0)),
    axis=arrays(np.float64, 3, elements=st.floats(-1.0, 1.0)),
    normal=arrays(np.float64, 3, elements=st.floats(-1.0, 1.0)),
    offset=st.floats(-100.0, 100.0),
    sig=st.floats(1e-4, 1e-2),
)
def test_plane_intersection_covariance_is_the_exact_intersection_jacobian_propagated(
    apex, axis, normal, offset, sig
):
    assume(np.linalg.norm(axis) > 0.1 and np.linalg.norm(normal) > 0.1)
    cone = BearingCone(apex, axis, np.diag([sig**2, (2 * sig) ** 2]))
    obs = cone.intersect_plane(normal, offset, 0.05)
    n = normal / np.linalg.norm(normal)
    d = offset / np.linalg.norm(normal)
    s0 = (d - n @ apex) / (n @ cone.axis)
    if isinstance(obs, NoObservation):
        grazing = abs(n @ cone.axis) <= np.sin(max(np.deg2rad(2.0), 3 * 2 * sig)) + 1e-12
        assert grazing or s0 <= 1e-9
        return
    assert s0 > 0

    def hit(theta, plane_d):
        v = cone.axis + cone.basis @ theta
        return apex + (plane_d - n @ apex) / (n @ v) * v

    h = 1e-7
    jac = np.column_stack([(hit(h * e, d) - hit(-h * e, d)) / (2 * h) for e in np.eye(2)])
    jac_d = (hit(np.zeros(2), d + h) - hit(np.zeros(2), d - h)) / (2 * h)
    expected = jac @ cone.ang_cov_rad2 @ jac.T + 0.05**2 * np.outer(jac_d, jac_d)
    np.testing.assert_allclose(obs.mean(), hit(np.zeros(2), d), atol=1e-6 * (1 + abs(s0)))
    assert rel_frobenius(obs.cov(), expected) < 1e-4


def test_quadratic_form_of_any_positive_scale_gives_back_the_same_cone(cone):
    back = BearingCone.from_quadratic_form(APEX, 7.5 * cone.quadratic_form, forward=cone.axis)
    np.testing.assert_allclose(back.quadratic_form, cone.quadratic_form, rtol=1e-9, atol=1e-6)
