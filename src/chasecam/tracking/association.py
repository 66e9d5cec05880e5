"""Association: gate, cost and global assignment of observations to predicted tracks.

For predicted track positions (N, 3) with covariances Pᵢ and observations (M, 3) with
covariances Rⱼ, all in stacked arrays (steps 1–3 are one compiled pass over the pairs,
:func:`chasecam.tracking.kernels.pair_costs`; no Python loop over pairs):

1. candidates: for a small problem (N·M ≤ ``ALL_PAIRS_MAX``) every pair; otherwise a
   pre-gate: δᵀ(Pᵢ + Rⱼ)⁻¹δ ≥ |δ|² / λ_max ≥ |δ|² / tr(Pᵢ + Rⱼ), so a pair with
   |δ|² > χ²·(tr Pᵢ + tr Rⱼ) cannot pass the gate, and is skipped after one
   multiply-add per pair;
2. gate: innovation Mahalanobis d² = δᵀ(Pᵢ + Rⱼ)⁻¹δ ≤ χ²₃(p) on the candidates, and the
   appearance distance D ≤ its gate (:func:`chasecam.tracking.appearance.distance_matrix`,
   part by part: the same distance re-identification uses);
3. cost: Bhattacharyya distance (thesis §4.2.5.8) of the two Gaussians, which from the
   same cofactors is D = d²/4 + ½ ln(det((Pᵢ + Rⱼ)/2) / √(det Pᵢ det Rⱼ)); or d²;
   plus w·D for appearance;
4. assignment: :func:`scipy.optimize.linear_sum_assignment` on the (N, M) cost matrix,
   ``BIG_COST`` where the gate says no, for a small problem (N·M ≤ ``DENSE_MAX``: a few
   µs, less than splitting it); for a large one, a pair that is the only candidate of
   both its track and its observation is its own component and is assigned directly,
   and the rest go to linear_sum_assignment on the rows and columns involved.

The distances are the formulas of :func:`chasecam.uncertainty.pair_distances_3d`
(closed-form 3 × 3 cofactors; ``tests/tracking/test_kernels.py`` checks the two agree),
evaluated without re-validating what the tracker has already checked.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from chasecam.tracking import kernels
from chasecam.tracking.appearance import distance_matrix
from chasecam.tracking.kernels import BIG_COST

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
ALL_PAIRS_MAX = 64  # up to this many pairs, skip the pre-gate: every pair is a candidate
DENSE_MAX = 1024  # up to this many pairs, assign on the whole cost matrix
# added to a tentative track's pairs: more than any gated cost, far less than BIG_COST
TENTATIVE_COST = 1e5


class Association(NamedTuple):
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


_EMPTY_I = np.zeros(0, dtype=np.intp)
EMPTY = Association(_EMPTY_I, _EMPTY_I, _EMPTY_I, _EMPTY_I, np.zeros(0))
_NO_APP = np.zeros((0, 0))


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
    tentative: NDArray[np.bool_] | None = None,
    track_extent_m: FloatArray | None = None,
    obs_extent_m: FloatArray | None = None,
    min_extent_ratio: float = 0.0,
) -> Association:
    """Gate, score and assign; arguments are (N, ≥3), (N, ≥3, ≥3), (M, 3), (M, 3, 3):
    the leading position part of the tracks' states and covariances is read, so the
    tracker passes its whole (N, d) and (N, d, d) arrays.

    ``track_app`` (N, D) and ``obs_app`` (M, D) are descriptors as
    :func:`~chasecam.tracking.appearance.descriptor_rows` gives them (NaN rows: none;
    ``obs_app`` None: no observation has one).

    ``tentative`` (N,) bool marks tracks not yet confirmed: where one competes with a
    confirmed track for the same observations, the confirmed track is served first
    (``TENTATIVE_COST`` added to each of its pairs: among the assignments with the most
    gated pairs, those with fewest tentative ones win, then the lowest cost).

    Size consistency: ``track_extent_m`` (N,) and ``obs_extent_m`` (M,) are how large the
    tracked object and each observation's box are, m (NaN: unknown). A gated pair whose
    observation spans less than ``min_extent_ratio`` of its track is not assigned (a
    speck of clutter, or a sliver of a person hidden behind something, claims with its
    small box a precision it does not have), but stays a gated pair: it is near that
    track, so it births nothing either.
    """
    n, m = len(pos_m), len(z_m)
    if n == 0 or m == 0:
        return EMPTY
    app_d = _NO_APP
    if track_app is not None and obs_app is not None and app_weight > 0.0:
        app_d = _c64(distance_matrix(track_app, obs_app))
    dense = n * m <= DENSE_MAX
    # 1. pre-gate (n·m > ALL_PAIRS_MAX), 2. exact gate and 3. cost, in one compiled pass
    ti, oj, d2, cost, full = kernels.compiled().pair_costs(
        _c64(pos_m),
        _c64(pos_cov_m2),
        _c64(z_m),
        _c64(R_m2),
        gate_d2,
        use_bhattacharyya,
        app_d,
        app_weight,
        app_gate,
        n * m > ALL_PAIRS_MAX,
        dense,
    )
    at, ao = ti, oj  # the pairs that may be assigned
    if min_extent_ratio > 0.0 and track_extent_m is not None and obs_extent_m is not None:
        small = obs_extent_m[oj] < min_extent_ratio * track_extent_m[ti]  # NaN: False
        if small.any():
            keep = ~small
            at, ao, cost = ti[keep], oj[keep], cost[keep]
            if dense:
                full[ti[small], oj[small]] = BIG_COST
    # 4. trivial components directly, the rest by linear_sum_assignment
    if len(at) <= 1:
        return Association(at, ao, ti, oj, d2) if len(ti) else EMPTY
    if tentative is not None and tentative.any():  # on what the chosen path reads
        late = tentative[at]
        if dense:
            full[at[late], ao[late]] += TENTATIVE_COST
        else:
            cost = cost + TENTATIVE_COST * late
    if dense:  # the whole matrix: a gated-out pair costs BIG_COST
        r, c = linear_sum_assignment(full)
        ok = full[r, c] < BIG_COST
        return Association(r[ok], c[ok], ti, oj, d2)
    alone = (np.bincount(at, minlength=n)[at] == 1) & (np.bincount(ao, minlength=m)[ao] == 1)
    if alone.all():
        return Association(at, ao, ti, oj, d2)
    rest = ~alone
    rows, r_inv = _compact(at[rest], n)
    cols, c_inv = _compact(ao[rest], m)
    sub = np.full((len(rows), len(cols)), BIG_COST)
    sub[r_inv, c_inv] = cost[rest]
    r, c = linear_sum_assignment(sub)
    ok = sub[r, c] < BIG_COST
    out_t = np.concatenate([at[alone], rows[r[ok]]])
    out_o = np.concatenate([ao[alone], cols[c[ok]]])
    return Association(out_t, out_o, ti, oj, d2)


def _c64(a: FloatArray) -> FloatArray:
    """``a`` as a C-contiguous float64 array (itself when it already is one)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def pd_mask(R: FloatArray) -> NDArray[np.bool_]:
    """True for each (3, 3) matrix in R (M, 3, 3) that is finite, symmetric and PD.

    Sylvester's criterion on the leading minors, relative to the matrix's scale (its
    trace), so a numerically rank-deficient covariance is rejected as well
    (:func:`chasecam.tracking.kernels.check_observations` with finite positions).
    """
    R = _c64(R).reshape(-1, 3, 3)
    return kernels.compiled().check_observations(
        np.zeros((len(R), 3)), R, np.zeros((0, 3, 0)), False, np.empty_like(R)
    )[0]
