"""Closed-form determinant, inverse and quadratic form of stacked symmetric 3 × 3 matrices.

For the small batches of one tracker step, a dozen element-wise operations on the six
distinct entries cost less than LAPACK's per-call overhead. With S = [[a, d, e],
[d, b, f], [e, f, c]] the cofactors are

    A = bc − f²,  B = ef − dc,  C = df − be,  D = ac − e²,  E = de − af,  F = ab − d²,

det S = aA + dB + eC, and S⁻¹ = [[A, B, C], [B, D, E], [C, E, F]] / det S.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _entries(S: FloatArray) -> tuple[FloatArray, ...]:
    return S[..., 0, 0], S[..., 1, 1], S[..., 2, 2], S[..., 0, 1], S[..., 0, 2], S[..., 1, 2]


def cofactors(S: FloatArray) -> tuple[FloatArray, ...]:
    """(det, A, B, C, D, E, F) of symmetric S (..., 3, 3) (only the upper triangle is read)."""
    a, b, c, d, e, f = _entries(S)
    A = b * c - f * f
    B = e * f - d * c
    C = d * f - b * e
    D = a * c - e * e
    E = d * e - a * f
    F = a * b - d * d
    return a * A + d * B + e * C, A, B, C, D, E, F


def det3(S: FloatArray) -> FloatArray:
    """det S for symmetric S (..., 3, 3)."""
    a, b, c, d, e, f = _entries(S)
    return a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)


def quad_det3(S: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(yᵀ S⁻¹ y, det S) for symmetric S (K, 3, 3) and y (K, 3)."""
    det, A, B, C, D, E, F = cofactors(S)
    y0, y1, y2 = y[:, 0], y[:, 1], y[:, 2]
    num = A * y0 * y0 + D * y1 * y1 + F * y2 * y2 + 2.0 * (B * y0 * y1 + C * y0 * y2 + E * y1 * y2)
    return num / det, det


def inv3(S: FloatArray) -> FloatArray:
    """S⁻¹ for symmetric positive-definite S (K, 3, 3)."""
    det, A, B, C, D, E, F = cofactors(S)
    out = np.empty_like(S)
    out[:, 0, 0], out[:, 1, 1], out[:, 2, 2] = A / det, D / det, F / det
    out[:, 0, 1] = out[:, 1, 0] = B / det
    out[:, 0, 2] = out[:, 2, 0] = C / det
    out[:, 1, 2] = out[:, 2, 1] = E / det
    return out
