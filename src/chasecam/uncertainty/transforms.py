"""Linear maps, vector sums, marginals and conditionals of information-form Gaussians.

The implementations behind :class:`~chasecam.uncertainty.gaussian.InfoGaussian`'s
``linear_map``, ``rotate``, ``scale``, ``vector_sum``, ``marginal`` and
``conditional`` (whose docstrings give the maths), plus :func:`joint`. Every one works
on singular information where the result is representable, and keeps directions known
to carry no information exactly uninformative rather than at round-off level.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import (
    FloatArray,
    as_matrix,
    as_vector,
    project_out,
    psd_pinv_eig,
    rank_tol,
    symmetrise,
)
from chasecam.uncertainty.gaussian import InfoGaussian, _make


def linear_map(g: InfoGaussian, matrix: ArrayLike, offset: ArrayLike | None = None) -> InfoGaussian:
    """Distribution of y = M x + b, with M (m, k) of full row rank m ≤ k, b (m,).

    See :meth:`InfoGaussian.linear_map` for the maths.
    """
    k = g.dim
    mat = as_matrix(matrix, "M", (None, k))
    m = mat.shape[0]
    b = np.zeros(m) if offset is None else as_vector(offset, "b", m)
    if m > k:
        raise ValueError(
            f"M has shape {mat.shape}: mapping R^{k} into a larger space R^{m} gives a "
            "degenerate covariance (infinite information), which information form cannot hold"
        )
    sv = np.linalg.svd(mat, compute_uv=False)
    if sv[-1] <= 1e-12 * sv[0]:
        raise ValueError(f"M is rank-deficient (singular values {sv}); y = Mx + b is degenerate")
    if m == k:
        # A' = M⁻ᵀ A M⁻¹
        minv_t_a = np.linalg.solve(mat.T, g.info)
        info = symmetrise(np.linalg.solve(mat.T, minv_t_a.T))
        # A n = 0 ⇒ A' (M n) = 0: keep the mapped unknown directions exactly unknown
        info = project_out(info, mat @ g.nullspace())
        # η' = A' μ' = M⁻ᵀ A M⁻¹ (M μ + b) = M⁻ᵀ η + A' b
        eta = _project_vector(np.linalg.solve(mat.T, g.eta), mat @ g.nullspace())
        return _make(info, eta + info @ b)
    if g.is_proper():
        # Σ_y = M Σ Mᵀ
        cov_y = mat @ g.cov() @ mat.T
        # μ_y = M μ + b
        return InfoGaussian.from_mean_cov(mat @ g.mean() + b, cov_y)
    # T = [M; Nᵀ] with N spanning null(M) is invertible; y is the first m coordinates of T x.
    comp = scipy.linalg.null_space(mat)
    full = np.vstack([mat, comp.T])
    return linear_map(g, full, np.concatenate([b, np.zeros(k - m)])).marginal(range(m))


def rotate(g: InfoGaussian, rotation: ArrayLike) -> InfoGaussian:
    """Distribution of x' = R x for a rotation R (k, k), RᵀR = I, det R = +1.

    See :meth:`InfoGaussian.rotate` for the maths.
    """
    rot = as_matrix(rotation, "R", (g.dim, g.dim))
    if not np.allclose(rot.T @ rot, np.eye(g.dim), atol=1e-9):
        raise ValueError("R is not orthonormal (RᵀR ≠ I); use linear_map for general M")
    if np.linalg.det(rot) < 0.0:
        raise ValueError("R has det -1 (a reflection, not a rotation); use linear_map")
    # A' = R⁻ᵀ A R⁻¹ = R A Rᵀ        (eq. 12 with R_thesis = Rᵀ)
    info = symmetrise(rot @ g.info @ rot.T)
    # η' = R η                        (eq. 13)
    return _make(info, rot @ g.eta)


def scale(g: InfoGaussian, factors: ArrayLike) -> InfoGaussian:
    """Distribution of x' = S x, S = diag(factors): factors (k,), a scalar, or S (k, k).

    See :meth:`InfoGaussian.scale` for the maths.
    """
    raw = np.asarray(factors, dtype=np.float64)
    if raw.ndim == 2:
        # the thesis's S matrix (eq. 11): accept it when it is diagonal
        mat = as_matrix(raw, "S", (g.dim, g.dim))
        if np.any(mat != np.diag(np.diag(mat))):
            raise ValueError("S must be diagonal; use linear_map for a general matrix")
        raw = np.diag(mat)
    s = as_vector(np.full(g.dim, raw) if raw.ndim == 0 else raw, "scale factors", g.dim)
    if np.any(s == 0.0):
        raise ValueError(f"scale factors must be non-zero; got {s}")
    inv = 1.0 / s
    # A' = S⁻¹ A S⁻¹                  (eq. 9)
    info = g.info * np.outer(inv, inv)
    # η' = A' μ' = S⁻¹ A S⁻¹ S μ = S⁻¹ η   (eq. 10)
    return _make(info, inv * g.eta)


def vector_sum(a: InfoGaussian, other: InfoGaussian) -> InfoGaussian:
    """Distribution of x₁ + x₂ for independent x₁ (a), x₂ (other) (thesis eq. 7–8).

    See :meth:`InfoGaussian.vector_sum` for the maths.
    """
    _check_pair(a, other)
    if a.is_proper() and other.is_proper():
        # C₃⁻¹ = C₁⁻¹ + C₂⁻¹          (eq. 7, in covariance form)
        cov = a.cov() + other.cov()
        # μ₃ = μ₁ + μ₂                 (eq. 8)
        return InfoGaussian.from_mean_cov(a.mean() + other.mean(), cov)
    # pick A₁ as the less informed input: its null space is then exact in A₁ − A₁S⁺A₁
    a1, a2 = (a, other) if a.rank() <= other.rank() else (other, a)
    s_pinv, _ = psd_pinv_eig(a1.info + a2.info)
    # (Σ₁ + Σ₂)⁻¹ = A₁ (A₁ + A₂)⁺ A₂ = A₁ − A₁ (A₁ + A₂)⁺ A₁   (parallel sum)
    raw = a1.info - a1.info @ s_pinv @ a1.info
    # unknown in either input ⇒ unknown in the sum, exactly rather than to round-off
    info = project_out(raw, np.hstack([a1.nullspace(), a2.nullspace()]))
    # η = A (μ₁ + μ₂), with μᵢ any point of each valley    (eq. 8)
    return _make(info, info @ (a1.mean_lstsq() + a2.mean_lstsq()))


def marginal(g: InfoGaussian, idx: Sequence[int] | range) -> InfoGaussian:
    """Marginal over the coordinates ``idx`` (in that order); singular A fine.

    See :meth:`InfoGaussian.marginal` for the maths.
    """
    keep, rest = _split_index(idx, g.dim)
    a_aa = g.info[np.ix_(keep, keep)]
    a_ab = g.info[np.ix_(keep, rest)]
    a_bb = g.info[np.ix_(rest, rest)]
    eig, vec = np.linalg.eigh(g.info)
    tol = rank_tol(eig)
    pinv, _ = psd_pinv_eig(a_bb, tol=tol)
    # A_m = A_aa − A_ab A_bb⁺ A_ba
    info = symmetrise(a_aa - a_ab @ pinv @ a_ab.T)
    # η_m = η_a − A_ab A_bb⁺ η_b
    eta = g.eta[keep] - a_ab @ pinv @ g.eta[rest]
    # a null vector n of A makes n_a a null vector of A_m (take x_b = n_b): make it exact
    null_kept = vec[:, eig <= tol][keep, :]
    return _make(project_out(info, null_kept), _project_vector(eta, null_kept))


def conditional(g: InfoGaussian, idx: Sequence[int] | range, value: ArrayLike) -> InfoGaussian:
    """Conditional on x[idx] = value, over the remaining coordinates (ascending order).

    See :meth:`InfoGaussian.conditional` for the maths.
    """
    given, rest = _split_index(idx, g.dim)
    if not rest:
        raise ValueError("conditioning on every coordinate leaves nothing")
    val = as_vector(value, "value", len(given))
    # A_{r|g} = A_rr
    info = g.info[np.ix_(rest, rest)]
    # η_{r|g} = η_r − A_rg x_g
    eta = g.eta[rest] - g.info[np.ix_(rest, given)] @ val
    return _make(info, eta)


def joint(parts: Sequence[InfoGaussian]) -> InfoGaussian:
    """Joint distribution of independent estimates: block-diagonal A, stacked η."""
    if not parts:
        raise ValueError("joint() needs at least one InfoGaussian")
    info = scipy.linalg.block_diag(*[p.info for p in parts])
    eta = np.concatenate([p.eta for p in parts])
    return _make(info, eta)


def _check_pair(a: InfoGaussian, b: InfoGaussian) -> None:
    if not isinstance(b, InfoGaussian):
        raise TypeError(f"expected an InfoGaussian; got {type(b).__name__}")
    if a.dim != b.dim:
        raise ValueError(f"dimension mismatch: {a.dim} vs {b.dim}")


def _project_vector(vec: FloatArray, directions: FloatArray) -> FloatArray:
    """Remove from vec its components along span(directions) (as project_out does)."""
    if directions.size == 0:
        return vec
    u, sv, _ = np.linalg.svd(directions, full_matrices=False)
    u = u[:, sv > 1e-8]
    return vec - u @ (u.T @ vec)


def _split_index(idx: Sequence[int] | range, k: int) -> tuple[list[int], list[int]]:
    keep = [int(i) for i in idx]
    if not keep:
        raise ValueError("index list is empty")
    if len(set(keep)) != len(keep) or min(keep) < 0 or max(keep) >= k:
        raise ValueError(f"indices must be distinct and in [0, {k}); got {keep}")
    rest = [i for i in range(k) if i not in set(keep)]
    return keep, rest
