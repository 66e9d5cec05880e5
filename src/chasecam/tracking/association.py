"""Association: gate, cost and global assignment of observations to predicted tracks.

For predicted track positions (N, 3) with covariances Pᵢ and observations (M, 3) with
covariances Rⱼ, all in stacked arrays (no Python loop over pairs):

1. candidates: for a small problem (N·M ≤ ``ALL_PAIRS_MAX``) every pair; otherwise a
   pre-gate: δᵀ(Pᵢ + Rⱼ)⁻¹δ ≥ |δ|² / λ_max ≥ |δ|² / tr(Pᵢ + Rⱼ), so a pair with
   |δ|² > χ²·(tr Pᵢ + tr Rⱼ) cannot pass the gate; one (N, M) array test keeps the work
   proportional to the candidate pairs, not to N × M;
2. gate: innovation Mahalanobis d² = δᵀ(Pᵢ + Rⱼ)⁻¹δ ≤ χ²₃(p) on the candidates, and the
   appearance distance H² ≤ its gate;
3. cost: Bhattacharyya distance (thesis §4.2.5.8) of the two Gaussians, which from the
   same cofactors is D = d²/4 + ½ ln(det((Pᵢ + Rⱼ)/2) / √(det Pᵢ det Rⱼ)); or d²;
   plus w·H² for appearance;
4. assignment: :func:`scipy.optimize.linear_sum_assignment` on the (N, M) cost matrix,
   ``BIG_COST`` where the gate says no, for a small problem (N·M ≤ ``DENSE_MAX``: a few
   µs, less than splitting it); for a large one, a pair that is the only candidate of
   both its track and its observation is its own component and is assigned directly,
   and the rest go to linear_sum_assignment on the rows and columns involved.

The distances are :func:`chasecam.uncertainty.pair_distances_3d` (the one
implementation, which the package's dense matrices use too), evaluated on the list of
candidate pairs without re-validating what the tracker has already checked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from chasecam.uncertainty.distance import pair_distances_3d

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BIG_COST = 1e9
ALL_PAIRS_MAX = 64  # up to this many pairs, skip the pre-gate: every pair is a candidate
DENSE_MAX = 1024  # up to this many pairs, assign on the whole cost matrix


@dataclass(frozen=True)
class Association:
    """Result of one association step.

    Attributes
    ----------
    track_idx, obs_idx : (K,) int
        Assigned pairs (row of the track table, index of the observation).
    pair_t, pair_o, pair_d2 : (G,)
        Every gated pair and its innovation Mahalanobis d² (for birth exclusion).
    one_to_one : bool
        The only track took the only observation (lets the update skip indexing).
    """

    track_idx: IntArray
    obs_idx: IntArray
    pair_t: IntArray
    pair_o: IntArray
    pair_d2: FloatArray
    one_to_one: bool = False


_EMPTY_I = np.zeros(0, dtype=np.intp)
EMPTY = Association(_EMPTY_I, _EMPTY_I, _EMPTY_I, _EMPTY_I, np.zeros(0))
_ALL_PAIRS: dict[tuple[int, int], tuple[IntArray, IntArray]] = {}


def _all_pairs(n: int, m: int) -> tuple[IntArray, IntArray]:
    """(track, observation) index of every pair, row-major (cached per shape)."""
    key = (n, m)
    got = _ALL_PAIRS.get(key)
    if got is None:
        ti, oj = np.divmod(np.arange(n * m, dtype=np.intp), m)
        got = _ALL_PAIRS[key] = (ti, oj)
    return got


_ONE = np.zeros(1, dtype=np.intp)


def _d2_one(pos_m: FloatArray, pos_cov_m2: FloatArray, z_m: FloatArray, R_m2: FloatArray) -> float:
    """d² of one track and one observation (the chase-cam's usual frame): the formula of
    :func:`chasecam.uncertainty.pair_distances_3d` on Python floats, without the per-call
    cost of a dozen numpy operations on one-element arrays; inf if not positive definite."""
    (a, d, e), (_, b, f), (_, _, c) = (pos_cov_m2[0] + R_m2[0]).tolist()
    y0, y1, y2 = (z_m[0] - pos_m[0]).tolist()
    A, B, C = b * c - f * f, e * f - d * c, d * f - b * e
    D, E, F = a * c - e * e, d * e - a * f, a * b - d * d
    det = a * A + d * B + e * C
    if not det > 0.0:
        return math.inf
    quad = A * y0 * y0 + D * y1 * y1 + F * y2 * y2 + 2.0 * (B * y0 * y1 + C * y0 * y2 + E * y1 * y2)
    return quad / det


def _hellinger_sq(
    track_app: FloatArray | None, obs_app: FloatArray | None, ti: IntArray, oj: IntArray
) -> FloatArray:
    """H² = 1 − Σ √(aᵢ bᵢ) of the pairs; NaN (either has no descriptor) becomes 0."""
    assert track_app is not None and obs_app is not None
    return np.fmax(1.0 - np.sqrt(track_app[ti] * obs_app[oj]).sum(axis=1), 0.0)


def _compact(idx: IntArray, size: int) -> tuple[IntArray, IntArray]:
    """(sorted distinct values of ``idx`` < size, position of each entry among them)."""
    mark = np.zeros(size, dtype=bool)
    mark[idx] = True
    return np.flatnonzero(mark), (np.cumsum(mark) - 1)[idx]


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

    ``track_app`` (N, D) and ``obs_app`` (M, D) are unit-sum descriptors (NaN rows:
    none; ``obs_app`` None: no observation has one).
    """
    n, m = len(pos_m), len(z_m)
    if n == 0 or m == 0:
        return EMPTY
    with_app = track_app is not None and obs_app is not None and app_weight > 0.0
    if n == 1 and m == 1:  # one pair: its gate decides, no cost needed
        d2_one = _d2_one(pos_m, pos_cov_m2, z_m, R_m2)
        if not d2_one <= gate_d2:
            return EMPTY
        if with_app:
            assert track_app is not None and obs_app is not None
            h2 = 1.0 - float(np.sqrt(track_app[0] * obs_app[0]).sum())  # _hellinger_sq
            if not h2 >= 0.0:  # negative from rounding, or NaN (a side without one): 0
                h2 = 0.0
            if not h2 <= app_gate:
                return EMPTY
        return Association(_ONE, _ONE, _ONE, _ONE, np.array([d2_one]), one_to_one=True)
    if n * m <= ALL_PAIRS_MAX:
        ti, oj = _all_pairs(n, m)
    else:
        # 1. pre-gate on the trace bound
        tr_p = np.einsum("nii->n", pos_cov_m2)
        tr_r = np.einsum("mii->m", R_m2)
        diff = pos_m[:, None, :] - z_m[None, :, :]
        dist2 = np.einsum("nmk,nmk->nm", diff, diff)
        ti, oj = (dist2 <= gate_d2 * (tr_p[:, None] + tr_r[None, :])).nonzero()
        if not len(ti):
            return EMPTY
    # 2. exact gate and 3. cost on the candidates
    d2, bhat = pair_distances_3d(pos_m, pos_cov_m2, z_m, R_m2, ti, oj, use_bhattacharyya)
    gate = d2 <= gate_d2
    cost = d2 if bhat is None else bhat
    if with_app:
        h2 = _hellinger_sq(track_app, obs_app, ti, oj)
        gate &= h2 <= app_gate
        cost = cost + app_weight * h2
    if not gate.all():
        keep = gate.nonzero()[0]
        if not len(keep):
            return EMPTY
        ti, oj, d2, cost = ti.take(keep), oj.take(keep), d2.take(keep), cost.take(keep)
    # 4. trivial components directly, the rest by linear_sum_assignment
    if len(ti) == 1:
        return Association(ti, oj, ti, oj, d2)
    if n * m <= DENSE_MAX:  # the whole matrix: a gated-out pair costs BIG_COST
        full = np.full((n, m), BIG_COST)
        full[ti, oj] = cost
        r, c = linear_sum_assignment(full)
        ok = full[r, c] < BIG_COST
        return Association(r[ok], c[ok], ti, oj, d2)
    alone = (np.bincount(ti, minlength=n)[ti] == 1) & (np.bincount(oj, minlength=m)[oj] == 1)
    if alone.all():
        return Association(ti, oj, ti, oj, d2)
    at, ao = ti[alone], oj[alone]
    rest = ~alone
    rows, r_inv = _compact(ti[rest], n)
    cols, c_inv = _compact(oj[rest], m)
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
