"""The Kalman measurement update, single and batched, for position measurements.

Measurement z = H x + v, v ~ N(0, R), H = [I₃ 0] picks the position. The single form
is numpy, each line under its equation; the batched forms update K tracks with K
measurements at once in one compiled loop (:func:`chasecam.tracking.kernels.update_rows`,
which the tracker calls in place on its table's rows). The covariance update is
Joseph's form, which stays symmetric positive-definite in floating point (filterpy's
``KalmanFilter.update`` uses the same form, so the two agree to 1e-9).
:func:`consider_update_batch` is the Schmidt (consider) form for measurements whose
errors are partly shared from frame to frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from chasecam.tracking import kernels
from chasecam.tracking.kernels import FLOOR_M2

FloatArray = NDArray[np.float64]
H_POS = np.hstack([np.eye(3), np.zeros((3, 3))])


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
    (x⁺ (K, d), P⁺ (K, d, d)): with y = z − H x, S = H P Hᵀ + R, K = P Hᵀ S⁻¹,
    x⁺ = x + K y and P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ (Joseph form; compiled,
    :func:`chasecam.tracking.kernels.update_rows`).
    """
    x, P = _own(x), _own(P)
    kernels.compiled().update_rows(
        x, P, _NO_C, _rows(len(x)), _rows(len(x)), _c64(z), _c64(R), _NO_L, False, 0.0
    )
    return x, P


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
    (the error not explained by β) and R_ind = R − L Lᵀ (+ 1 mm² so it is never
    singular): it filters the independent noise and passes the bias through, never
    inferring β from frame-to-frame changes of L (Schmidt's optimal gain does, and
    amplifies unmodelled jumps; docs/uncertainty.md). Where P − C Cᵀ is not a covariance
    (C kept through an unknown-correlation merge) the track takes the plain Kalman gain.
    The covariance update is exact for any gain, so P and C stay honest: with
    e⁺ = (I − K H) e − K L β − K v, C⁺ = (I − K H) C − K L and
    P⁺ = (I−KH) P (I−KH)ᵀ − M Nᵀ − N Mᵀ + K R Kᵀ, M = (I − K H) C, N = K L (Joseph form;
    compiled, :func:`chasecam.tracking.kernels.update_rows`). With L = 0 and C = 0 this
    is :func:`kalman_update_batch` with the floor.

    Parameters
    ----------
    x : (K, d) states;  P : (K, d, d) their error covariances;  C : (K, d, m) cross-covariances.
    z : (K, 3) measured positions, m;  R : (K, 3, 3) their *total* covariances, m².
    L : (K, 3, m) common-mode factors, m per unit source.

    Returns
    -------
    (x⁺ (K, d), P⁺ (K, d, d), C⁺ (K, d, m)).
    """
    x, P, C = _own(x), _own(P), _own(C)
    kernels.compiled().update_rows(
        x, P, C, _rows(len(x)), _rows(len(x)), _c64(z), _c64(R), _c64(L), True, FLOOR_M2
    )
    return x, P, C


def floored_update_batch(
    x: FloatArray, P: FloatArray, z: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`consider_update_batch` for tracks and measurements without common-mode
    parts (C = 0, L = 0, so C stays 0): the Kalman update with the 1 mm² floor on S.

    Shapes as :func:`kalman_update_batch`. S = H P Hᵀ + R + floor is PD whenever P is
    PSD, so the fallback gain of :func:`consider_update_batch` never applies.
    """
    x, P = _own(x), _own(P)
    kernels.compiled().update_rows(
        x, P, _NO_C, _rows(len(x)), _rows(len(x)), _c64(z), _c64(R), _NO_L, False, FLOOR_M2
    )
    return x, P


_NO_C = np.zeros((0, 0, 0))
_NO_L = np.zeros((0, 3, 0))


def _rows(k: int) -> NDArray[np.int64]:
    return np.arange(k, dtype=np.int64)


def _own(a: FloatArray) -> FloatArray:
    """A fresh C-contiguous float64 copy (the kernels update in place)."""
    return np.array(a, dtype=np.float64, order="C")


def _c64(a: FloatArray) -> FloatArray:
    return np.ascontiguousarray(a, dtype=np.float64)
