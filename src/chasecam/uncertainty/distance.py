"""Batched distances between Gaussians, NEES and chi-square helpers (thesis §4.2.5.8).

Every distance function takes N Gaussians and M Gaussians as stacked arrays and
returns the N × M matrix in one pass of array arithmetic: there is no Python loop over
pairs. The covariance of each pair is factorised by an element-wise Cholesky
decomposition that loops only over the k(k+1)/2 matrix entries, each step operating
on all N·M pairs at once. For the k = 3 case of tracking this is much faster than
calling LAPACK on N·M tiny matrices.

Definitions, for pair (i, j) with δ = μᵢ − μⱼ:

- squared Mahalanobis distance of the difference, for independent estimates:
  d²ᵢⱼ = δᵀ (Σᵢ + Σⱼ)⁻¹ δ   (the innovation distance used for gating)
- Bhattacharyya distance, with S = (Σᵢ + Σⱼ)/2:
  Dᵢⱼ = ⅛ δᵀ S⁻¹ δ + ½ ln( det S / √(det Σᵢ det Σⱼ) )
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import chi2

from chasecam.uncertainty._linalg import RTOL_SYMMETRY, FloatArray
from chasecam.uncertainty.gaussian import InfoGaussian


def mahalanobis_sq_matrix(
    means_a: ArrayLike, covs_a: ArrayLike, means_b: ArrayLike, covs_b: ArrayLike
) -> FloatArray:
    """Squared Mahalanobis distances δᵀ(Σᵢ + Σⱼ)⁻¹δ between every pair, shape (N, M).

    Parameters
    ----------
    means_a : (N, k) means;  covs_a : (N, k, k) positive-definite covariances.
    means_b : (M, k) means;  covs_b : (M, k, k) positive-definite covariances.
    """
    ma, ca, mb, cb = _check_sets(means_a, covs_a, means_b, covs_b)
    quad, _ = _pair_quad_logdet(ma, ca, mb, cb, weight=1.0)
    return quad


def bhattacharyya_matrix(
    means_a: ArrayLike, covs_a: ArrayLike, means_b: ArrayLike, covs_b: ArrayLike
) -> FloatArray:
    """Bhattacharyya distances between every pair, shape (N, M); arguments as above."""
    ma, ca, mb, cb = _check_sets(means_a, covs_a, means_b, covs_b)
    # S = (Σᵢ + Σⱼ)/2;  quad = δᵀ S⁻¹ δ;  logdet_s = ln det S
    quad, logdet_s = _pair_quad_logdet(ma, ca, mb, cb, weight=0.5)
    logdet_a = _logdet_stack(ca, "covs_a")
    logdet_b = _logdet_stack(cb, "covs_b")
    # D = ⅛ δᵀS⁻¹δ + ½ (ln det S − ½ ln det Σᵢ − ½ ln det Σⱼ)
    return 0.125 * quad + 0.5 * (logdet_s - 0.5 * logdet_a[:, None] - 0.5 * logdet_b[None, :])


def bhattacharyya(a: InfoGaussian, b: InfoGaussian) -> float:
    """Bhattacharyya distance between two proper estimates (convenience wrapper)."""
    ma, ca = stack_moments([a])
    mb, cb = stack_moments([b])
    return float(bhattacharyya_matrix(ma, ca, mb, cb)[0, 0])


def mahalanobis_sq_matrix_info(
    points_a: ArrayLike, infos_a: ArrayLike, points_b: ArrayLike, infos_b: ArrayLike
) -> FloatArray:
    """Squared Mahalanobis distances between estimates in information form, shape (N, M).

    Singular information is allowed (e.g. a bearing ray against a track) as long as
    each pair's Aᵢ + Aⱼ is invertible. For independent estimates the difference has
    information (Σᵢ + Σⱼ)⁻¹ = Aᵢ (Aᵢ + Aⱼ)⁻¹ Aⱼ = Aᵢ − Aᵢ (Aᵢ + Aⱼ)⁻¹ Aᵢ, so::

        d²ᵢⱼ = δᵀ Aᵢ δ − wᵀ (Aᵢ + Aⱼ)⁻¹ w,    w = Aᵢ δ,  δ = pᵢ − pⱼ

    which does not depend on where along their unknown directions the points lie.

    Parameters
    ----------
    points_a : (N, k) any point of each estimate's valley (``mean_lstsq()``).
    infos_a : (N, k, k) PSD information matrices.
    points_b, infos_b : (M, k), (M, k, k) likewise.
    """
    pa, ia, pb, ib = _check_sets(points_a, infos_a, points_b, infos_b)
    ia_t = np.moveaxis(ia, 0, -1)
    ib_t = np.moveaxis(ib, 0, -1)
    delta = pa.T[:, :, None] - pb.T[:, None, :]
    # w = Aᵢ δ
    w = np.einsum("rcn,cnm->rnm", ia_t, delta)
    # δᵀ Aᵢ δ
    quad_a = np.einsum("rnm,rnm->nm", delta, w)
    pair = ia_t[:, :, :, None] + ib_t[:, :, None, :]
    # wᵀ (Aᵢ + Aⱼ)⁻¹ w
    quad_s, _ = _chol_quad_logdet(pair, w, what="a pair's summed information Aᵢ + Aⱼ")
    return np.maximum(quad_a - quad_s, 0.0)


def mahalanobis_sq_info(a: InfoGaussian, b: InfoGaussian) -> float:
    """δᵀ(Σ_a + Σ_b)⁻¹δ for two estimates, either of which may be singular."""
    return float(
        mahalanobis_sq_matrix_info(
            a.mean_lstsq()[None], a.info[None], b.mean_lstsq()[None], b.info[None]
        )[0, 0]
    )


def stack_moments(gaussians: Sequence[InfoGaussian]) -> tuple[FloatArray, FloatArray]:
    """Means (N, k) and covariances (N, k, k) of proper estimates, for the batched functions."""
    if not gaussians:
        raise ValueError("need at least one Gaussian")
    return np.stack([g.mean() for g in gaussians]), np.stack([g.cov() for g in gaussians])


def nees(estimate_mean: ArrayLike, estimate_cov: ArrayLike, truth: ArrayLike) -> FloatArray:
    """Normalised estimation error squared (x − μ)ᵀ Σ⁻¹ (x − μ) per estimate.

    Parameters
    ----------
    estimate_mean : (N, k);  estimate_cov : (N, k, k);  truth : (N, k).

    Returns
    -------
    (N,) array. For a consistent estimator its average is k.
    """
    mean = np.asarray(estimate_mean, dtype=np.float64)
    tru = np.asarray(truth, dtype=np.float64)
    if mean.ndim != 2 or tru.shape != mean.shape:
        raise ValueError(
            f"estimate_mean and truth must both have shape (N, k); got {mean.shape}, {tru.shape}"
        )
    cov = _check_cov_stack(estimate_cov, "estimate_cov", mean.shape[0], mean.shape[1])
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(tru))):
        raise ValueError("estimate_mean or truth contains NaN or inf")
    # (k, k, N) and (k, N) copies, factorised in place
    quad, _ = _chol_quad_logdet(np.moveaxis(cov, 0, -1).copy(), (tru - mean).T.copy())
    return quad


def chi2_gate(dim: int, prob: float = 0.99) -> float:
    """Squared-Mahalanobis threshold containing ``prob`` of a dim-D Gaussian."""
    _check_prob(prob)
    return float(chi2.ppf(prob, dim))


def nees_interval(dim: int, n_runs: int, prob: float = 0.95) -> tuple[float, float]:
    """Two-sided ``prob`` interval for the *average* NEES of n_runs independent estimates.

    n·NEES̄ ~ χ²(n·dim) for a consistent estimator.
    """
    _check_prob(prob)
    dof = dim * n_runs
    lo = chi2.ppf(0.5 * (1.0 - prob), dof) / n_runs
    hi = chi2.ppf(0.5 * (1.0 + prob), dof) / n_runs
    return float(lo), float(hi)


def is_nees_consistent(nees_values: ArrayLike, dim: int, prob: float = 0.95) -> bool:
    """True when the average of independent NEES values lies in :func:`nees_interval`."""
    vals = np.asarray(nees_values, dtype=np.float64).ravel()
    lo, hi = nees_interval(dim, vals.size, prob)
    return bool(lo <= float(np.mean(vals)) <= hi)


# ------------------------------------------------------------------------ internals
def _pair_quad_logdet(
    ma: FloatArray, ca: FloatArray, mb: FloatArray, cb: FloatArray, weight: float
) -> tuple[FloatArray, FloatArray]:
    """δᵀS⁻¹δ and ln det S for S = weight·(Σᵢ + Σⱼ), all pairs, each (N, M)."""
    k = ma.shape[1]
    # S laid out (k, k, N, M) and δ as (k, N, M): one broadcast each, then factorised in place
    ca_t = np.moveaxis(ca, 0, -1)
    cb_t = np.moveaxis(cb, 0, -1)
    pair = ca_t[:, :, :, None] + cb_t[:, :, None, :]
    delta = ma.T[:, :, None] - mb.T[:, None, :]
    # factorise Σᵢ + Σⱼ; then δᵀ(wS)⁻¹δ = δᵀS⁻¹δ / w and ln det(wS) = ln det S + k ln w
    quad, logdet = _chol_quad_logdet(pair, delta)
    return quad / weight, logdet + k * np.log(weight)


def _chol_quad_logdet(
    pair: FloatArray, delta: FloatArray, what: str = "a pair covariance"
) -> tuple[FloatArray, FloatArray]:
    """Batched element-wise Cholesky S = L Lᵀ, returning (δᵀS⁻¹δ, ln det S).

    ``pair`` (k, k, *batch) holds S and is overwritten with L in its lower triangle;
    ``delta`` (k, *batch) is overwritten with y = L⁻¹δ. Loops run over the k(k+1)/2
    matrix entries only; every operation covers the whole batch, in place, so the
    cost is a few dozen array passes and no per-pair Python work.
    """
    k = delta.shape[0]
    tmp = np.empty(delta.shape[1:])
    inv_l = np.empty(delta.shape[1:])
    quad = np.zeros(delta.shape[1:])
    det = np.ones(delta.shape[1:])
    for j in range(k):
        # L_jj² = S_jj − Σ_{p<j} L_jp²
        l_jj = pair[j, j]
        np.multiply(l_jj, 1e-12, out=inv_l)
        for p in range(j):
            np.multiply(pair[j, p], pair[j, p], out=tmp)
            l_jj -= tmp
        # a pivot lost to round-off (below 1e-12 of S_jj) means S is singular, not small
        if not np.all(l_jj > inv_l):
            raise ValueError(f"{what} is singular or not positive definite")
        # det S = Π L_jj²
        det *= l_jj
        np.sqrt(l_jj, out=l_jj)
        np.divide(1.0, l_jj, out=inv_l)
        # L_ij = (S_ij − Σ_{p<j} L_ip L_jp) / L_jj,  i > j
        for i in range(j + 1, k):
            for p in range(j):
                np.multiply(pair[i, p], pair[j, p], out=tmp)
                pair[i, j] -= tmp
            pair[i, j] *= inv_l
        # forward substitution L y = δ:  y_j = (δ_j − Σ_{p<j} L_jp y_p) / L_jj
        for p in range(j):
            np.multiply(pair[j, p], delta[p], out=tmp)
            delta[j] -= tmp
        delta[j] *= inv_l
        # δᵀ S⁻¹ δ = |y|²
        np.multiply(delta[j], delta[j], out=tmp)
        quad += tmp
    # ln det S = Σ ln L_jj²: one log of the product unless that under/overflows
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        logdet = np.log(det)
    if not np.all(np.isfinite(logdet)):
        logdet = 2.0 * np.sum(np.log(np.stack([pair[j, j] for j in range(k)])), axis=0)
    return quad, logdet


def _logdet_stack(covs: FloatArray, name: str) -> FloatArray:
    sign, logdet = np.linalg.slogdet(covs)
    if np.any(sign <= 0):
        bad = int(np.flatnonzero(sign <= 0)[0])
        raise ValueError(f"{name}[{bad}] is not positive definite")
    return logdet


def _check_sets(
    means_a: ArrayLike, covs_a: ArrayLike, means_b: ArrayLike, covs_b: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    ma = _check_means(means_a, "means_a")
    mb = _check_means(means_b, "means_b")
    if ma.shape[1] != mb.shape[1]:
        raise ValueError(f"dimension mismatch: means_a is {ma.shape}, means_b is {mb.shape}")
    k = ma.shape[1]
    ca = _check_cov_stack(covs_a, "covs_a", ma.shape[0], k)
    cb = _check_cov_stack(covs_b, "covs_b", mb.shape[0], k)
    return ma, ca, mb, cb


def _check_means(means: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(means, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have shape (N, k); got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def _check_cov_stack(covs: ArrayLike, name: str, n: int, k: int) -> FloatArray:
    arr = np.asarray(covs, dtype=np.float64)
    if arr.shape != (n, k, k):
        raise ValueError(f"{name} must have shape ({n}, {k}, {k}); got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    asym = np.max(np.abs(arr - np.swapaxes(arr, 1, 2)), axis=(1, 2))
    scale = np.maximum(np.max(np.abs(arr), axis=(1, 2)), 1e-300)
    bad = np.flatnonzero(asym > RTOL_SYMMETRY * scale)
    if bad.size:
        raise ValueError(f"{name}[{int(bad[0])}] is not symmetric")
    return 0.5 * (arr + np.swapaxes(arr, 1, 2))


def _check_prob(prob: float) -> None:
    if not 0.0 < prob < 1.0:
        raise ValueError(f"prob must be in (0, 1); got {prob}")
