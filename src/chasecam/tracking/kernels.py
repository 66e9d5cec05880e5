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
- :func:`merged_blobs`: the probable merged blobs (:mod:`chasecam.tracking.merge`).
- :func:`update_rows`: the Kalman update of assigned rows, in place: the consider
  (Schmidt) form of :func:`chasecam.tracking.kalman.consider_update_batch`, or without
  common-mode terms, with or without the 1 mm² floor on S.
- :func:`bookkeep`: M-of-N histories, confirmation and the delete mask.
- :func:`merge_pairs`: tentative tracks that duplicate an older one.
- :func:`unclaimed`, :func:`birth_rows`: the observations that start tracks, and the
  new tracks' states, covariances and cross-covariances.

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

_KERNELS = (
    "check_observations",
    "predict",
    "predict_cross",
    "pair_costs",
    "merged_blobs",
    "update_rows",
    "bookkeep",
    "merge_pairs",
    "unclaimed",
    "birth_rows",
)
_HELPERS = ("_inv_sym3", "_quad3")  # compiled first: the kernels call them
_compiled: SimpleNamespace | None = None


def compiled() -> SimpleNamespace:
    """The compiled kernels (attributes named as the functions here), compiled or loaded
    from numba's cache on first use."""
    global _compiled
    if _compiled is None:
        import numba

        jit = numba.njit(cache=True, nogil=True, error_model="numpy")
        g = globals()
        for name in _HELPERS:
            g[name] = jit(g[name])
        _compiled = SimpleNamespace(**{name: jit(g[name]) for name in _KERNELS})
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
        k.pair_costs(x, P, z, R, 1.0, bhattacharyya, no_app, no_app, 0.0, 1.0, False, True)
    k.merged_blobs(i1, i1, i1, i1, b1, b1, x, z, 1.0)
    for consider in (True, False):
        k.update_rows(x, P, C, i1, i1, z, R, L, consider, FLOOR_M2)
    k.bookkeep(
        b1, np.zeros(1, np.uint64), np.zeros(1, np.int64), b1.copy(), np.zeros(1), i1, x, P,
        0.0, -1, 1.0, 1.0, 1.0, np.uint64(31), 3, 5,
    )
    k.merge_pairs(x, P, b1, b1, i1, 1.0)
    k.unclaimed(1, i1, i1, i1, np.zeros(1), b1, 1.0)
    k.birth_rows(z, R, L, True, i1, np.eye(6), 1)


def _inv_sym3(a, b, c, d, e, f, out):  # pragma: no cover - compiled
    """Inverse of S = [[a, d, e], [d, b, f], [e, f, c]] into ``out`` (3, 3) from its
    cofactors (:mod:`chasecam.uncertainty.sym3`); returns (det S, cofactor F = ab − d²)."""
    A, B, C = b * c - f * f, e * f - d * c, d * f - b * e
    D, E, F = a * c - e * e, d * e - a * f, a * b - d * d
    det = a * A + d * B + e * C
    out[0, 0], out[0, 1], out[0, 2] = A / det, B / det, C / det
    out[1, 0], out[1, 1], out[1, 2] = B / det, D / det, E / det
    out[2, 0], out[2, 1], out[2, 2] = C / det, E / det, F / det
    return det, F


def _quad3(a, b, c, d, e, f, y0, y1, y2):  # pragma: no cover - compiled
    """(yᵀ S⁻¹ y, det S) for S as in :func:`_inv_sym3` (sym3's quad_from_cofactors)."""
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
        for i in range(d):
            x[n, i] = xt[i]
            for j in range(d):
                s = 0.0
                for k in range(d):
                    s += F[i, k] * P[n, k, j]
                FP[i, j] = s
        for i in range(d):
            for j in range(d):
                s = 0.0
                for k in range(d):
                    s += FP[i, k] * F[j, k]
                Pn[i, j] = s + Q[i, j]
        for i in range(d):
            for j in range(d):
                P[n, i, j] = 0.5 * (Pn[i, j] + Pn[j, i])


def predict_cross(C, F, Phi):  # pragma: no cover - compiled
    """In place: C (N, d, m) ← F C Φᵀ (Φ (m, m))."""
    N, d, m = C.shape
    FC = np.empty((d, m))
    for n in range(N):
        for i in range(d):
            for j in range(m):
                s = 0.0
                for k in range(d):
                    s += F[i, k] * C[n, k, j]
                FC[i, j] = s
        for i in range(d):
            for j in range(m):
                s = 0.0
                for k in range(m):
                    s += FC[i, k] * Phi[j, k]
                C[n, i, j] = s


def pair_costs(
    x, P, z, R, gate_d2, bhattacharyya, t_app, o_app, app_weight, app_gate, pre_gate, dense
):  # pragma: no cover - compiled
    """Gate and score every (track, observation) pair, row-major.

    x (N, ≥3), P (N, ≥3, ≥3) the predicted tracks (leading position block read); z (M, 3),
    R (M, 3, 3) the observations; t_app (N, D), o_app (M, D) unit-sum descriptors (NaN
    rows: none), D = 0 for no appearance term. With ``pre_gate`` a pair whose squared
    separation exceeds gate_d2 · (tr Pᵢ + tr Rⱼ) is skipped (it cannot pass the gate).
    A pair passes when d² = δᵀ(Pᵢ + Rⱼ)⁻¹δ ≤ gate_d2 and H² ≤ app_gate; a pair whose
    summed covariance is not positive definite (det ≤ 0) has d² = inf. Cost: the
    Bhattacharyya distance ¼d² + ½ ln(det Tᵢⱼ / √(det Pᵢ det Rⱼ)) − (3/2) ln 2 (T = Pᵢ + Rⱼ)
    or d², plus app_weight · H², H² = max(1 − Σ √(aₖbₖ), 0) (0 when either has none).

    Returns (ti, oj, d2, cost) of the passing pairs, and the (N, M) cost matrix with
    ``BIG_COST`` for the others (if ``dense``; else (0, 0)).
    """
    N, M, D = x.shape[0], z.shape[0], t_app.shape[1]
    ti = np.empty(N * M, np.int64)
    oj = np.empty(N * M, np.int64)
    d2s = np.empty(N * M)
    costs = np.empty(N * M)
    full = np.full((N, M) if dense else (0, 0), BIG_COST)
    det_a = np.empty(N)
    det_b = np.empty(M)
    if bhattacharyya:
        for i in range(N):
            det_a[i] = max(_quad3(P[i, 0, 0], P[i, 1, 1], P[i, 2, 2], P[i, 0, 1], P[i, 0, 2],
                                  P[i, 1, 2], 0.0, 0.0, 0.0)[1], 1e-300)
        for j in range(M):
            det_b[j] = max(_quad3(R[j, 0, 0], R[j, 1, 1], R[j, 2, 2], R[j, 0, 1], R[j, 0, 2],
                                  R[j, 1, 2], 0.0, 0.0, 0.0)[1], 1e-300)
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
            d2, det_t = _quad3(a, b, c, d, e, f, y0, y1, y2)
            if det_t <= 0.0:
                d2, det_t = math.inf, 1.0
            if not d2 <= gate_d2:
                continue
            h2 = 0.0
            if D:
                s = 0.0
                for q in range(D):
                    s += math.sqrt(t_app[i, q] * o_app[j, q])
                h2 = 1.0 - s
                if not h2 > 0.0:  # negative from round-off, or NaN (a side without one)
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


def merged_blobs(
    pair_t, pair_o, track_idx, obs_idx, hit, confirmed, x, z, radius_m
):  # pragma: no cover - compiled
    """(owner rows, other rows, observations) of the gated pairs (other, observation)
    whose observation went to a confirmed owner while the other, confirmed, got nothing,
    with the other's prediction within ``radius_m`` horizontally."""
    G = pair_t.shape[0]
    owner = np.full(z.shape[0], -1, np.int64)
    for k in range(track_idx.shape[0]):
        owner[obs_idx[k]] = track_idx[k]
    own = np.empty(G, np.int64)
    other = np.empty(G, np.int64)
    obs = np.empty(G, np.int64)
    n = 0
    r2 = radius_m * radius_m
    for g in range(G):
        t, o = pair_t[g], pair_o[g]
        w = owner[o]
        if w < 0 or hit[t] or not confirmed[t] or not confirmed[w]:
            continue
        dx, dy = x[t, 0] - z[o, 0], x[t, 1] - z[o, 1]
        if dx * dx + dy * dy <= r2:
            own[n], other[n], obs[n] = w, t, o
            n += 1
    return own[:n], other[:n], obs[:n]


def update_rows(x, P, C, rows, obs, z, R, L, consider, floor_m2):  # pragma: no cover - compiled
    """Kalman-update rows ``rows`` of x (N, d), P (N, d, d) [and C (N, d, m)] in place
    with observations ``obs`` of z (K', 3), R (K', 3, 3) [and L (K', 3, m)].

    The gain is K = P_f Hᵀ S_f⁻¹, P_f = P − C Cᵀ, S_f = H P_f Hᵀ + R − L Lᵀ + floor
    (symmetrised), or, when S_f is not positive definite, the plain K = P Hᵀ (H P Hᵀ + R)⁻¹;
    then x⁺ = x + K y, C⁺ = (I − K H) C − K L and P⁺ = A − (A Hᵀ + V − K R) Kᵀ − K Vᵀ with
    A = (I − K H) P, V = (I − K H) C Lᵀ: the Joseph form of the consider update for any K
    (:func:`chasecam.tracking.kalman.consider_update_batch`). Without ``consider`` C and L
    are 0 and not read: the Kalman update in Joseph form, S floored by ``floor_m2``.
    """
    d = x.shape[1]
    m = C.shape[2] if consider else 0
    PfHt = np.empty((d, 3))
    Sinv = np.empty((3, 3))
    K = np.empty((d, 3))
    A = np.empty((d, d))
    G = np.empty((d, 3))  # A Hᵀ + V − K R
    V = np.empty((d, 3))
    Mx = np.empty((d, m))
    S = np.empty((3, 3))
    for k in range(rows.shape[0]):
        r, o = rows[k], obs[k]
        for i in range(d):
            for j in range(3):
                s = P[r, i, j]
                for q in range(m):
                    s -= C[r, i, q] * C[r, j, q]
                PfHt[i, j] = s
        for i in range(3):
            for j in range(3):
                s = PfHt[i, j] + R[o, i, j]
                for q in range(m):
                    s -= L[o, i, q] * L[o, j, q]
                S[i, j] = s + (floor_m2 if i == j else 0.0)
        a, b, c = S[0, 0], S[1, 1], S[2, 2]
        dd, e, f = 0.5 * (S[0, 1] + S[1, 0]), 0.5 * (S[0, 2] + S[2, 0]), 0.5 * (S[1, 2] + S[2, 1])
        det, F = _inv_sym3(a, b, c, dd, e, f, Sinv)
        if consider and not (a > 0.0 and F > 0.0 and det > 0.0):
            # P − C Cᵀ not a covariance (C kept through an unknown-correlation merge):
            # the plain Kalman gain; P⁺ stays exact
            for i in range(d):
                for j in range(3):
                    PfHt[i, j] = P[r, i, j]
            for i in range(3):
                for j in range(3):
                    S[i, j] = P[r, i, j] + R[o, i, j]
            a, b, c = S[0, 0], S[1, 1], S[2, 2]
            dd, e = 0.5 * (S[0, 1] + S[1, 0]), 0.5 * (S[0, 2] + S[2, 0])
            f = 0.5 * (S[1, 2] + S[2, 1])
            _inv_sym3(a, b, c, dd, e, f, Sinv)
        for i in range(d):
            for j in range(3):
                K[i, j] = (PfHt[i, 0] * Sinv[0, j] + PfHt[i, 1] * Sinv[1, j]
                           + PfHt[i, 2] * Sinv[2, j])
        y0, y1, y2 = z[o, 0] - x[r, 0], z[o, 1] - x[r, 1], z[o, 2] - x[r, 2]
        # A = (I − K H) P;  M = (I − K H) C;  C⁺ = M − K L
        for i in range(d):
            for j in range(d):
                A[i, j] = P[r, i, j] - (K[i, 0] * P[r, 0, j] + K[i, 1] * P[r, 1, j]
                                        + K[i, 2] * P[r, 2, j])
            for q in range(m):
                Mx[i, q] = C[r, i, q] - (K[i, 0] * C[r, 0, q] + K[i, 1] * C[r, 1, q]
                                         + K[i, 2] * C[r, 2, q])
        for i in range(d):
            x[r, i] += K[i, 0] * y0 + K[i, 1] * y1 + K[i, 2] * y2
            for j in range(3):
                s = 0.0
                for q in range(m):
                    s += Mx[i, q] * L[o, j, q]
                V[i, j] = s
                G[i, j] = A[i, j] + s - (K[i, 0] * R[o, 0, j] + K[i, 1] * R[o, 1, j]
                                         + K[i, 2] * R[o, 2, j])
            for q in range(m):
                C[r, i, q] = Mx[i, q] - (K[i, 0] * L[o, 0, q] + K[i, 1] * L[o, 1, q]
                                         + K[i, 2] * L[o, 2, q])
        # P⁺ = A − G Kᵀ − K Vᵀ, exactly symmetric
        for i in range(d):
            for j in range(d):
                A[i, j] -= (G[i, 0] * K[j, 0] + G[i, 1] * K[j, 1] + G[i, 2] * K[j, 2]
                            + K[i, 0] * V[j, 0] + K[i, 1] * V[j, 1] + K[i, 2] * V[j, 2])
        for i in range(d):
            for j in range(d):
                P[r, i, j] = 0.5 * (A[i, j] + A[j, i])


def bookkeep(
    hit, hist, steps, confirmed, last_update_s, ids, x, P, t_s, subject_id, max_coast_s,
    subject_max_coast_s, max_pos_var, window_mask, confirm_hits, confirm_window,
):  # pragma: no cover - compiled
    """In place: hit histories (M-of-N), step counts, confirmation. Returns (the rows
    that live on, how many of the dead went non-finite).

    A track is dead when not updated for longer than its coast limit (the subject's,
    ``subject_id`` ≥ 0, is ``subject_max_coast_s``), when a position variance is not
    ≤ ``max_pos_var`` (NaN included), when tentative after ``confirm_window`` steps
    without ``confirm_hits`` hits, or when its state or covariance is not finite.
    """
    N, d = x.shape
    keep = np.empty(N, np.int64)
    kept = 0
    broken = 0
    for n in range(N):
        h = ((hist[n] << np.uint64(1)) | np.uint64(hit[n])) & window_mask
        hist[n] = h
        steps[n] += 1
        bits = 0
        while h:
            h &= h - np.uint64(1)
            bits += 1
        if bits >= confirm_hits:
            confirmed[n] = True
        limit = subject_max_coast_s if ids[n] == subject_id else max_coast_s
        out = t_s - last_update_s[n] > limit
        for i in range(3):
            if not P[n, i, i] <= max_pos_var:
                out = True
        if not confirmed[n] and steps[n] >= confirm_window:
            out = True
        finite = True
        for i in range(d):
            if not math.isfinite(x[n, i]):
                finite = False
            for j in range(d):
                if not math.isfinite(P[n, i, j]):
                    finite = False
        if not finite:
            broken += 1
            out = True
        if not out:
            keep[kept] = n
            kept += 1
    return keep[:kept], broken


def merge_pairs(x, P, confirmed, updated, steps, merge_d2):  # pragma: no cover - compiled
    """(young rows, old rows) to fuse: each updated tentative track older than one step
    whose position is within χ² ``merge_d2`` (d² of the difference, covariance the sum)
    of its nearest updated confirmed track."""
    N = x.shape[0]
    young = np.empty(N, np.int64)
    old = np.empty(N, np.int64)
    k = 0
    for yi in range(N):
        if confirmed[yi] or not updated[yi] or steps[yi] <= 1:
            continue
        best, best_d2 = -1, math.inf
        for oi in range(N):
            if not (confirmed[oi] and updated[oi]):
                continue
            d2 = _quad3(
                P[yi, 0, 0] + P[oi, 0, 0], P[yi, 1, 1] + P[oi, 1, 1], P[yi, 2, 2] + P[oi, 2, 2],
                P[yi, 0, 1] + P[oi, 0, 1], P[yi, 0, 2] + P[oi, 0, 2], P[yi, 1, 2] + P[oi, 1, 2],
                x[yi, 0] - x[oi, 0], x[yi, 1] - x[oi, 1], x[yi, 2] - x[oi, 2],
            )[0]
            if best < 0 or d2 < best_d2:
                best, best_d2 = oi, d2
        if best >= 0 and best_d2 <= merge_d2:
            young[k], old[k] = yi, best
            k += 1
    return young[:k], old[:k]


def unclaimed(m, obs_idx, pair_t, pair_o, pair_d2, confirmed, birth_d2):  # pragma: no cover
    """Indices (ascending) of the ``m`` observations not assigned (``obs_idx``) and not
    within d² ≤ ``birth_d2`` of a confirmed track (the gated pairs pair_t/pair_o/pair_d2)."""
    free = np.ones(m, np.bool_)
    for k in range(obs_idx.shape[0]):
        free[obs_idx[k]] = False
    for g in range(pair_t.shape[0]):
        if confirmed[pair_t[g]] and pair_d2[g] <= birth_d2:
            free[pair_o[g]] = False
    out = np.empty(m, np.int64)
    n = 0
    for j in range(m):
        if free[j]:
            out[n] = j
            n += 1
    return out[:n]


def birth_rows(z, R, L, have_L, idx, cov0, m):  # pragma: no cover - compiled
    """(x (k, d), P (k, d, d), C (k, d, m)) of tracks started from observations ``idx``:
    position z, its covariance R in P's position block, the rest of P from ``cov0``
    (d, d); C's position rows −L (the estimate's error is −L β + …), else 0."""
    k, d = idx.shape[0], cov0.shape[0]
    x = np.zeros((k, d))
    P = np.empty((k, d, d))
    C = np.zeros((k, d, m))
    for n in range(k):
        j = idx[n]
        for a in range(d):
            for b in range(d):
                P[n, a, b] = cov0[a, b]
        for a in range(3):
            x[n, a] = z[j, a]
            for b in range(3):
                P[n, a, b] = R[j, a, b]
            if have_L:
                for q in range(m):
                    C[n, a, q] = -L[j, a, q]
    return x, P, C
