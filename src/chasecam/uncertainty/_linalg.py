"""Input checking and eigen-based linear algebra shared by the uncertainty modules.

Everything here either validates an array (and says what is wrong with it in a
``ValueError``) or does a symmetric eigendecomposition with an explicit tolerance,
so that no caller ever inverts a matrix without first knowing its rank.
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Float arrays in and out (float64 at run time; numpy's stubs widen some results).
FloatArray = NDArray[np.floating[Any]]

#: Eigenvalues below ``RTOL_RANK * max|eigenvalue|`` count as zero (no information).
RTOL_RANK: Final = 1e-10
#: Relative asymmetry ``max|A - Aᵀ| / max|A|`` accepted (and then symmetrised away).
RTOL_SYMMETRY: Final = 1e-8
#: A PSD matrix may have eigenvalues down to ``-RTOL_PSD * max|eigenvalue|``.
RTOL_PSD: Final = 1e-9


def as_vector(value: ArrayLike, name: str, dim: int | None = None) -> FloatArray:
    """Return ``value`` as a finite float vector, shape (dim,).

    Raises
    ------
    ValueError
        If it is not 1-D, has the wrong length, or holds NaN/inf.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a vector, shape (k,); got shape {arr.shape}")
    if dim is not None and arr.shape[0] != dim:
        raise ValueError(f"{name} must have length {dim}; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf: {arr}")
    return arr


def as_matrix(value: ArrayLike, name: str, shape: tuple[int | None, int | None]) -> FloatArray:
    """Return ``value`` as a finite 2-D float array of the given shape (None = any)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix; got shape {arr.shape}")
    for axis, want in enumerate(shape):
        if want is not None and arr.shape[axis] != want:
            raise ValueError(f"{name} must have shape {_fmt_shape(shape)}; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def as_symmetric(value: ArrayLike, name: str, dim: int | None = None) -> FloatArray:
    """Return ``value`` as a finite symmetric (dim × dim) matrix, exactly symmetrised.

    Raises
    ------
    ValueError
        If it is not square, not finite, or asymmetric beyond ``RTOL_SYMMETRY``.
    """
    arr = as_matrix(value, name, (dim, dim))
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be square; got shape {arr.shape}")
    scale = float(np.max(np.abs(arr))) if arr.size else 0.0
    asym = float(np.max(np.abs(arr - arr.T))) if arr.size else 0.0
    if asym > RTOL_SYMMETRY * max(scale, 1e-300):
        raise ValueError(
            f"{name} is not symmetric: max|M - Mᵀ| = {asym:.3g} (max|M| = {scale:.3g})"
        )
    return 0.5 * (arr + arr.T)


def check_psd(sym: FloatArray, name: str) -> tuple[FloatArray, FloatArray]:
    """Check a symmetric matrix is positive semi-definite; return ``eigh`` (ascending)."""
    eig, vec = np.linalg.eigh(sym)
    top = float(np.max(np.abs(eig))) if eig.size else 0.0
    if eig.size and eig[0] < -RTOL_PSD * top:
        raise ValueError(
            f"{name} is not positive semi-definite: smallest eigenvalue {eig[0]:.3g} "
            f"(largest |eigenvalue| {top:.3g}); an indefinite form is a BearingCone, not a Gaussian"
        )
    return eig, vec


def rank_tol(eigvals: FloatArray, rtol: float = RTOL_RANK) -> float:
    """Absolute threshold below which eigenvalues are treated as zero."""
    top = float(np.max(np.abs(eigvals))) if eigvals.size else 0.0
    return rtol * top


def psd_pinv_eig(sym: FloatArray, tol: float | None = None) -> tuple[FloatArray, int]:
    """Moore–Penrose pseudo-inverse of a symmetric PSD matrix by eigendecomposition.

    Parameters
    ----------
    sym : (k, k) symmetric PSD matrix.
    tol : eigenvalues ``<= tol`` are treated as exactly zero; default ``RTOL_RANK·max|λ|``.

    Returns
    -------
    pinv : (k, k) pseudo-inverse (symmetric).
    rank : number of eigenvalues kept.
    """
    eig, vec = np.linalg.eigh(sym)
    thresh = rank_tol(eig) if tol is None else tol
    keep = eig > thresh
    if not np.any(keep):
        return np.zeros_like(sym), 0
    v = vec[:, keep]
    pinv = (v / eig[keep]) @ v.T
    return 0.5 * (pinv + pinv.T), int(np.count_nonzero(keep))


def range_basis(sym: FloatArray, tol: float | None = None) -> FloatArray:
    """Orthonormal basis (k, r) of the range (column space) of a symmetric PSD matrix."""
    eig, vec = np.linalg.eigh(sym)
    thresh = rank_tol(eig) if tol is None else tol
    return vec[:, eig > thresh]


def symmetrise(m: FloatArray) -> FloatArray:
    """Return ``(M + Mᵀ)/2`` (removes round-off asymmetry; never hides a real one)."""
    return 0.5 * (m + m.T)


def _fmt_shape(shape: tuple[int | None, int | None]) -> str:
    return "(" + ", ".join("k" if s is None else str(s) for s in shape) + ")"
