"""Closed-form determinant, inverse and quadratic form of stacked symmetric 3 × 3 matrices.

For the small batches of one tracker step, a handful of array operations on the six
distinct entries cost less than LAPACK's per-call overhead. With S = [[a, d, e],
[d, b, f], [e, f, c]] the cofactors are

    A = bc − f²,  B = ef − dc,  C = df − be,  D = ac − e²,  E = de − af,  F = ab − d²,

det S = aA + dB + eC, and S⁻¹ = [[A, B, C], [B, D, E], [C, E, F]] / det S.

All six cofactors of a stack come from one gather of the flattened matrices (row k of
``_GATHER`` lists the four factors of each cofactor: X = g₀g₁ − g₂g₃), so the work is
a fixed number of numpy calls whatever the stack's length. The upper triangle is read.
The Cholesky pivots of S are a, F/a and det/F, which :func:`pd_pivots_ok` checks
relative to the diagonal (a matrix singular to round-off is not positive definite).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# flattened index of S[i, j]: a 0, d 1, e 2, b 4, f 5, c 8
_GATHER = np.array(
    [
        [4, 2, 1, 0, 1, 0],  # first factors of A, B, C, D, E, F
        [8, 5, 5, 8, 2, 4],  # second factors
        [5, 1, 4, 2, 0, 1],  # subtracted products' first factors
        [5, 8, 2, 2, 5, 1],  # and second
    ]
).ravel()
_SYM9 = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])  # [A B C; B D E; C E F] from (A..F)
_Y1 = np.array([0, 0, 0, 1, 1, 2])  # y_i y_j for (A..F)'s positions (00 01 02 11 12 22)
_Y2 = np.array([0, 1, 2, 1, 2, 2])
_W = np.array([1.0, 2.0, 2.0, 1.0, 2.0, 1.0])  # off-diagonal terms appear twice


def cofactors6(S: FloatArray) -> tuple[FloatArray, FloatArray]:
    """((K, 6) cofactors [A, B, C, D, E, F], (K,) determinants) of S (K, 3, 3)."""
    s9 = S.reshape(-1, 9)
    g = s9.take(_GATHER, axis=1).reshape(-1, 4, 6)
    cof = g[:, 0] * g[:, 1]
    cof -= g[:, 2] * g[:, 3]
    det = np.einsum("ki,ki->k", s9[:, :3], cof[:, :3])  # aA + dB + eC
    return cof, det


def det3(S: FloatArray) -> FloatArray:
    """det S for symmetric S (..., 3, 3)."""
    return cofactors6(S)[1].reshape(S.shape[:-2])


def quad_from_cofactors(cof: FloatArray, det: FloatArray, y: FloatArray) -> FloatArray:
    """yᵀ S⁻¹ y (K,) from S's cofactors (K, 6) and determinants (K,), y (K, 3)."""
    return np.einsum("ki,ki->k", cof, y.take(_Y1, axis=1) * y.take(_Y2, axis=1) * _W) / det


def quad_det3(S: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(yᵀ S⁻¹ y, det S) for symmetric S (K, 3, 3) and y (K, 3)."""
    cof, det = cofactors6(S)
    return quad_from_cofactors(cof, det, y), det


def inv3(S: FloatArray) -> FloatArray:
    """S⁻¹ for symmetric positive-definite S (K, 3, 3)."""
    cof, det = cofactors6(S)
    return (cof.take(_SYM9, axis=1) / det[:, None]).reshape(S.shape)


def pd_pivots_ok(
    S: FloatArray, cof: FloatArray, det: FloatArray, rtol: float = 1e-12
) -> NDArray[np.bool_]:
    """(K,) True where the Cholesky pivots of S (K, 3, 3) exceed ``rtol`` × its diagonal.

    Pivots a, F/a, det/F; so: a > 0, F > rtol·a·b, det > rtol·c·F (cof, det from
    :func:`cofactors6`).
    """
    s9 = S.reshape(-1, 9)
    a, b, c, f6 = s9[:, 0], s9[:, 4], s9[:, 8], cof[:, 5]
    return (a > 0.0) & (f6 > rtol * a * b) & (det > rtol * c * f6)
