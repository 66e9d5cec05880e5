"""Fusion of two estimates of the same object whose errors may be correlated.

When a young track turns out to duplicate an older one, or a re-identified track hands
its estimate to the subject's, the two estimates may share observations or
prior information in ways nobody tracked. Adding their information would then count it
twice and make the result over-confident; covariance intersection (Julier & Uhlmann
1997; ω from :func:`chasecam.uncertainty.covariance_intersection_weight`) is
consistent whatever the correlation: A = ωA₁ + (1 − ω)A₂, η = ωη₁ + (1 − ω)η₂.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from chasecam.uncertainty import covariance_intersection_weight

FloatArray = NDArray[np.float64]


def ci_fuse_consider(
    x1: FloatArray,
    P1: FloatArray,
    C1: FloatArray,
    x2: FloatArray,
    P2: FloatArray,
    C2: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Covariance intersection of (x1, P1) and (x2, P2) for tracks that also carry
    cross-covariances C with the observations' common-mode sources; returns (x, P, C).

    The fused estimate is x = P (ω A₁ x₁ + (1 − ω) A₂ x₂), A = P⁻¹ = ω A₁ + (1 − ω) A₂, so
    its error is the same combination of the two errors and C = P (ω A₁ C₁ + (1 − ω) A₂ C₂)
    exactly. P bounds the error covariance whatever the correlation, and the true error
    covariance is at least C Cᵀ, so P − C Cᵀ stays positive semi-definite. Unusable
    inputs return the first estimate unchanged.
    """
    try:
        A1, A2 = np.linalg.inv(P1), np.linalg.inv(P2)
        w = covariance_intersection_weight(0.5 * (A1 + A1.T), 0.5 * (A2 + A2.T), "trace")
        A = w * A1 + (1.0 - w) * A2
        P = np.linalg.inv(A)
        x = P @ (w * A1 @ x1 + (1.0 - w) * A2 @ x2)
        C = P @ (w * A1 @ C1 + (1.0 - w) * A2 @ C2)
    except (ValueError, np.linalg.LinAlgError):
        return x1, P1, C1
    if not (np.isfinite(x).all() and np.isfinite(P).all() and np.isfinite(C).all()):
        return x1, P1, C1
    return x, 0.5 * (P + P.T), C
