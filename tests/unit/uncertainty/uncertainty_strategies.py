"""Hypothesis strategies and small helpers shared by the uncertainty tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from chasecam.uncertainty import InfoGaussian

FINITE = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
MEAN_ELEMENT = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)


@st.composite
def orthonormal(draw: st.DrawFn, k: int) -> np.ndarray:
    """A k×k orthogonal matrix from the QR factor of a drawn matrix."""
    x = draw(arrays(np.float64, (k, k), elements=FINITE))
    q, _ = np.linalg.qr(x + 1e-3 * np.eye(k))
    return q


@st.composite
def rotation(draw: st.DrawFn, k: int) -> np.ndarray:
    """A k×k rotation (det +1)."""
    q = draw(orthonormal(k))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@st.composite
def psd(draw: st.DrawFn, k: int, rank: int | None = None, lo: float = 1e-2, hi: float = 1e2):
    """A k×k PSD matrix of the given rank, eigenvalues log-uniform in [lo, hi]."""
    r = k if rank is None else rank
    q = draw(orthonormal(k))
    logeig = draw(arrays(np.float64, (r,), elements=st.floats(np.log(lo), np.log(hi))))
    v = q[:, :r]
    m = (v * np.exp(logeig)) @ v.T
    return 0.5 * (m + m.T)


@st.composite
def mean_vector(draw: st.DrawFn, k: int) -> np.ndarray:
    return draw(arrays(np.float64, (k,), elements=MEAN_ELEMENT))


@st.composite
def proper_gaussian(draw: st.DrawFn, k: int) -> InfoGaussian:
    return InfoGaussian.from_mean_cov(draw(mean_vector(k)), draw(psd(k)))


@st.composite
def singular_gaussian(draw: st.DrawFn, k: int, rank: int) -> InfoGaussian:
    return InfoGaussian.from_mean_info(draw(mean_vector(k)), draw(psd(k, rank)))


def rel_frobenius(actual: np.ndarray, expected: np.ndarray) -> float:
    """‖actual − expected‖_F / ‖expected‖_F."""
    return float(np.linalg.norm(actual - expected) / np.linalg.norm(expected))


def ray(origin: np.ndarray, direction: np.ndarray, sigma_m: float) -> InfoGaussian:
    """Rank-2 3-D estimate: somewhere on the line origin + s·direction, σ transverse."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return InfoGaussian.from_mean_info(origin, (np.eye(3) - np.outer(d, d)) / sigma_m**2)
