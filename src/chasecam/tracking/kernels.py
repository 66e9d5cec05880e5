"""Compiled (numba) loops for the tracker's per-step stages.

A step at ten tracks is a few hundred multiply-adds per stage, which numpy spends
mostly on the overhead of ~200 small array operations. These loops do the same
arithmetic in one pass each, in place on the track table where they can. They are plain
Python here; :func:`compiled` gives them compiled by numba (``cache=True``: compiled once
per checkout, then loaded from ``__pycache__``). Each computes what a numpy formulation
computes, and ``tests/tracking/test_kernels.py`` checks it against that formulation.

- :func:`check_observations`: per observation, finite position (and common-mode
  factors), covariance symmetric to round-off and positive definite (Sylvester's
  criterion relative to its scale); the covariance made exactly symmetric.
- :func:`predict`: x ← F x, P ← F P Fᵀ + Q (exactly symmetric) for every track;
  :func:`predict_cross`: C ← F C Φᵀ, the common-mode cross-covariances.
- :func:`pair_costs`: the gated (track, observation) pairs with their innovation d²
  and cost (Bhattacharyya or d², plus the weighted squared Hellinger distance of the
  descriptors), optionally written into a dense cost matrix for the assignment.

The track table's stages are in :mod:`chasecam.tracking.kernels_table` (the update,
bookkeeping and deletion, merges, births); :func:`compiled` gives both modules' kernels.

Arrays are float64 (int64 indices, uint64 histories) and C-contiguous; the 3 × 3 blocks
read are the leading ones, so x (N, d) and P (N, d, d) are passed whole.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

FLOOR_M2 = 1e-6  # the consider update's floor on S (kalman.py), m²
BIG_COST = 1e9  # the assignment's "no" (association.py)
LN2 = math.log(2.0)

_KERNELS = ("check_observations", "predict", "predict_cross", "pair_costs")
_TABLE_KERNELS = (  # in kernels_table.py
    "merged_blobs",
    "update_rows",
    "bookkeep",
    "merge_pairs",
    "unclaimed",
    "birth_rows",
)
# compiled first: the kernels call them
_HELPERS = ("sym3_inv", "sym3_quad", "sym3_det", "mat_ab", "mat_abt")
_compiled: SimpleNamespace | None = None


def compiled() -> SimpleNamespace:
    """The compiled kernels of this module and :mod:`chasecam.tracking.kernels_table`
    (attributes named as the functions), compiled or loaded from numba's cache on first
    use, then each called once (:func:`_warm`)."""
    global _compiled
    if _compiled is None:
        import numba

        from chasecam.tracking import kernels_table

        jit = numba.njit(cache=True, nogil=True, error_model="numpy")
        g, gt = globals(), vars(kernels_table)
        for name in _HELPERS:
            g[name] = gt[name] = jit(g[name])
        done = {name: jit(g[name]) for name in _KERNELS}
        done.update({name: jit(gt[name]) for name in _TABLE_KERNELS})
        _compiled = SimpleNamespace(**done)
        _warm(_compiled)
    return _compiled


def _warm(k: SimpleNamespace) -> None:
    """Call every kernel once with the argument types the tracker uses, so that numba
    compiles (or loads from its cache) each of them now, not inside some later step."""
    x, P, C = np.zeros((1, 6)), np.eye(6)[None].copy(), np.zeros((1, 6, 1))
    z, R, L = np.zeros((1, 3)), np.eye(3)[None].copy(), np.zeros((1, 3, 1))
    i1, b1, no_app = np.zeros(1, np.int64), np.ones(1, np.bool_), np.zeros((0, 0))
    k.check_observations(z, R, L, True, np.empty_like(R))
    k.predict(x, P, np.eye(6), np.zeros((6, 6)))
    k.predict_cross(C, np.eye(6), np.eye(1))
    for bhattacharyya in (True, False):
        k.pair_costs(x, P, z, R, 1.0, bhattacharyya, no_app, 0.0, 1.0, False, True)
    k.merged_blobs(i1, i1, i1, i1, b1, b1, x, z, 1.0)
    for consider in (True, False):
        k.update_rows(x, P, C, i1, i1, z, R, L, consider, FLOOR_M2)
    k.bookkeep(
        b1,
        np.zeros(1, np.uint64),
        np.zeros(1, np.int64),
        b1.copy(),
        np.zeros(1),
        i1,
        x,
        P,
        0.0,
        -1,
        1.0,
        1.0,
        1.0,
        np.uint64(31),
        3,
        5,
    )
    k.merge_pairs(x, P, b1, b1, i1, 1.0)
    k.unclaimed(1, i1, i1, i1, np.zeros(1), b1, 1.0)
    k.birth_rows(z, R, L, True, i1, np.eye(6), 1)


def sym3_inv(a, b, c, d, e, f, out):  # pragma: no cover - compiled
    """Inverse of S = [[a, d, e], [d, b, f], [e, f, c]] into ``out`` (3, 3) from its
    cofactors (:mod:`chasecam.uncertainty.sym3`); returns (det S, cofactor F = ab − d²)."""
    A, B, C = b * c - f * f, e * f - d * c, d * f - b * e
    D, E, F = a * c - e * e, d * e - a * f, a * b - d * d
    det = a * A + d * B + e * C
    out[0, 0], out[0, 1], out[0, 2] = A / det, B / det, C / det
    out[1, 0], out[1, 1], out[1, 2] = B / det, D / det, E / det
    out[2, 0], out[2, 1], out[2, 2] = C / det, E / det, F / det
    return det, F


def sym3_det(S):  # pragma: no cover - compiled
    """det S of a symmetric 3 × 3 (its upper triangle read), floored at 1e-300."""
    q = sym3_quad(S[0, 0], S[1, 1], S[2, 2], S[0, 1], S[0, 2], S[1, 2], 0.0, 0.0, 0.0)
    return max(q[1], 1e-300)


def sym3_quad(a, b, c, d, e, f, y0, y1, y2):  # pragma: no cover - compiled
    """(yᵀ S⁻¹ y, det S) for S as in :func:`sym3_inv` (sym3's quad_from_cofactors)."""
    A, B, C = b * c - f * f, e * f - d * c, d * f - b * e
    D, E, F = a * c - e * e, d * e - a * f, a * b - d * d
    det = a * A + d * B + e * C
    q = (
        A * (y0 * y0)
        + B * (y0 * y1 * 2.0)
        + C * (y0 * y2 * 2.0)
        + D * (y1 * y1)
        + E * (y1 * y2 * 2.0)
        + F * (y2 * y2)
    )
    return q / det, det


def check_observations(z, R, L, have_L, R_out):  # pragma: no cover - compiled
    """Usable observations: z (M, 3), R (M, 3, 3), L (M, 3, m) read if ``have_L``.

    An observation is usable when z (and L) are finite and R is finite, symmetric to
    1e-9 of its largest entry and positive definite by Sylvester's leading minors, each
    above 1e-12 of the trace's power (a numerically singular R is refused). Writes
    (R + Rᵀ)/2 into ``R_out`` (M, 3, 3); returns the (M,) mask and how many are not.
    """
    M = z.shape[0]
    ok = np.empty(M, np.bool_)
    n_bad = 0
    for j in range(M):
        good = True
        for k in range(3):
            if not math.isfinite(z[j, k]):
                good = False
        big = 0.0
        for r in range(3):
            for s in range(3):
                v = R[j, r, s]
                if not math.isfinite(v):
                    good = False
                elif abs(v) > big:
                    big = abs(v)
                R_out[j, r, s] = 0.5 * (v + R[j, s, r])
        if have_L:
            for r in range(3):
                for s in range(L.shape[2]):
                    if not math.isfinite(L[j, r, s]):
                        good = False
        if good:
            a, b, c = R[j, 0, 0], R[j, 1, 1], R[j, 2, 2]
            d, e, f = R[j, 0, 1], R[j, 0, 2], R[j, 1, 2]
            asym = abs(R[j, 1, 0] - d) + abs(R[j, 2, 0] - e) + abs(R[j, 2, 1] - f)
            scale = abs(a + b + c) + 1e-300
            m2 = a * b - d * d
            m3 = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
            eps = 1e-12
            good = (
                asym <= 1e-9 * big
                and a > eps * scale
                and m2 > eps * scale**2
                and m3 > eps * scale**3
            )
        ok[j] = good
        n_bad += not good
    return ok, n_bad


def mat_ab(A, B, out):  # pragma: no cover - compiled
    """In place: out (n, p) ← A (n, k) B (k, p)."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[k, j]
            out[i, j] = s


def mat_abt(A, B, out):  # pragma: no cover - compiled
    """In place: out (n, p) ← A (n, k) Bᵀ, B (p, k)."""
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * B[j, k]
            out[i, j] = s


def predict(x, P, F, Q):  # pragma: no cover - compiled
    """In place: x (N, d) ← F x, P (N, d, d) ← F P Fᵀ + Q, made exactly symmetric."""
    N, d = x.shape
    xt = np.empty(d)
    FP = np.empty((d, d))
    Pn = np.empty((d, d))
    for n in range(N):
        for i in range(d):
            s = 0.0
            for k in range(d):
                s += F[i, k] * x[n, k]
            xt[i] = s
        x[n, :] = xt
        mat_ab(F, P[n], FP)
        mat_abt(FP, F, Pn)
        for i in range(d):
            for j in range(d):
                P[n, i, j] = 0.5 * ((Pn[i, j] + Q[i, j]) + (Pn[j, i] + Q[j, i]))


def predict_cross(C, F, Phi):  # pragma: no cover - compiled
    """In place: C (N, d, m) ← F C Φᵀ (Φ (m, m))."""
    N, d, m = C.shape
    FC = np.empty((d, m))
    for n in range(N):
        mat_ab(F, C[n], FC)
        mat_abt(FC, Phi, C[n])


def pair_costs(
    x, P, z, R, gate_d2, bhattacharyya, app_d, app_weight, app_gate, pre_gate, dense
):  # pragma: no cover - compiled
    """Gate and score every (track, observation) pair, row-major.

    x (N, ≥3), P (N, ≥3, ≥3) the predicted tracks (leading position block read); z (M, 3),
    R (M, 3, 3) the observations; app_d (N, M) the appearance distances
    (:func:`chasecam.tracking.appearance.distance_matrix`), (0, 0) for no appearance
    term. With ``pre_gate`` a pair whose squared separation exceeds
    gate_d2 · (tr Pᵢ + tr Rⱼ) is skipped (it cannot pass the gate).
    A pair passes when d² = δᵀ(Pᵢ + Rⱼ)⁻¹δ ≤ gate_d2 and D ≤ app_gate; a pair whose
    summed covariance is not positive definite (det ≤ 0) has d² = inf. Cost: the
    Bhattacharyya distance ¼d² + ½ ln(det Tᵢⱼ / √(det Pᵢ det Rⱼ)) − (3/2) ln 2 (T = Pᵢ + Rⱼ)
    or d², plus app_weight · D.

    Returns (ti, oj, d2, cost) of the passing pairs, and the (N, M) cost matrix with
    ``BIG_COST`` for the others (if ``dense``; else (0, 0)).
    """
    N, M = x.shape[0], z.shape[0]
    D = app_d.shape[0] == N and app_d.shape[1] == M and N * M > 0
    ti = np.empty(N * M, np.int64)
    oj = np.empty(N * M, np.int64)
    d2s = np.empty(N * M)
    costs = np.empty(N * M)
    full = np.full((N, M) if dense else (0, 0), BIG_COST)
    det_a = np.empty(N)
    det_b = np.empty(M)
    if bhattacharyya:
        for i in range(N):
            det_a[i] = sym3_det(P[i])
        for j in range(M):
            det_b[j] = sym3_det(R[j])
    k = 0
    for i in range(N):
        tr_p = P[i, 0, 0] + P[i, 1, 1] + P[i, 2, 2]
        for j in range(M):
            y0, y1, y2 = z[j, 0] - x[i, 0], z[j, 1] - x[i, 1], z[j, 2] - x[i, 2]
            if pre_gate:
                tr_r = R[j, 0, 0] + R[j, 1, 1] + R[j, 2, 2]
                if not y0 * y0 + y1 * y1 + y2 * y2 <= gate_d2 * (tr_p + tr_r):
                    continue
            a, b, c = P[i, 0, 0] + R[j, 0, 0], P[i, 1, 1] + R[j, 1, 1], P[i, 2, 2] + R[j, 2, 2]
            d, e, f = P[i, 0, 1] + R[j, 0, 1], P[i, 0, 2] + R[j, 0, 2], P[i, 1, 2] + R[j, 1, 2]
            d2, det_t = sym3_quad(a, b, c, d, e, f, y0, y1, y2)
            if det_t <= 0.0:
                d2, det_t = math.inf, 1.0
            if not d2 <= gate_d2:
                continue
            h2 = 0.0
            if D:
                h2 = app_d[i, j]
                if not h2 > 0.0:  # NaN: no evidence
                    h2 = 0.0
                if not h2 <= app_gate:
                    continue
            if bhattacharyya:
                cost = 0.25 * d2 + 0.5 * math.log(det_t / math.sqrt(det_a[i] * det_b[j]))
                cost -= 1.5 * LN2
            else:
                cost = d2
            cost += app_weight * h2
            ti[k], oj[k], d2s[k], costs[k] = i, j, d2, cost
            if dense:
                full[i, j] = cost
            k += 1
    return ti[:k], oj[:k], d2s[:k], costs[:k], full
