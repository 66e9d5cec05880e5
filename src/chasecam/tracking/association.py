"""Association: gate, cost and global assignment of observations to predicted tracks.

For predicted track positions (N, 3) with covariances Pᵢ and observations (M, 3) with
covariances Rⱼ, all in stacked arrays (no Python loop over pairs):

1. pre-gate: δᵀ(Pᵢ + Rⱼ)⁻¹δ ≥ |δ|² / λ_max ≥ |δ|² / tr(Pᵢ + Rⱼ), so a pair with
   |δ|² > χ²·(tr Pᵢ + tr Rⱼ) cannot pass the gate; one (N, M) array test keeps the work
   proportional to the candidate pairs, not to N × M;
2. gate: innovation Mahalanobis d² = δᵀ(Pᵢ + Rⱼ)⁻¹δ ≤ χ²₃(p) on the candidates, and the
   appearance distance H² ≤ its gate;
3. cost: Bhattacharyya distance (thesis §4.2.5.8) of the two Gaussians, which from the
   same factorisation is D = d²/4 + ½ ln(det((Pᵢ + Rⱼ)/2) / √(det Pᵢ det Rⱼ)); or d²;
   plus w·H² for appearance;
4. assignment: a pair that is the only candidate of both its track and its observation
   is its own component and is assigned directly; the rest go to
   :func:`scipy.optimize.linear_sum_assignment` on the rows and columns involved.

:mod:`chasecam.uncertainty` offers the dense N × M matrices (``mahalanobis_sq_matrix``,
``bhattacharyya_matrix``); this module evaluates the same formulas on a list of
candidate pairs, both distances from one factorisation, without re-validating inputs the
tracker has already checked (tests hold the two to 1e-9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from chasecam.tracking.sym3 import det3, quad_det3

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BIG_COST = 1e9
LN2 = math.log(2.0)


@dataclass(frozen=True)
class Association:
    """Result of one association step.

    Attributes
    ----------
    track_idx, obs_idx : (K,) int
        Assigned pairs (row of the track table, index of the observation).
    pair_t, pair_o, pair_d2 : (G,)
        Every gated pair and its innovation Mahalanobis d² (for birth exclusion).
    """

    track_idx: IntArray
    obs_idx: IntArray
    pair_t: IntArray
    pair_o: IntArray
    pair_d2: FloatArray


def pair_distances(
    pos_m: FloatArray,
    pos_cov_m2: FloatArray,
    z_m: FloatArray,
    R_m2: FloatArray,
    ti: IntArray,
    oj: IntArray,
    logdet_P: FloatArray | None = None,
    logdet_R: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(d², Bhattacharyya) for the pairs (ti[k], oj[k]); shapes as :func:`associate`.

    Non-positive-definite pair covariances give d² = inf.
    """
    S = pos_cov_m2[ti] + R_m2[oj]
    y = z_m[oj] - pos_m[ti]
    # d² = δᵀ S⁻¹ δ and det S from the cofactors (no LAPACK call per step)
    d2, det_s = quad_det3(S, y)
    ok = det_s > 0.0
    d2 = np.where(ok, d2, np.inf)
    if logdet_P is None:
        logdet_P = np.log(np.maximum(det3(pos_cov_m2), 1e-300))
    if logdet_R is None:
        logdet_R = np.log(np.maximum(det3(R_m2), 1e-300))
    logdet_s = np.log(np.where(ok, det_s, 1.0))
    # D = ⅛ δᵀ(S/2)⁻¹δ + ½ (ln det(S/2) − ½ ln det Pᵢ − ½ ln det Rⱼ)
    bhat = 0.25 * d2 + 0.5 * (logdet_s - 3 * LN2 - 0.5 * logdet_P[ti] - 0.5 * logdet_R[oj])
    return d2, bhat


def associate(
    pos_m: FloatArray,
    pos_cov_m2: FloatArray,
    z_m: FloatArray,
    R_m2: FloatArray,
    gate_d2: float,
    use_bhattacharyya: bool,
    track_app: FloatArray | None,
    obs_app: FloatArray | None,
    app_weight: float,
    app_gate: float,
) -> Association:
    """Gate, score and assign; arguments are (N, 3), (N, 3, 3), (M, 3), (M, 3, 3).

    ``track_app`` (N, D) and ``obs_app`` (M, D) are unit-sum descriptors (NaN rows: none).
    """
    n, m = len(pos_m), len(z_m)
    empty = np.zeros(0, dtype=np.intp)
    if n == 0 or m == 0:
        return Association(empty, empty, empty, empty, np.zeros(0))
    # 1. pre-gate on the trace bound
    tr_p = pos_cov_m2[:, 0, 0] + pos_cov_m2[:, 1, 1] + pos_cov_m2[:, 2, 2]
    tr_r = R_m2[:, 0, 0] + R_m2[:, 1, 1] + R_m2[:, 2, 2]
    diff = pos_m[:, None, :] - z_m[None, :, :]
    dist2 = np.einsum("nmk,nmk->nm", diff, diff)
    ti, oj = np.nonzero(dist2 <= gate_d2 * (tr_p[:, None] + tr_r[None, :]))
    if not len(ti):
        return Association(empty, empty, empty, empty, np.zeros(0))
    # 2. exact gate and 3. cost on the candidates
    d2, bhat = pair_distances(pos_m, pos_cov_m2, z_m, R_m2, ti, oj)
    gate = d2 <= gate_d2
    cost = bhat if use_bhattacharyya else d2
    if (
        track_app is not None
        and obs_app is not None
        and app_weight > 0.0
        and not np.isnan(track_app[ti, 0]).all()
        and not np.isnan(obs_app[oj, 0]).all()
    ):
        ta, ob = track_app[ti], obs_app[oj]
        have = ~(np.isnan(ta[:, 0]) | np.isnan(ob[:, 0]))
        # H² = 1 − Σ √(aᵢ bᵢ)
        h2 = np.where(have, 1.0 - np.sum(np.sqrt(np.nan_to_num(ta * ob)), axis=1), 0.0)
        gate &= h2 <= app_gate
        cost = cost + app_weight * h2
    ti, oj, d2, cost = ti[gate], oj[gate], d2[gate], cost[gate]
    if not len(ti):
        return Association(empty, empty, empty, empty, np.zeros(0))
    # 4. trivial components directly, the rest by linear_sum_assignment
    cnt_t = np.bincount(ti, minlength=n)
    cnt_o = np.bincount(oj, minlength=m)
    alone = (cnt_t[ti] == 1) & (cnt_o[oj] == 1)
    at, ao = ti[alone], oj[alone]
    if not alone.all():
        rest = ~alone
        rows, r_inv = np.unique(ti[rest], return_inverse=True)
        cols, c_inv = np.unique(oj[rest], return_inverse=True)
        sub = np.full((len(rows), len(cols)), BIG_COST)
        sub[r_inv, c_inv] = cost[rest]
        r, c = linear_sum_assignment(sub)
        ok = sub[r, c] < BIG_COST
        at = np.concatenate([at, rows[r[ok]]])
        ao = np.concatenate([ao, cols[c[ok]]])
    return Association(at, ao, ti, oj, d2)


def pd_mask(R: FloatArray) -> NDArray[np.bool_]:
    """True for each (3, 3) matrix in R (M, 3, 3) that is finite, symmetric and PD.

    Sylvester's criterion on the leading minors, relative to the matrix's scale (its
    trace), so a numerically rank-deficient covariance is rejected as well.
    """
    if len(R) == 0:
        return np.zeros(0, dtype=bool)
    finite = np.isfinite(R).all(axis=(1, 2))
    Rf = R if finite.all() else np.where(finite[:, None, None], R, 0.0)
    a, b, c = Rf[:, 0, 0], Rf[:, 1, 1], Rf[:, 2, 2]
    d, e, f = Rf[:, 0, 1], Rf[:, 0, 2], Rf[:, 1, 2]
    sym = (
        np.abs(Rf[:, 1, 0] - d) + np.abs(Rf[:, 2, 0] - e) + np.abs(Rf[:, 2, 1] - f)
    ) <= 1e-9 * np.abs(Rf).max(axis=(1, 2))
    scale = np.abs(a + b + c) + 1e-300
    m2 = a * b - d * d
    m3 = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    eps = 1e-12
    return finite & sym & (a > eps * scale) & (m2 > eps * scale**2) & (m3 > eps * scale**3)
