"""Covariance-intersection weight (Julier & Uhlmann 1997) for information matrices.

Covariance intersection fuses two estimates whose cross-correlation is unknown::

    A(ω) = ω A₁ + (1 − ω) A₂,    η(ω) = ω η₁ + (1 − ω) η₂,    ω ∈ [0, 1]

and is consistent for every possible correlation. ω is chosen to make the result as
tight as possible by a scalar criterion of its covariance A(ω)⁻¹:

- ``"det"``:   minimise log det A(ω)⁻¹ = −log det A(ω)  (volume of the ellipsoid)
- ``"trace"``: minimise trace A(ω)⁻¹                     (mean squared error)

Both are convex in ω, so a bounded scalar search finds the optimum. When A(ω) is
singular (inputs blind in a common direction) the criteria are evaluated on the range
of A₁ + A₂, the only subspace where the result has a covariance at all.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg

from chasecam.uncertainty._linalg import FloatArray, range_basis

Criterion = Literal["det", "trace"]


def covariance_intersection_weight(
    info_a: FloatArray, info_b: FloatArray, criterion: Criterion = "det"
) -> float:
    """Return ω ∈ [0, 1] minimising the chosen criterion of (ω A₁ + (1 − ω) A₂)⁻¹.

    Parameters
    ----------
    info_a, info_b : (k, k) symmetric PSD information matrices.
    criterion : ``"det"`` or ``"trace"``.

    Returns
    -------
    float
        The weight ω on ``info_a``; 0.5 if neither carries any information.
    """
    if criterion not in ("det", "trace"):
        raise ValueError(f"criterion must be 'det' or 'trace'; got {criterion!r}")
    basis = range_basis(info_a + info_b)
    if basis.shape[1] == 0:
        return 0.5
    # Restrict to the informative subspace U: A_r(ω) = Uᵀ A(ω) U is positive definite on (0, 1)
    a_r = basis.T @ info_a @ basis
    b_r = basis.T @ info_b @ basis
    eye = np.eye(basis.shape[1])

    def cost(w: float) -> float:
        mix = w * a_r + (1.0 - w) * b_r
        try:
            chol = np.linalg.cholesky(mix)
        except np.linalg.LinAlgError:
            return np.inf
        diag = np.diag(chol)
        if np.any(diag <= 1e-150):
            return np.inf
        if criterion == "det":
            # log det A(ω)⁻¹ = −2 Σ log Lᵢᵢ
            return float(-2.0 * np.sum(np.log(diag)))
        # trace A(ω)⁻¹
        return float(np.trace(scipy.linalg.cho_solve((chol, True), eye)))

    from scipy.optimize import minimize_scalar  # lazily: 0.3 s to import

    res = minimize_scalar(cost, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-7})
    # The optimum may sit on an end point (one input dominates in every direction).
    candidates = [(cost(0.0), 0.0), (cost(1.0), 1.0), (float(res.fun), float(res.x))]
    best = min(candidates, key=lambda c: c[0])
    return best[1]
