"""Fusion of two estimates of the same object whose errors may be correlated.

When a young track turns out to duplicate an older one, or a re-identified track hands
its estimate to the subject's, the two estimates may share observations or
prior information in ways nobody tracked. Adding their information would then count it
twice and make the result over-confident; covariance intersection (Julier & Uhlmann
1997, via :meth:`chasecam.uncertainty.InfoGaussian.covariance_intersection`) is
consistent whatever the correlation: A = ωA₁ + (1 − ω)A₂, η = ωη₁ + (1 − ω)η₂.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from chasecam.uncertainty import InfoGaussian

FloatArray = NDArray[np.float64]


def ci_fuse(
    x1: FloatArray, P1: FloatArray, x2: FloatArray, P2: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Covariance-intersection fusion of (x1, P1) and (x2, P2); returns (x, P).

    If either covariance is unusable (not positive definite), the other estimate is
    returned unchanged rather than raising.
    """
    try:
        g1 = InfoGaussian.from_mean_cov(x1, P1)
        g2 = InfoGaussian.from_mean_cov(x2, P2)
        fused = g1.covariance_intersection(g2, "trace")
        P = fused.cov()
        return fused.mean(), 0.5 * (P + P.T)
    except (ValueError, np.linalg.LinAlgError):
        try:
            np.linalg.cholesky(P1)
            return x1, P1
        except np.linalg.LinAlgError:
            return x2, P2
