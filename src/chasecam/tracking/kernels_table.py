"""Compiled (numba) loops for the track table's stages (see :mod:`chasecam.tracking.kernels`,
whose :func:`~chasecam.tracking.kernels.compiled` gives them compiled).

- :func:`merged_blobs`: the probable merged blobs (:mod:`chasecam.tracking.merge`).
- :func:`update_rows`: the Kalman update of assigned rows, in place: the consider
  (Schmidt) form of :func:`chasecam.tracking.kalman.consider_update_batch`, or without
  common-mode terms, with or without the 1 mm² floor on S.
- :func:`bookkeep`: M-of-N histories, confirmation and the rows that live on.
- :func:`merge_pairs`: tentative tracks that duplicate an older one.
- :func:`unclaimed`, :func:`birth_rows`: the observations that start tracks, and the
  new tracks' states, covariances and cross-covariances.
"""

from __future__ import annotations

import math

import numpy as np

from chasecam.tracking.kernels import sym3_inv, sym3_quad  # compiled by kernels.compiled()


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
    (symmetrised), or the plain K = P Hᵀ (H P Hᵀ + R)⁻¹ when S_f is not positive
    definite, or when the bias-blind gain would leave the track less certain than before
    (trace P⁺ > trace P): where the track's bias-free error and the observation's
    independent noise both vanish along one direction (a ray's own direction, which only
    the common-mode height constrains), S_f is floor-small there and K amplifies whatever
    P − C Cᵀ couples to it (ski-crossing seed 4: position σ 3.5 → 22.8 m in one update,
    and the subject's track deleted); the plain gain's P⁺ is below P there. Then
    x⁺ = x + K y, C⁺ = (I − K H) C − K L and P⁺ = A − (A Hᵀ + V − K R) Kᵀ − K Vᵀ with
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
        det, F = sym3_inv(a, b, c, dd, e, f, Sinv)
        plain = consider and not (a > 0.0 and F > 0.0 and det > 0.0)
        tr0 = 0.0
        for i in range(d):
            tr0 += P[r, i, i]
        for _attempt in range(2):
            if plain:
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
                sym3_inv(a, b, c, dd, e, f, Sinv)
            for i in range(d):
                for j in range(3):
                    K[i, j] = (
                        PfHt[i, 0] * Sinv[0, j] + PfHt[i, 1] * Sinv[1, j] + PfHt[i, 2] * Sinv[2, j]
                    )
            # A = (I − K H) P;  M = (I − K H) C;  V = M Lᵀ;  G = A Hᵀ + V − K R
            for i in range(d):
                for j in range(d):
                    A[i, j] = P[r, i, j] - (
                        K[i, 0] * P[r, 0, j] + K[i, 1] * P[r, 1, j] + K[i, 2] * P[r, 2, j]
                    )
                for q in range(m):
                    Mx[i, q] = C[r, i, q] - (
                        K[i, 0] * C[r, 0, q] + K[i, 1] * C[r, 1, q] + K[i, 2] * C[r, 2, q]
                    )
            for i in range(d):
                for j in range(3):
                    s = 0.0
                    for q in range(m):
                        s += Mx[i, q] * L[o, j, q]
                    V[i, j] = s
                    G[i, j] = (
                        A[i, j]
                        + s
                        - (K[i, 0] * R[o, 0, j] + K[i, 1] * R[o, 1, j] + K[i, 2] * R[o, 2, j])
                    )
            # P⁺ = A − G Kᵀ − K Vᵀ (into A; symmetrised when written)
            for i in range(d):
                for j in range(d):
                    A[i, j] -= (
                        G[i, 0] * K[j, 0]
                        + G[i, 1] * K[j, 1]
                        + G[i, 2] * K[j, 2]
                        + K[i, 0] * V[j, 0]
                        + K[i, 1] * V[j, 1]
                        + K[i, 2] * V[j, 2]
                    )
            tr = 0.0
            for i in range(d):
                tr += A[i, i]
            if plain or not consider or tr <= tr0:
                break
            plain = True  # the bias-blind gain amplified: once more with the plain one
        y0, y1, y2 = z[o, 0] - x[r, 0], z[o, 1] - x[r, 1], z[o, 2] - x[r, 2]
        for i in range(d):
            x[r, i] += K[i, 0] * y0 + K[i, 1] * y1 + K[i, 2] * y2
            for q in range(m):
                C[r, i, q] = Mx[i, q] - (
                    K[i, 0] * L[o, 0, q] + K[i, 1] * L[o, 1, q] + K[i, 2] * L[o, 2, q]
                )
        for i in range(d):
            for j in range(d):
                P[r, i, j] = 0.5 * (A[i, j] + A[j, i])


def bookkeep(
    hit,
    hist,
    steps,
    confirmed,
    last_update_s,
    ids,
    x,
    P,
    t_s,
    subject_id,
    max_coast_s,
    subject_max_coast_s,
    max_pos_var,
    window_mask,
    confirm_hits,
    confirm_window,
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
            d2 = sym3_quad(
                P[yi, 0, 0] + P[oi, 0, 0],
                P[yi, 1, 1] + P[oi, 1, 1],
                P[yi, 2, 2] + P[oi, 2, 2],
                P[yi, 0, 1] + P[oi, 0, 1],
                P[yi, 0, 2] + P[oi, 0, 2],
                P[yi, 1, 2] + P[oi, 1, 2],
                x[yi, 0] - x[oi, 0],
                x[yi, 1] - x[oi, 1],
                x[yi, 2] - x[oi, 2],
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
