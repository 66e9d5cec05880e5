"""Unscented transform: push a proper Gaussian through a non-linear function.

For errors too large for a Jacobian (a gimbal angle of a few degrees feeding a long
ray, a heading through a trigonometric function) the unscented transform (Julier &
Uhlmann 1997) propagates 2k + 1 deterministic sigma points instead::

    λ   = α² (k + κ) − k
    χ₀  = μ,   χ±ᵢ = μ ± √(k + λ) Lᵢ          (L Lᵀ = Σ, Lᵢ its i-th column)
    W₀ᵐ = λ / (k + λ),   W₀ᶜ = W₀ᵐ + 1 − α² + β,   Wᵢᵐ = Wᵢᶜ = 1 / (2 (k + λ))
    ȳ   = Σ Wᵢᵐ f(χᵢ),   Σ_y = Σ Wᵢᶜ (f(χᵢ) − ȳ)(f(χᵢ) − ȳ)ᵀ + Q

It is exact for linear f and matches the second-order Taylor mean.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import FloatArray, as_symmetric, symmetrise
from chasecam.uncertainty.gaussian import InfoGaussian


def unscented_transform(
    estimate: InfoGaussian,
    fn: Callable[[FloatArray], ArrayLike],
    *,
    noise_cov: ArrayLike | None = None,
    alpha: float = 1.0,
    beta: float = 2.0,
    kappa: float | None = None,
) -> InfoGaussian:
    """Distribution of y = fn(x) + w for a proper x and independent w ~ N(0, noise_cov).

    Parameters
    ----------
    estimate : proper k-dimensional Gaussian of x.
    fn : maps one state (k,) to an output (m,).
    noise_cov : (m, m), optional, additive output noise Q.
    alpha, beta, kappa : sigma-point spread and weights; ``kappa`` defaults to
        max(3 − k, 0), Julier's choice for Gaussian inputs.

    Raises
    ------
    SingularInformationError
        If ``estimate`` is not proper.
    ValueError
        If fn returns non-finite values or the output covariance is degenerate
        (e.g. m > 2k without noise).
    """
    mean, cov = estimate.moments()
    k = estimate.dim
    kap = max(3.0 - k, 0.0) if kappa is None else float(kappa)
    if not (alpha > 0.0 and k + kap > 0.0):
        raise ValueError(f"need alpha > 0 and k + kappa > 0; got alpha={alpha}, kappa={kap}")
    # λ = α²(k + κ) − k
    lam = alpha**2 * (k + kap) - k
    # χ±ᵢ = μ ± √(k + λ) Lᵢ
    spread = np.sqrt(k + lam) * np.linalg.cholesky(cov)
    sigma = np.vstack([mean, mean + spread.T, mean - spread.T])
    # W₀ᵐ = λ/(k + λ), W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(k + λ))
    w_m = np.full(2 * k + 1, 0.5 / (k + lam))
    w_m[0] = lam / (k + lam)
    w_c = w_m.copy()
    w_c[0] += 1.0 - alpha**2 + beta
    outputs = np.array([np.atleast_1d(np.asarray(fn(x), dtype=np.float64)) for x in sigma])
    if outputs.ndim != 2 or not np.all(np.isfinite(outputs)):
        raise ValueError("fn must return a finite vector (m,) for every sigma point")
    # ȳ = Σ Wᵢᵐ f(χᵢ)
    y_mean = w_m @ outputs
    dev = outputs - y_mean
    # Σ_y = Σ Wᵢᶜ (f(χᵢ) − ȳ)(f(χᵢ) − ȳ)ᵀ + Q
    y_cov = symmetrise((dev * w_c[:, None]).T @ dev)
    if noise_cov is not None:
        y_cov = y_cov + as_symmetric(noise_cov, "noise_cov", outputs.shape[1])
    return InfoGaussian.from_mean_cov(y_mean, y_cov)
