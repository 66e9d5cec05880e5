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

from collections.abc import Callable, Sequence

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
    k = mean.shape[1]
    err = tru - mean
    cov_t = np.ascontiguousarray(np.moveaxis(cov, 0, -1))
    quad, _ = _chol_quad_logdet(lambda i, j: cov_t[i, j], [err[:, i] for i in range(k)])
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
    # Entries laid out (k, k, N) so each S_ij is one contiguous broadcast sum.
    ca_t = np.ascontiguousarray(np.moveaxis(ca, 0, -1))
    cb_t = np.ascontiguousarray(np.moveaxis(cb, 0, -1))

    def entry(i: int, j: int) -> FloatArray:
        return weight * (ca_t[i, j][:, None] + cb_t[i, j][None, :])

    delta = [ma[:, i][:, None] - mb[:, i][None, :] for i in range(k)]
    return _chol_quad_logdet(entry, delta)


def _chol_quad_logdet(
    entry: Callable[[int, int], FloatArray], delta: list[FloatArray]
) -> tuple[FloatArray, FloatArray]:
    """Element-wise batched Cholesky S = L Lᵀ, returning (δᵀS⁻¹δ, ln det S).

    ``entry(i, j)`` gives S_ij over the batch; ``delta[i]`` gives δ_i. Loops run over
    matrix indices only; every operation is over the whole batch.
    """
    k = len(delta)
    chol: list[list[FloatArray]] = [[] for _ in range(k)]
    y: list[FloatArray] = []
    quad: FloatArray | float = 0.0
    logdet: FloatArray | float = 0.0
    for j in range(k):
        # L_jj = √(S_jj − Σ_{p<j} L_jp²)
        pivot = entry(j, j) - sum((chol[j][p] ** 2 for p in range(j)), start=0.0)
        if not np.all(pivot > 0.0):
            raise ValueError("a pair covariance is not positive definite (check covs)")
        l_jj = np.sqrt(pivot)
        # L_ij = (S_ij − Σ_{p<j} L_ip L_jp) / L_jj,  i > j
        for i in range(j + 1, k):
            acc = entry(i, j) - sum((chol[i][p] * chol[j][p] for p in range(j)), start=0.0)
            chol[i].append(acc / l_jj)
        chol[j].append(l_jj)
        # forward substitution L y = δ:  y_j = (δ_j − Σ_{p<j} L_jp y_p) / L_jj
        y_j = (delta[j] - sum((chol[j][p] * y[p] for p in range(j)), start=0.0)) / l_jj
        y.append(y_j)
        # δᵀ S⁻¹ δ = |y|²
        quad = quad + y_j * y_j
        # ln det S = 2 Σ ln L_jj
        logdet = logdet + 2.0 * np.log(l_jj)
    return np.asarray(quad), np.asarray(logdet)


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
