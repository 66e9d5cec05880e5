"""Gaussians in information form, with singular information allowed (thesis §4.2.5.3–5).

A Gaussian over ``x ∈ ℝᵏ`` is held as the information matrix ``A = Σ⁻¹`` (k×k,
symmetric positive semi-definite) and the information vector ``η = A μ`` (k,).
Its log-density is, up to a constant, ``-½ (xᵀ A x − 2 ηᵀ x)``: the thesis's
ellipsoid ``(x − μ)ᵀ A (x − μ) = 1`` (eq. 4). A zero eigenvalue of ``A`` means *no
information* along its eigenvector: a camera ray is rank 2, a height constraint rank
1, the vacuous prior rank 0. Such estimates fuse into proper ones; the mean and
covariance exist only when ``A`` has full rank, and :meth:`InfoGaussian.mean` raises
:class:`SingularInformationError` (a ``ValueError``) otherwise, rather than invert
blindly. :meth:`InfoGaussian.mean_lstsq` gives the minimum-norm point of the
estimate's valley instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import (
    FloatArray,
    as_matrix,
    as_symmetric,
    as_vector,
    check_psd,
    psd_pinv_eig,
    rank_tol,
    symmetrise,
)
from chasecam.uncertainty.fusion import covariance_intersection_weight


class SingularInformationError(ValueError):
    """The information matrix is singular, so the requested mean/covariance does not exist."""


@dataclass(frozen=True, slots=True, eq=False)
class InfoGaussian:
    """A k-dimensional Gaussian in information form; singular ``info`` is legal.

    Parameters
    ----------
    info : (k, k) array
        Information matrix ``A = Σ⁻¹``, symmetric positive semi-definite, in
        1/unit² of the state (e.g. 1/m² for a NED position).
    eta : (k,) array
        Information vector ``η = A μ`` (unit/unit²); must lie in the range of ``A``.

    Raises
    ------
    ValueError
        On wrong shapes, NaN/inf, asymmetric or indefinite ``info``, or an ``eta``
        with a component along a direction that carries no information.
    """

    info: FloatArray
    eta: FloatArray

    def __post_init__(self) -> None:
        info = as_symmetric(self.info, "info")
        eig, vec = check_psd(info, "info")
        eta = as_vector(self.eta, "eta", info.shape[0])
        null = vec[:, eig <= rank_tol(eig)]
        off = float(np.linalg.norm(null.T @ eta)) if null.size else 0.0
        if off > 1e-6 * max(float(np.linalg.norm(eta)), 1e-300):
            raise ValueError(
                f"eta has a component {off:.3g} along the null space of info: the density "
                "would grow without bound there (did you pass a mean instead of A·mean?)"
            )
        _freeze(self, info, eta)

    # ----------------------------------------------------------------- constructors
    @classmethod
    def from_mean_cov(cls, mean: ArrayLike, cov: ArrayLike) -> InfoGaussian:
        """Build from mean (k,) and positive-definite covariance (k, k).

        Raises ``ValueError`` if ``cov`` is not positive definite (a degenerate
        covariance means *perfect* knowledge along some axis, which information form
        cannot hold; for *no* knowledge use :meth:`from_mean_info` with singular A).
        """
        cov_ = as_symmetric(cov, "cov")
        mean_ = as_vector(mean, "mean", cov_.shape[0])
        try:
            chol = np.linalg.cholesky(cov_)
        except np.linalg.LinAlgError:
            raise ValueError("cov is not positive definite") from None
        # A = Σ⁻¹
        info = scipy.linalg.cho_solve((chol, True), np.eye(cov_.shape[0]))
        info = symmetrise(info)
        # η = A μ
        return _make(info, info @ mean_)

    @classmethod
    def from_mean_info(cls, mean: ArrayLike, info: ArrayLike) -> InfoGaussian:
        """Build from a point ``mean`` (k,) and information ``info`` (k, k), possibly singular.

        For singular ``info`` the mean is any point on the estimate's valley; only its
        component in the range of ``info`` is kept.
        """
        info_ = as_symmetric(info, "info")
        mean_ = as_vector(mean, "mean", info_.shape[0])
        return cls(info_, info_ @ mean_)

    @classmethod
    def from_linear_measurement(
        cls, matrix: ArrayLike, value: ArrayLike, noise_cov: ArrayLike
    ) -> InfoGaussian:
        """Information a measurement z = H x + v, v ~ N(0, R), carries about x.

        Parameters
        ----------
        matrix : (m, k) measurement matrix H.
        value : (m,) measured z.
        noise_cov : (m, m) positive-definite noise covariance R.

        Returns the rank-≤m estimate A = Hᵀ R⁻¹ H, η = Hᵀ R⁻¹ z: e.g. a barometric
        altitude is rank 1 in a 3-D position, a position fix rank 3 in a 6-D state.
        """
        r = as_symmetric(noise_cov, "noise_cov")
        h = as_matrix(matrix, "H", (r.shape[0], None))
        z = as_vector(value, "z", r.shape[0])
        try:
            chol = np.linalg.cholesky(r)
        except np.linalg.LinAlgError:
            raise ValueError("noise_cov is not positive definite") from None
        # R⁻¹ H and R⁻¹ z by one Cholesky solve
        r_inv_h = scipy.linalg.cho_solve((chol, True), h)
        r_inv_z = scipy.linalg.cho_solve((chol, True), z)
        # A = Hᵀ R⁻¹ H
        info = symmetrise(h.T @ r_inv_h)
        # η = Hᵀ R⁻¹ z
        return _make(info, h.T @ r_inv_z)

    @classmethod
    def vacuous(cls, k: int) -> InfoGaussian:
        """The k-dimensional estimate that knows nothing (A = 0, η = 0)."""
        if k < 1:
            raise ValueError(f"dimension k must be >= 1; got {k}")
        return _make(np.zeros((k, k)), np.zeros(k))

    # ------------------------------------------------------------------- inspection
    @property
    def dim(self) -> int:
        """State dimension k."""
        return int(self.eta.shape[0])

    def rank(self, tol: float | None = None) -> int:
        """Number of informative directions (eigenvalues of A above ``tol``).

        ``tol`` is absolute; by default ``1e-10 × max eigenvalue``.
        """
        eig = np.linalg.eigvalsh(self.info)
        thresh = rank_tol(eig) if tol is None else tol
        return int(np.count_nonzero(eig > thresh))

    def nullspace(self, tol: float | None = None) -> FloatArray:
        """Orthonormal basis (k, k − rank) of the directions carrying no information."""
        eig, vec = np.linalg.eigh(self.info)
        thresh = rank_tol(eig) if tol is None else tol
        return vec[:, eig <= thresh]

    def is_proper(self, tol: float | None = None) -> bool:
        """True when A has full rank, so mean and covariance exist."""
        return self.rank(tol) == self.dim

    def mean(self) -> FloatArray:
        """Mean μ = A⁻¹ η, shape (k,).

        Raises
        ------
        SingularInformationError
            If A is singular (see :meth:`mean_lstsq`).
        """
        chol = self._proper_cholesky()
        return scipy.linalg.cho_solve((chol, True), self.eta)

    def mean_lstsq(self) -> FloatArray:
        """Minimum-norm point of the estimate's valley, μ = A⁺ η, shape (k,).

        Equals :meth:`mean` for proper estimates; for a ray it is the point of the ray
        closest to the origin.
        """
        pinv, _ = psd_pinv_eig(self.info)
        return pinv @ self.eta

    def cov(self) -> FloatArray:
        """Covariance Σ = A⁻¹, shape (k, k); raises :class:`SingularInformationError`."""
        chol = self._proper_cholesky()
        return symmetrise(scipy.linalg.cho_solve((chol, True), np.eye(self.dim)))

    def mahalanobis_sq(self, points: ArrayLike) -> FloatArray:
        """Squared Mahalanobis distance (x − μ)ᵀ A (x − μ) of points (..., k); A may be singular."""
        x = np.asarray(points, dtype=np.float64)
        if x.shape[-1:] != (self.dim,):
            raise ValueError(f"points must have shape (..., {self.dim}); got {x.shape}")
        pinv, _ = psd_pinv_eig(self.info)
        # (x−μ)ᵀA(x−μ) = xᵀAx − 2ηᵀx + ηᵀA⁺η, valid for singular A since η ∈ range(A)
        quad = np.einsum("...i,ij,...j->...", x, self.info, x)
        return np.maximum(quad - 2.0 * (x @ self.eta) + self.eta @ pinv @ self.eta, 0.0)

    # ----------------------------------------------------------------------- fusion
    def fuse(self, other: InfoGaussian) -> InfoGaussian:
        """Fuse with an independent estimate of the same quantity (thesis eq. 5–6).

        The result minimises the summed squared Mahalanobis distances to both inputs;
        two rays from different directions fuse into a proper point estimate.
        """
        self._check_same_dim(other)
        # C₃ = C₁ + C₂                     (eq. 5)
        info = self.info + other.info
        # C₃ μ₃ = C₁ μ₁ + C₂ μ₂            (eq. 6, kept unsolved as η)
        eta = self.eta + other.eta
        return _make(info, eta)

    def covariance_intersection(
        self, other: InfoGaussian, criterion: Literal["det", "trace"] = "det"
    ) -> InfoGaussian:
        """Fuse with an estimate whose correlation with this one is unknown (Julier–Uhlmann).

        ω ∈ [0, 1] minimises det(A⁻¹) or trace(A⁻¹) of the result (over the informative
        subspace when the result is singular). The result is consistent for any
        correlation between the inputs.
        """
        self._check_same_dim(other)
        w = covariance_intersection_weight(self.info, other.info, criterion)
        # A = ω A₁ + (1 − ω) A₂
        info = w * self.info + (1.0 - w) * other.info
        # η = ω η₁ + (1 − ω) η₂
        eta = w * self.eta + (1.0 - w) * other.eta
        return _make(info, eta)

    # --------------------------------------------------------------- linear algebra
    def linear_map(self, matrix: ArrayLike, offset: ArrayLike | None = None) -> InfoGaussian:
        """Distribution of y = M x + b, with M (m, k) of full row rank m ≤ k, b (m,).

        Square M maps the information form directly (singular A fine):
        A' = M⁻ᵀ A M⁻¹, η' = M⁻ᵀ η + A' b. A wide M on a proper estimate uses
        Σ_y = M Σ Mᵀ; on a singular one, M is completed to an invertible square
        matrix and the extra coordinates are marginalised out.

        Raises
        ------
        ValueError
            If M is taller than wide or rank-deficient: y would then be perfectly
            known along some direction, which needs infinite information.
        """
        k = self.dim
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
            raise ValueError(
                f"M is rank-deficient (singular values {sv}); y = Mx + b is degenerate"
            )
        if m == k:
            # A' = M⁻ᵀ A M⁻¹
            minv_t_a = np.linalg.solve(mat.T, self.info)
            info = symmetrise(np.linalg.solve(mat.T, minv_t_a.T))
            # η' = A' μ' = M⁻ᵀ A M⁻¹ (M μ + b) = M⁻ᵀ η + A' b
            eta = np.linalg.solve(mat.T, self.eta) + info @ b
            return _make(info, eta)
        if self.is_proper():
            # Σ_y = M Σ Mᵀ
            cov_y = mat @ self.cov() @ mat.T
            # μ_y = M μ + b
            return InfoGaussian.from_mean_cov(mat @ self.mean() + b, cov_y)
        # T = [M; Nᵀ] with N spanning null(M) is invertible; y is the first m coordinates of T x.
        comp = scipy.linalg.null_space(mat)
        full = np.vstack([mat, comp.T])
        return self.linear_map(full, np.concatenate([b, np.zeros(k - m)])).marginal(range(m))

    def rotate(self, rotation: ArrayLike) -> InfoGaussian:
        """Distribution of x' = R x for a rotation R (k, k), RᵀR = I, det R = +1.

        Thesis eq. 12–13 (C' = R⁻¹ C R, μ' = R⁻¹ μ) write the rotation applied to
        vectors as R⁻¹; here ``rotation`` *is* the map applied to vectors, so
        A' = R A Rᵀ and η' = R η.
        """
        rot = as_matrix(rotation, "R", (self.dim, self.dim))
        if not np.allclose(rot.T @ rot, np.eye(self.dim), atol=1e-9):
            raise ValueError("R is not orthonormal (RᵀR ≠ I); use linear_map for general M")
        if np.linalg.det(rot) < 0.0:
            raise ValueError("R has det -1 (a reflection, not a rotation); use linear_map")
        # A' = R⁻ᵀ A R⁻¹ = R A Rᵀ        (eq. 12 with R_thesis = Rᵀ)
        info = symmetrise(rot @ self.info @ rot.T)
        # η' = R η                        (eq. 13)
        return _make(info, rot @ self.eta)

    def scale(self, factors: ArrayLike) -> InfoGaussian:
        """Distribution of x' = S x, S = diag(factors) with non-zero factors (k,) or a scalar.

        A' = S⁻¹ A S⁻¹ and μ' = S μ (thesis eq. 9–11; eq. 9's C' = S⁻²C is the special
        case where S commutes with C). A factor −1 reverses a direction.
        """
        raw = np.asarray(factors, dtype=np.float64)
        s = as_vector(np.full(self.dim, raw) if raw.ndim == 0 else raw, "scale factors", self.dim)
        if np.any(s == 0.0):
            raise ValueError(f"scale factors must be non-zero; got {s}")
        inv = 1.0 / s
        # A' = S⁻¹ A S⁻¹                  (eq. 9)
        info = self.info * np.outer(inv, inv)
        # η' = A' μ' = S⁻¹ A S⁻¹ S μ = S⁻¹ η   (eq. 10)
        return _make(info, inv * self.eta)

    def vector_sum(self, other: InfoGaussian) -> InfoGaussian:
        """Distribution of x₁ + x₂ for independent x₁ (self), x₂ (thesis eq. 7–8).

        Covariances add and means add; a direction unknown in either input stays
        unknown in the sum.
        """
        self._check_same_dim(other)
        if self.is_proper() and other.is_proper():
            # C₃⁻¹ = C₁⁻¹ + C₂⁻¹          (eq. 7, in covariance form)
            cov = self.cov() + other.cov()
            # μ₃ = μ₁ + μ₂                 (eq. 8)
            return InfoGaussian.from_mean_cov(self.mean() + other.mean(), cov)
        eye = np.eye(self.dim)
        return joint([self, other]).linear_map(np.hstack([eye, eye]))

    def marginal(self, idx: Sequence[int] | range) -> InfoGaussian:
        """Marginal over the coordinates ``idx`` (in that order); singular A fine.

        A_m = A_aa − A_ab A_bb⁺ A_ba and η_m = η_a − A_ab A_bb⁺ η_b (generalised Schur
        complement; exact for PSD A because range(A_ba) ⊆ range(A_bb)).
        """
        keep, rest = _split_index(idx, self.dim)
        a_aa = self.info[np.ix_(keep, keep)]
        a_ab = self.info[np.ix_(keep, rest)]
        a_bb = self.info[np.ix_(rest, rest)]
        pinv, _ = psd_pinv_eig(a_bb, tol=rank_tol(np.linalg.eigvalsh(self.info)))
        # A_m = A_aa − A_ab A_bb⁺ A_ba
        info = symmetrise(a_aa - a_ab @ pinv @ a_ab.T)
        # η_m = η_a − A_ab A_bb⁺ η_b
        eta = self.eta[keep] - a_ab @ pinv @ self.eta[rest]
        return _make(info, eta)

    def conditional(self, idx: Sequence[int] | range, value: ArrayLike) -> InfoGaussian:
        """Conditional on x[idx] = value, over the remaining coordinates (ascending order).

        A_c = A_rr and η_c = η_r − A_r,idx · value; singular A fine.
        """
        given, rest = _split_index(idx, self.dim)
        if not rest:
            raise ValueError("conditioning on every coordinate leaves nothing")
        val = as_vector(value, "value", len(given))
        # A_{r|g} = A_rr
        info = self.info[np.ix_(rest, rest)]
        # η_{r|g} = η_r − A_rg x_g
        eta = self.eta[rest] - self.info[np.ix_(rest, given)] @ val
        return _make(info, eta)

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        """Draw n samples, shape (n, k), from a proper estimate using ``rng``."""
        chol = self._proper_cholesky()
        z = rng.standard_normal((n, self.dim))
        # A = L Lᵀ  ⇒  Σ = L⁻ᵀ L⁻¹, so x = μ + L⁻ᵀ z has covariance Σ
        dev = scipy.linalg.solve_triangular(chol.T, z.T, lower=False).T
        return self.mean() + dev

    # -------------------------------------------------------------------- internals
    def _proper_cholesky(self) -> FloatArray:
        eig = np.linalg.eigvalsh(self.info)
        rank = int(np.count_nonzero(eig > rank_tol(eig)))
        if rank < self.dim:
            raise SingularInformationError(
                f"information matrix has rank {rank} < {self.dim}: no mean or covariance "
                "exists along its null space; fuse more information or use mean_lstsq()"
            )
        return np.linalg.cholesky(self.info)

    def _check_same_dim(self, other: InfoGaussian) -> None:
        if not isinstance(other, InfoGaussian):
            raise TypeError(f"expected an InfoGaussian; got {type(other).__name__}")
        if other.dim != self.dim:
            raise ValueError(f"dimension mismatch: {self.dim} vs {other.dim}")

    def __repr__(self) -> str:
        return f"InfoGaussian(dim={self.dim}, rank={self.rank()})"


def joint(parts: Sequence[InfoGaussian]) -> InfoGaussian:
    """Joint distribution of independent estimates: block-diagonal A, stacked η."""
    if not parts:
        raise ValueError("joint() needs at least one InfoGaussian")
    info = scipy.linalg.block_diag(*[p.info for p in parts])
    eta = np.concatenate([p.eta for p in parts])
    return _make(info, eta)


def _split_index(idx: Sequence[int] | range, k: int) -> tuple[list[int], list[int]]:
    keep = [int(i) for i in idx]
    if not keep:
        raise ValueError("index list is empty")
    if len(set(keep)) != len(keep) or min(keep) < 0 or max(keep) >= k:
        raise ValueError(f"indices must be distinct and in [0, {k}); got {keep}")
    rest = [i for i in range(k) if i not in set(keep)]
    return keep, rest


def _freeze(obj: InfoGaussian, info: FloatArray, eta: FloatArray) -> None:
    info = np.array(info, dtype=np.float64)
    eta = np.array(eta, dtype=np.float64)
    info.setflags(write=False)
    eta.setflags(write=False)
    object.__setattr__(obj, "info", info)
    object.__setattr__(obj, "eta", eta)


def _make(info: FloatArray, eta: FloatArray) -> InfoGaussian:
    """Build from arrays an operation already guarantees valid (skips eigen checks)."""
    obj = object.__new__(InfoGaussian)
    _freeze(obj, symmetrise(np.asarray(info, dtype=np.float64)), eta)
    return obj
