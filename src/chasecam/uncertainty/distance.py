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

For k = 3 (positions) the dense functions use the closed-form 3 × 3 kernels of
:mod:`chasecam.uncertainty.sym3`, and :func:`pair_distances_3d` gives both distances on
a *list* of pairs (a tracker's gated candidates) from one set of cofactors, without
re-validating inputs its caller has checked: the one implementation of these formulas
that the tracker's association uses too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import gammaincinv

from chasecam.uncertainty._linalg import RTOL_SYMMETRY, FloatArray
from chasecam.uncertainty.gaussian import InfoGaussian
from chasecam.uncertainty.sym3 import cofactors6, pd_pivots_ok, quad_from_cofactors

LN2 = float(np.log(2.0))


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
    if ma.shape[1] == 3:
        return _dense_3d(ma, ca, mb, cb)[0]
    quad, _ = _chol_quad_logdet(_pair_sum(ca, cb), _pair_diff(ma, mb), need_logdet=False)
    return quad


def bhattacharyya_matrix(
    means_a: ArrayLike, covs_a: ArrayLike, means_b: ArrayLike, covs_b: ArrayLike
) -> FloatArray:
    """Bhattacharyya distances between every pair, shape (N, M); arguments as above."""
    ma, ca, mb, cb = _check_sets(means_a, covs_a, means_b, covs_b)
    k = ma.shape[1]
    logdet_a = _logdet_stack(ca, "covs_a")
    logdet_b = _logdet_stack(cb, "covs_b")
    if k == 3:
        return _dense_3d(ma, ca, mb, cb)[1]
    # factorise T = Σᵢ + Σⱼ = 2S:  δᵀS⁻¹δ = 2 δᵀT⁻¹δ,  ln det S = ln det T − k ln 2
    quad_t, logdet_t = _chol_quad_logdet(_pair_sum(ca, cb), _pair_diff(ma, mb))
    assert logdet_t is not None  # requested above
    # D = ⅛ δᵀS⁻¹δ + ½ (ln det S − ½ ln det Σᵢ − ½ ln det Σⱼ)
    #   = ¼ δᵀT⁻¹δ + ½ ln det T − ¼ ln det Σᵢ − ¼ ln det Σⱼ − (k/2) ln 2
    quad_t *= 0.25
    logdet_t *= 0.5
    quad_t += logdet_t
    quad_t -= (0.25 * logdet_a + 0.5 * k * np.log(2.0))[:, None]
    quad_t -= (0.25 * logdet_b)[None, :]
    return quad_t


def pair_distances_3d(
    means_a: FloatArray,
    covs_a: FloatArray,
    means_b: FloatArray,
    covs_b: FloatArray,
    ia: NDArray[np.intp],
    jb: NDArray[np.intp],
    bhattacharyya: bool = True,
) -> tuple[FloatArray, FloatArray | None]:
    """(d², Bhattacharyya D or None) for the pairs (ia[k], jb[k]) of 3-D Gaussians.

    ``means_a`` (N, 3), ``covs_a`` (N, 3, 3), ``means_b`` (M, 3), ``covs_b`` (M, 3, 3),
    already checked by the caller (finite, symmetric, positive definite): nothing is
    validated here. All determinants (pair sums, and for D each set's own) come from one
    call of the cofactor kernel. A pair whose summed covariance is not positive definite
    gets d² = D = inf.
    """
    k = len(ia)
    T = covs_a[ia] + covs_b[jb]
    y = means_b[jb] - means_a[ia]
    if bhattacharyya:
        cof, det = cofactors6(np.concatenate([T, covs_a, covs_b]))
        cof, det_t = cof[:k], det[:k]
    else:
        cof, det_t = cofactors6(T)
    # d² = δᵀ T⁻¹ δ from the cofactors (no LAPACK call)
    d2 = quad_from_cofactors(cof, det_t, y)
    bad = det_t <= 0.0
    if bad.any():
        d2[bad] = np.inf
        det_t = np.where(bad, 1.0, det_t)
    if not bhattacharyya:
        return d2, None
    # D = ¼ δᵀT⁻¹δ + ½ ln det T − ¼ ln det Σᵢ − ¼ ln det Σⱼ − (3/2) ln 2
    n = len(covs_a)
    det_ab = np.maximum(det[k:], 1e-300)
    root = np.sqrt(det_ab[ia] * det_ab[n + jb])
    return d2, 0.25 * d2 + 0.5 * np.log(det_t / root) - 1.5 * LN2


def _dense_3d(
    ma: FloatArray, ca: FloatArray, mb: FloatArray, cb: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(d², D) matrices (N, M) of checked 3-D sets; raises if a pair sum is singular."""
    n, m = len(ma), len(mb)
    ia, jb = np.divmod(np.arange(n * m), max(m, 1))
    if n * m:
        T = ca[ia] + cb[jb]
        cof, det_t = cofactors6(T)
        if not pd_pivots_ok(T, cof, det_t).all():
            raise ValueError("a pair covariance is singular or not positive definite")
    d2, bhat = pair_distances_3d(ma, ca, mb, cb, ia, jb)
    assert bhat is not None
    return d2.reshape(n, m), bhat.reshape(n, m)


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
    delta = _pair_diff(pa, pb)
    # w = Aᵢ δ
    w = np.ascontiguousarray(np.einsum("nrc,cnm->rnm", ia, delta))
    # δᵀ Aᵢ δ
    quad_a = np.einsum("rnm,rnm->nm", delta, w)
    # wᵀ (Aᵢ + Aⱼ)⁻¹ w
    quad_s, _ = _chol_quad_logdet(
        _pair_sum(ia, ib), w, need_logdet=False, what="a pair's summed information Aᵢ + Aⱼ"
    )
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
    means, covs = zip(*(g.moments() for g in gaussians), strict=True)
    return np.stack(means), np.stack(covs)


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
    rows, cols = np.tril_indices(mean.shape[1])
    quad, _ = _chol_quad_logdet(cov[:, rows, cols].T.copy(), (tru - mean).T.copy(), False)
    return quad


def chi2_quantile(prob: float, dof: float) -> float:
    """The χ² distribution's ``prob`` quantile with ``dof`` degrees of freedom:
    ``2 · P⁻¹(dof/2, prob)`` with P the regularised lower incomplete gamma function —
    what ``scipy.stats.chi2.ppf`` computes, bit for bit, without importing scipy.stats
    (a second of a companion's start-up)."""
    return float(2.0 * gammaincinv(0.5 * dof, prob))


def chi2_gate(dim: int, prob: float = 0.99) -> float:
    """Squared-Mahalanobis threshold containing ``prob`` of a dim-D Gaussian."""
    _check_prob(prob)
    return chi2_quantile(prob, dim)


def nees_interval(dim: int, n_runs: int, prob: float = 0.95) -> tuple[float, float]:
    """Two-sided ``prob`` interval for the *average* NEES of n_runs independent estimates.

    n·NEES̄ ~ χ²(n·dim) for a consistent estimator.
    """
    _check_prob(prob)
    dof = dim * n_runs
    lo = chi2_quantile(0.5 * (1.0 - prob), dof) / n_runs
    hi = chi2_quantile(0.5 * (1.0 + prob), dof) / n_runs
    return float(lo), float(hi)


def is_nees_consistent(nees_values: ArrayLike, dim: int, prob: float = 0.95) -> bool:
    """True when the average of independent NEES values lies in :func:`nees_interval`."""
    vals = np.asarray(nees_values, dtype=np.float64).ravel()
    lo, hi = nees_interval(dim, vals.size, prob)
    return bool(lo <= float(np.mean(vals)) <= hi)


# ------------------------------------------------------------------------ internals
def _pair_sum(ca: FloatArray, cb: FloatArray) -> FloatArray:
    """Lower triangles of Σᵢ + Σⱼ for all pairs, packed row-major: (k(k+1)/2, N, M)."""
    rows, cols = np.tril_indices(ca.shape[1])
    # contiguous (entries, N) inputs so that the result is C-ordered (entry, N, M)
    low_a = np.ascontiguousarray(ca[:, rows, cols].T)
    low_b = np.ascontiguousarray(cb[:, rows, cols].T)
    return low_a[:, :, None] + low_b[:, None, :]


def _pair_diff(ma: FloatArray, mb: FloatArray) -> FloatArray:
    """δ = μᵢ − μⱼ for all pairs, (k, N, M)."""
    return np.ascontiguousarray(ma.T)[:, :, None] - np.ascontiguousarray(mb.T)[:, None, :]


def _chol_quad_logdet(
    packed: FloatArray,
    delta: FloatArray,
    need_logdet: bool = True,
    what: str = "a pair covariance",
) -> tuple[FloatArray, FloatArray | None]:
    """Batched element-wise Cholesky S = L Lᵀ, returning (δᵀS⁻¹δ, ln det S or None).

    ``packed`` (k(k+1)/2, *batch) holds the lower triangle of S row by row, entry (i, j)
    at i(i+1)/2 + j, and is overwritten with L; ``delta`` (k, *batch) is overwritten
    with y = L⁻¹δ. Loops run over the k(k+1)/2 entries only; every operation covers
    the whole batch, in place, so the cost is a few dozen array passes and no per-pair
    Python work.
    """
    k = delta.shape[0]
    low = [[packed[i * (i + 1) // 2 + j] for j in range(i + 1)] for i in range(k)]
    shape = delta.shape[1:]
    tmp = np.empty(shape)
    inv_l = np.empty(shape)
    quad = np.zeros(shape)
    det = np.ones(shape) if need_logdet else None
    for j in range(k):
        # L_jj² = S_jj − Σ_{p<j} L_jp²
        l_jj = low[j][j]
        np.multiply(l_jj, 1e-12, out=inv_l)
        for p in range(j):
            np.multiply(low[j][p], low[j][p], out=tmp)
            l_jj -= tmp
        # a pivot lost to round-off (below 1e-12 of S_jj) means S is singular, not small
        if not np.all(l_jj > inv_l):
            raise ValueError(f"{what} is singular or not positive definite")
        # det S = Π L_jj²
        if det is not None:
            det *= l_jj
        np.sqrt(l_jj, out=l_jj)
        np.divide(1.0, l_jj, out=inv_l)
        # L_ij = (S_ij − Σ_{p<j} L_ip L_jp) / L_jj,  i > j
        for i in range(j + 1, k):
            for p in range(j):
                np.multiply(low[i][p], low[j][p], out=tmp)
                low[i][j] -= tmp
            low[i][j] *= inv_l
        # forward substitution L y = δ:  y_j = (δ_j − Σ_{p<j} L_jp y_p) / L_jj
        for p in range(j):
            np.multiply(low[j][p], delta[p], out=tmp)
            delta[j] -= tmp
        delta[j] *= inv_l
        # δᵀ S⁻¹ δ = |y|²
        np.multiply(delta[j], delta[j], out=tmp)
        quad += tmp
    if det is None:
        return quad, None
    # ln det S = Σ ln L_jj²: one log of the product unless that under/overflows
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        logdet = np.log(det, out=det)
    if not np.all(np.isfinite(logdet)):
        logdet = 2.0 * np.sum(np.log(np.stack([low[j][j] for j in range(k)])), axis=0)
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
    # only the lower triangle is read from here on, so no symmetrised copy is needed
    return arr


def _check_prob(prob: float) -> None:
    if not 0.0 < prob < 1.0:
        raise ValueError(f"prob must be in (0, 1); got {prob}")
