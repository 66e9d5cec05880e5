"""The Kalman measurement update, single and batched, for position measurements.

Measurement z = H x + v, v ~ N(0, R), H = [I₃ 0] picks the position. The batched form
updates K tracks with K measurements at once; each line sits under its equation. The
covariance update is Joseph's form, which stays symmetric positive-definite in floating
point (filterpy's ``KalmanFilter.update`` uses the same form, so the two agree to 1e-9).
:func:`consider_update_batch` is the Schmidt (consider) form for measurements whose
errors are partly shared from frame to frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from chasecam.tracking.sym3 import cofactors6, inv3

FloatArray = NDArray[np.float64]
H_POS = np.hstack([np.eye(3), np.zeros((3, 3))])
_S_FLOOR_M2 = 1e-6 * np.eye(3)
_SYM9 = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])  # [A B C; B D E; C E F] from cofactors6


def kalman_update(
    x: FloatArray, P: FloatArray, z: FloatArray, R: FloatArray, H: FloatArray = H_POS
) -> tuple[FloatArray, FloatArray, float]:
    """Kalman update with measurement z = H x + noise(R); returns (x⁺, P⁺, Mahalanobis²)."""
    # y = z − H x
    y = z - H @ x
    # S = H P Hᵀ + R
    S = H @ P @ H.T + R
    # K = P Hᵀ S⁻¹   (solve, not invert)
    K = np.linalg.solve(S, H @ P).T
    # x⁺ = x + K y
    x_new = x + K @ y
    # P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ   (Joseph form)
    IKH = np.eye(len(x)) - K @ H
    P_new = IKH @ P @ IKH.T + K @ R @ K.T
    d2 = float(y @ np.linalg.solve(S, y))
    return x_new, 0.5 * (P_new + P_new.T), d2


def kalman_update_batch(
    x: FloatArray, P: FloatArray, z: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Update K tracks with one position measurement each.

    Parameters
    ----------
    x : (K, d) states;  P : (K, d, d) covariances.
    z : (K, 3) measured positions, m;  R : (K, 3, 3) their covariances, m².

    Returns
    -------
    (x⁺ (K, d), P⁺ (K, d, d)).
    """
    d = x.shape[1]
    PHt = P[:, :, :3]  # P Hᵀ, (K, d, 3)
    # y = z − H x
    y = z - x[:, :3]
    # S = H P Hᵀ + R
    S = P[:, :3, :3] + R
    # K = P Hᵀ S⁻¹
    K = PHt @ inv3(S)
    # x⁺ = x + K y
    x_new = x + np.einsum("kij,kj->ki", K, y)
    # P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ
    IKH = np.broadcast_to(np.eye(d), P.shape).copy()
    IKH[:, :, :3] -= K
    KT = K.swapaxes(1, 2)
    P_new = IKH @ P @ IKH.swapaxes(1, 2) + K @ R @ KT
    return x_new, 0.5 * (P_new + P_new.swapaxes(1, 2))


def consider_update_batch(
    x: FloatArray, P: FloatArray, C: FloatArray, z: FloatArray, R: FloatArray, L: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Consider (Schmidt-type) update of K tracks with one position measurement each.

    The measurement is z = H x + L β + v: v ~ N(0, R − L Lᵀ) independent from frame to
    frame, β ~ N(0, I) the common-mode sources (vehicle position, camera attitude, target
    height; ``msgs.core.COMMON_SOURCES``), correlated from frame to frame. β is not
    estimated (the target's own observations cannot tell it from the target's position)
    but *considered*: the filter carries the cross-covariance C = E[e βᵀ] of its error
    e = x − x̂ with β, and P is the covariance of the whole error, bias included, so it
    no longer shrinks with every frame that repeats the same bias.

    The gain is the bias-blind one, K = P_f Hᵀ (H P_f Hᵀ + R_ind)⁻¹ with P_f = P − C Cᵀ
    (the error not explained by β) and R_ind = R − L Lᵀ: it filters the independent noise
    and passes the bias through, never inferring β from frame-to-frame changes of L
    (Schmidt's optimal gain does, and amplifies unmodelled jumps; docs/uncertainty.md).
    The covariance update below is exact for any gain, so P and C stay honest. With
    L = 0 and C = 0 this is :func:`kalman_update_batch`.

    Parameters
    ----------
    x : (K, d) states;  P : (K, d, d) their error covariances;  C : (K, d, m) cross-covariances.
    z : (K, 3) measured positions, m;  R : (K, 3, 3) their *total* covariances, m².
    L : (K, 3, m) common-mode factors, m per unit source.

    Returns
    -------
    (x⁺ (K, d), P⁺ (K, d, d), C⁺ (K, d, m)).
    """
    if len(x) == 1:  # the usual frame: the same equations on 2-D arrays (less overhead)
        return _consider_update_one(x[0], P[0], C[0], z[0], R[0], L[0])
    m = C.shape[2]
    HC = C[:, :3, :]  # H C, (K, 3, m)
    # y = z − H x = H e + L β + v
    y = z - x[:, :3]
    # P_f Hᵀ = (P − C Cᵀ) Hᵀ;  S_f = H P_f Hᵀ + R − L Lᵀ (+ 1 mm² so it is never singular)
    PfHt = P[:, :, :3] - C @ HC.swapaxes(1, 2)
    S_f = PfHt[:, :3, :] + R - L @ L.swapaxes(1, 2) + _S_FLOOR_M2
    # S_f⁻¹ from the cofactors of its symmetric part, which also say whether it is PD
    cof, det = cofactors6(0.5 * (S_f + S_f.swapaxes(1, 2)))
    bad = ~_pd_cof(S_f, cof, det)
    if bad.any():  # P − C Cᵀ not a covariance (C kept through an unknown-correlation merge):
        PfHt[bad] = P[bad][:, :, :3]  # that track takes the plain Kalman gain; P⁺ stays exact
        S_f[bad] = P[bad][:, :3, :3] + R[bad]
        cof, det = cofactors6(0.5 * (S_f + S_f.swapaxes(1, 2)))
    # K = P_f Hᵀ S_f⁻¹
    K = PfHt @ (cof.take(_SYM9, axis=1) / det[:, None]).reshape(-1, 3, 3)
    KT = K.swapaxes(1, 2)
    # K times [H C | L | H P | R | y] in one product
    KG = K @ np.concatenate([HC, L, P[:, :3, :], R, y[:, :, None]], axis=2)
    # x⁺ = x + K y
    x_new = x + KG[:, :, -1]
    # e⁺ = (I − K H) e − K L β − K v:  C⁺ = M − N,  M = (I − K H) C,  N = K L
    M = C - KG[:, :, :m]
    N = KG[:, :, m : 2 * m]
    # P⁺ = (I−KH) P (I−KH)ᵀ − M Nᵀ − N Mᵀ + K R Kᵀ  (Joseph form, any K). With A = (I−KH) P
    # and V = M Lᵀ:  (I−KH) P (I−KH)ᵀ = A − (A Hᵀ) Kᵀ,  M Nᵀ = V Kᵀ, so
    # P⁺ = A − (A Hᵀ + V − K R) Kᵀ − K Vᵀ
    A = P - KG[:, :, 2 * m : 2 * m + P.shape[2]]
    V = M @ L.swapaxes(1, 2)
    KR = KG[:, :, 2 * m + P.shape[2] : -1]
    P_new = A - (A[:, :, :3] + V - KR) @ KT - K @ V.swapaxes(1, 2)
    return x_new, 0.5 * (P_new + P_new.swapaxes(1, 2)), M - N


def floored_update_batch(
    x: FloatArray, P: FloatArray, z: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`consider_update_batch` for tracks and measurements without common-mode
    parts (C = 0, L = 0, so C stays 0): the Kalman update with the 1 mm² floor on S.

    Shapes as :func:`kalman_update_batch`; R exactly symmetric (the tracker's input
    check makes it so). S = H P Hᵀ + R + floor is PD whenever P is PSD, so the
    fallback gain of :func:`consider_update_batch` never applies.
    """
    if len(x) == 1:
        one = _consider_update_one(x[0], P[0], None, z[0], R[0], None)
        return one[0], one[1]
    y = z - x[:, :3]
    PHt = P[:, :, :3]
    cof, det = cofactors6(P[:, :3, :3] + R + _S_FLOOR_M2)
    # K = P Hᵀ S⁻¹
    K = PHt @ (cof.take(_SYM9, axis=1) / det[:, None]).reshape(-1, 3, 3)
    d = P.shape[2]
    KG = K @ np.concatenate([P[:, :3, :], R, y[:, :, None]], axis=2)  # K [H P | R | y]
    # x⁺ = x + K y
    x_new = x + KG[:, :, -1]
    # P⁺ = (I−KH) P (I−KH)ᵀ + K R Kᵀ = A − (A Hᵀ − K R) Kᵀ,  A = (I−KH) P
    A = P - KG[:, :, :d]
    P_new = A - (A[:, :, :3] - KG[:, :, d : d + 3]) @ K.swapaxes(1, 2)
    return x_new, 0.5 * (P_new + P_new.swapaxes(1, 2))


def _consider_update_one(
    x: FloatArray,
    P: FloatArray,
    C: FloatArray | None,
    z: FloatArray,
    R: FloatArray,
    L: FloatArray | None,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """:func:`consider_update_batch` for one track (x (d,), P (d, d), C (d, m), z (3,),
    R (3, 3), L (3, m)); returns the stacked (1, ...) results. Same equations; ``.dot``
    rather than ``@``, which costs three times as much on arrays this small. C and L
    None: both zero (:func:`floored_update_batch`), their terms skipped; C⁺ None."""
    y = z - x[:3]
    if C is None or L is None:
        PfHt = P[:, :3]
        S_f = P[:3, :3] + R + _S_FLOOR_M2
    else:
        PfHt = P[:, :3] - C.dot(C[:3].T)
        S_f = PfHt[:3] + R - L.dot(L.T) + _S_FLOOR_M2
    (a, d01, d02), (d10, b, f12), (d20, f21, c) = S_f.tolist()
    if not (a > 0 and a * b - d01 * d01 > 0 and _det3_upper(a, b, c, d01, d02, f12) > 0):
        PfHt = P[:, :3]  # P − C Cᵀ not a covariance: the plain Kalman gain, as the batch
        (a, d01, d02), (d10, b, f12), (d20, f21, c) = (P[:3, :3] + R).tolist()
    # S = (S_f + S_fᵀ)/2 entry by entry, then its closed-form inverse (sym3's cofactors)
    d_, e, f = 0.5 * (d01 + d10), 0.5 * (d02 + d20), 0.5 * (f12 + f21)
    A, B, Cc = b * c - f * f, e * f - d_ * c, d_ * f - b * e
    D, E, F = a * c - e * e, d_ * e - a * f, a * b - d_ * d_
    det = a * A + d_ * B + e * Cc
    A, B, Cc, D, E, F = A / det, B / det, Cc / det, D / det, E / det, F / det
    K = PfHt.dot(np.array([[A, B, Cc], [B, D, E], [Cc, E, F]]))
    x_new = x + K.dot(y)
    IKH = _eye(len(x))
    IKH[:, :3] -= K
    if C is None or L is None:
        P_new = IKH.dot(P).dot(IKH.T) + K.dot(R).dot(K.T)
        return x_new[None], (0.5 * (P_new + P_new.T))[None], None
    # M = (I − K H) C, N = K L: C⁺ = M − N and (I−KH) C Lᵀ Kᵀ = M Nᵀ
    M = IKH.dot(C)
    N = K.dot(L)
    X = M.dot(N.T)
    P_new = IKH.dot(P).dot(IKH.T) - X - X.T + K.dot(R).dot(K.T)
    return x_new[None], (0.5 * (P_new + P_new.T))[None], (M - N)[None]


_EYES = {6: np.eye(6), 9: np.eye(9)}


def _eye(d: int) -> FloatArray:
    """A fresh d × d identity (a copy of a kept one: cheaper than ``np.eye``)."""
    got = _EYES.get(d)
    return np.eye(d) if got is None else got.copy()


def _det3_upper(a: float, b: float, c: float, d: float, e: float, f: float) -> float:
    """det of [[a, d, e], [d, b, f], [e, f, c]] as :func:`chasecam.tracking.sym3.det3`."""
    return a * (b * c - f * f) + d * (e * f - d * c) + e * (d * f - b * e)


def _pd_cof(S: FloatArray, cof: FloatArray, det: FloatArray) -> NDArray[np.bool_]:
    """Positive definiteness of symmetric S (K, 3, 3) by Sylvester's leading minors
    (a, ab − d² = cofactor F, det), from :func:`cofactors6` of S."""
    return (S[:, 0, 0] > 0) & (cof[:, 5] > 0) & (det > 0)
