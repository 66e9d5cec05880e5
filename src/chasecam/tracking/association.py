"""Association: gate, cost and global assignment of observations to predicted tracks.

For predicted track positions (N, 3) with covariances, and observations (M, 3) with
covariances, all pairs are scored at once with :mod:`chasecam.uncertainty`'s batched
distances (no Python loop over pairs):

- gate: innovation Mahalanobis d² = δᵀ(Pᵢ + Rⱼ)⁻¹δ ≤ χ²₃(p), and appearance H² ≤ gate;
- cost: Bhattacharyya distance (thesis §4.2.5.8) or d², plus w·H² (appearance);
- assignment: :func:`scipy.optimize.linear_sum_assignment` on the rows and columns that
  have at least one gated pair, so the work follows the gated sub-problem, not N × M.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from chasecam.tracking.appearance import hellinger_sq_matrix
from chasecam.uncertainty import bhattacharyya_matrix, mahalanobis_sq_matrix

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BIG_COST = 1e9


@dataclass(frozen=True)
class Association:
    """Result of one association step.

    Attributes
    ----------
    track_idx, obs_idx : (K,) int
        Assigned pairs (row of the track table, index of the observation).
    d2 : (N, M) float
        Innovation Mahalanobis distances of all pairs (for birth exclusion and re-id).
    """

    track_idx: IntArray
    obs_idx: IntArray
    d2: FloatArray


def associate(pos_m: FloatArray, pos_cov_m2: FloatArray, z_m: FloatArray, R_m2: FloatArray,
              gate_d2: float, use_bhattacharyya: bool, track_app: FloatArray | None,
              obs_app: FloatArray | None, app_weight: float, app_gate: float) -> Association:
    """Gate, score and assign; arguments are (N, 3), (N, 3, 3), (M, 3), (M, 3, 3).

    ``track_app`` (N, D) and ``obs_app`` (M, D) are unit-sum descriptors (NaN rows: none).
    """
    n, m = len(pos_m), len(z_m)
    empty = np.zeros(0, dtype=np.intp)
    if n == 0 or m == 0:
        return Association(empty, empty, np.full((n, m), np.inf))
    d2 = mahalanobis_sq_matrix(pos_m, pos_cov_m2, z_m, R_m2)
    gate = d2 <= gate_d2
    if not gate.any():
        return Association(empty, empty, d2)
    cost = bhattacharyya_matrix(pos_m, pos_cov_m2, z_m, R_m2) if use_bhattacharyya else d2
    if track_app is not None and obs_app is not None and app_weight > 0.0:
        h2 = hellinger_sq_matrix(track_app, obs_app)
        gate &= h2 <= app_gate
        cost = cost + app_weight * h2
    rows = np.flatnonzero(gate.any(axis=1))
    cols = np.flatnonzero(gate.any(axis=0))
    sub_gate = gate[np.ix_(rows, cols)]
    sub = np.where(sub_gate, cost[np.ix_(rows, cols)], BIG_COST)
    r, c = linear_sum_assignment(sub)
    ok = sub_gate[r, c]
    return Association(rows[r[ok]], cols[c[ok]], d2)


def pd_mask(R: FloatArray) -> NDArray[np.bool_]:
    """True for each (3, 3) matrix in R (M, 3, 3) that is finite, symmetric and PD.

    Sylvester's criterion on the leading minors, relative to the matrix's scale so a
    near-singular (numerically rank-deficient) covariance is rejected as well.
    """
    if len(R) == 0:
        return np.zeros(0, dtype=bool)
    finite = np.all(np.isfinite(R), axis=(1, 2))
    Rf = np.where(finite[:, None, None], R, 0.0)
    scale = np.maximum(np.abs(Rf).max(axis=(1, 2)), 1e-300)
    a, b, c = Rf[:, 0, 0], Rf[:, 1, 1], Rf[:, 2, 2]
    d, e, f = Rf[:, 0, 1], Rf[:, 0, 2], Rf[:, 1, 2]
    m2 = a * b - d * d
    m3 = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    sym = np.max(np.abs(Rf - np.swapaxes(Rf, 1, 2)), axis=(1, 2)) <= 1e-9 * scale
    eps = 1e-12
    return finite & sym & (a > eps * scale) & (m2 > eps * scale**2) & (m3 > eps * scale**3)
