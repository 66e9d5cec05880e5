"""The hyperbolic case (thesis §4.2.5.7): a bearing with angular uncertainty as a cone.

A camera detection says the subject lies along a ray from the camera centre ``c``
(the apex) in direction ``a`` (unit axis), up to an angular error. Write a point as
``d = x − c`` with range along the axis ``t = aᵀd`` and transverse offset
``u = Pᵀd``, where the columns of ``P`` (3×2) are an orthonormal basis perpendicular
to ``a``. The angular error is the tangent-plane (gnomonic) angle ``θ = u / t`` —
exactly what pixel noise produces in a pinhole camera — with covariance ``Σ_θ``
(2×2, rad²) and ``W = Σ_θ⁻¹``. The squared angular Mahalanobis distance of x is::

    m²(x) = θᵀ W θ = uᵀ W u / t² = 1 + dᵀ Q d / t²,    Q = P W Pᵀ − a aᵀ

``Q`` is the thesis's indefinite quadratic form: eigenvalues W's two (positive) and
−1 along the axis. Its zero set ``dᵀ Q d = 0`` is the 1-σ cone, and the ellipse it
cuts from each cross-section grows linearly with range. The two normalisations the
thesis proposes are:

- unit density on the axis (Fig. 3b):    p(x) = exp(−½ m²(x))
- unit integral over each cross-section (Fig. 3c, a Gaussian beam):
  p(x) = exp(−½ m²(x)) / (2π t² √det Σ_θ)

For fusion a cone is linearised at a range ``r`` into the rank-2 Gaussian
:meth:`BearingCone.at_range`; intersected with a plane (or terrain, with its own
height σ) it becomes a proper 3-D observation.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import (
    FloatArray,
    as_matrix,
    as_symmetric,
    as_vector,
    symmetrise,
)
from chasecam.uncertainty.gaussian import InfoGaussian, _make

HeightFn = Callable[[float, float], float]
GradientFn = Callable[[float, float], tuple[float, float]]


class NoObservationReason(enum.Enum):
    """Why a cone gave no 3-D observation."""

    BEHIND_CAMERA = "behind_camera"  #: the surface or estimate lies behind the apex
    GRAZING = "grazing"  #: the ray meets the surface too obliquely for its angular σ
    NO_INTERSECTION = "no_intersection"  #: the ray never reaches the surface
    NO_CONVERGENCE = "no_convergence"  #: the terrain iteration did not settle


@dataclass(frozen=True, slots=True)
class NoObservation:
    """The typed "nothing usable" result of a cone intersection (a value, not an error)."""

    reason: NoObservationReason
    detail: str


@dataclass(frozen=True, slots=True, eq=False)
class BearingCone:
    """A bearing from ``apex_m`` along unit ``axis`` with angular covariance ``ang_cov_rad2``.

    Parameters
    ----------
    apex_m : (3,) camera centre in the world frame (NED metres).
    axis : (3,) direction of the bearing; normalised on construction.
    ang_cov_rad2 : (2, 2) covariance of the tangent-plane angles θ, rad², in the
        coordinates of ``perp_basis``.
    perp_basis : (3, 2), optional
        Orthonormal columns perpendicular to ``axis`` (e.g. the camera's x and y axes
        in NED for a central pixel). Chosen deterministically when omitted.
    """

    apex_m: FloatArray
    axis: FloatArray
    ang_cov_rad2: FloatArray
    perp_basis: FloatArray | None = None

    def __post_init__(self) -> None:
        apex = as_vector(self.apex_m, "apex_m", 3)
        axis = as_vector(self.axis, "axis", 3)
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            raise ValueError("axis must be a non-zero direction")
        axis = axis / norm
        cov = as_symmetric(self.ang_cov_rad2, "ang_cov_rad2", 2)
        if np.linalg.eigvalsh(cov)[0] <= 0.0:
            raise ValueError("ang_cov_rad2 must be positive definite (a bearing is never exact)")
        if self.perp_basis is None:
            basis = _perpendicular_basis(axis)
        else:
            basis = as_matrix(self.perp_basis, "perp_basis", (3, 2))
            if not np.allclose(basis.T @ basis, np.eye(2), atol=1e-9):
                raise ValueError("perp_basis columns must be orthonormal")
            if np.max(np.abs(basis.T @ axis)) > 1e-9:
                raise ValueError("perp_basis columns must be perpendicular to axis")
        for name, arr in (("apex_m", apex), ("axis", axis), ("ang_cov_rad2", cov)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        basis = np.array(basis)
        basis.setflags(write=False)
        object.__setattr__(self, "perp_basis", basis)

    # ------------------------------------------------------------ the hyperbolic form
    @property
    def basis(self) -> FloatArray:
        """Orthonormal perpendicular basis P, shape (3, 2)."""
        assert self.perp_basis is not None  # set in __post_init__
        return self.perp_basis

    @property
    def quadratic_form(self) -> FloatArray:
        """Indefinite Q = P W Pᵀ − a aᵀ (3×3): one eigenvalue −1 (axis), two positive."""
        w = np.linalg.inv(self.ang_cov_rad2)
        return symmetrise(self.basis @ w @ self.basis.T - np.outer(self.axis, self.axis))

    @classmethod
    def from_quadratic_form(
        cls, apex_m: ArrayLike, quadratic_form: ArrayLike, forward: ArrayLike
    ) -> BearingCone:
        """Recover a cone from an indefinite form with exactly one negative eigenvalue.

        ``forward`` (3,) picks which nappe of the double cone is in front of the camera.
        Q is normalised so that its negative eigenvalue is −1.
        """
        q = as_symmetric(quadratic_form, "quadratic_form", 3)
        eig, vec = np.linalg.eigh(q)
        if not (eig[0] < 0.0 < eig[1]):
            raise ValueError(
                f"quadratic_form needs exactly one negative and two positive eigenvalues; got {eig}"
            )
        axis = vec[:, 0]
        if float(axis @ as_vector(forward, "forward", 3)) < 0.0:
            axis = -axis
        basis = vec[:, 1:]
        return cls(as_vector(apex_m, "apex_m", 3), axis, np.diag(-eig[0] / eig[1:]), basis)

    def angular_mahalanobis_sq(self, points: ArrayLike, two_sided: bool = False) -> FloatArray:
        """m²(x) = 1 + dᵀQd / t² for points (..., 3); +inf behind the apex unless two_sided."""
        d = _points(points) - self.apex_m
        t = d @ self.axis
        q = np.einsum("...i,ij,...j->...", d, self.quadratic_form, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            m2 = 1.0 + q / (t * t)
        m2 = np.where(np.abs(t) > 0.0, np.maximum(m2, 0.0), np.inf)
        return m2 if two_sided else np.where(t > 0.0, m2, np.inf)

    def density(
        self,
        points: ArrayLike,
        normalisation: Literal["axis", "section"] = "axis",
        two_sided: bool = False,
    ) -> FloatArray:
        """Cone density at points (..., 3) under either normalisation of the thesis.

        ``"axis"``: exp(−½ m²), exactly 1 on the axis (Fig. 3b).
        ``"section"``: exp(−½ m²) / (2π t² √det Σ_θ), integrating to 1 over every
        cross-section perpendicular to the axis (Fig. 3c).
        ``two_sided`` keeps the thesis's symmetric nappe behind the camera.
        """
        m2 = self.angular_mahalanobis_sq(points, two_sided)
        dens = np.exp(-0.5 * m2)
        if normalisation == "axis":
            return dens
        if normalisation != "section":
            raise ValueError(f"normalisation must be 'axis' or 'section'; got {normalisation!r}")
        t = (_points(points) - self.apex_m) @ self.axis
        norm = 2.0 * np.pi * np.sqrt(np.linalg.det(self.ang_cov_rad2))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(dens > 0.0, dens / (norm * t * t), 0.0)

    # -------------------------------------------------------------- Gaussian slices
    def at_range(self, range_m: float) -> InfoGaussian:
        """Rank-2 3-D Gaussian: the cone linearised about the axis point at ``range_m``.

        θ ≈ Pᵀ(x − c)/r, so A = P W Pᵀ / r² (no information along the axis) and
        η = A (c + r a).
        """
        r = _positive(range_m, "range_m")
        info = symmetrise(self.basis @ np.linalg.inv(self.ang_cov_rad2) @ self.basis.T) / r**2
        # PSD and rank 2 by construction, so skip the eigen-checks of the public constructor
        return _make(info, info @ (self.apex_m + r * self.axis))

    def section(self, range_m: float) -> InfoGaussian:
        """Proper 2-D Gaussian of the transverse offset u = Pᵀ(x − c) at range: N(0, r² Σ_θ)."""
        r = _positive(range_m, "range_m")
        return InfoGaussian.from_mean_cov(np.zeros(2), r**2 * self.ang_cov_rad2)

    def with_rotation_noise(self, rot_cov_rad2: ArrayLike) -> BearingCone:
        """Add a small-angle attitude error δφ (world-frame rotation vector, cov (3, 3) rad²).

        The axis moves by δa = δφ × a, so θ gains G δφ with G = −Pᵀ[a]×, and
        Σ_θ' = Σ_θ + G Σ_φ Gᵀ. Use it for gimbal/attitude/calibration error.
        """
        rot_cov = as_symmetric(rot_cov_rad2, "rot_cov_rad2", 3)
        if np.linalg.eigvalsh(rot_cov)[0] < -1e-15:
            raise ValueError("rot_cov_rad2 must be positive semi-definite")
        g = -self.basis.T @ _skew(self.axis)
        # Σ_θ' = Σ_θ + G Σ_φ Gᵀ
        cov = self.ang_cov_rad2 + g @ rot_cov @ g.T
        return BearingCone(self.apex_m, self.axis, cov, self.basis)

    # ------------------------------------------------------------ intersections
    def intersect_plane(
        self,
        normal: ArrayLike,
        offset_m: float,
        plane_sigma_m: float,
        min_incidence_rad: float = np.deg2rad(2.0),
        n_sigma_grazing: float = 3.0,
    ) -> InfoGaussian | NoObservation:
        """Proper 3-D Gaussian where the cone meets the plane n·x = offset_m.

        Parameters
        ----------
        normal : (3,) plane normal (normalised here, with offset_m scaled to match).
        offset_m : plane offset, n·x = offset_m.
        plane_sigma_m : σ of the plane's position along its unit normal, metres (> 0).
        min_incidence_rad : rays closer than this to the plane are GRAZING.
        n_sigma_grazing : also GRAZING when the cone's n-σ edge would miss the plane.

        Linearised about θ = 0, with v = a + Pθ, s = (offset − n·c)/(n·v), x = c + s v::

            s₀ = (offset − n·c) / (n·a)
            J  = ∂x/∂θ = s₀ (I − a nᵀ / (n·a)) P
            Σ  = J Σ_θ Jᵀ + σ_p² a aᵀ / (n·a)²
        """
        n = as_vector(normal, "normal", 3)
        n_norm = float(np.linalg.norm(n))
        if n_norm < 1e-12:
            raise ValueError("normal must be non-zero")
        n, offset = n / n_norm, float(offset_m) / n_norm
        sigma_p = _positive(plane_sigma_m, "plane_sigma_m")
        if not np.isfinite(offset):
            raise ValueError("offset_m must be finite")
        n_a = float(n @ self.axis)
        sigma_max = float(np.sqrt(np.linalg.eigvalsh(self.ang_cov_rad2)[-1]))
        incidence = float(np.arcsin(min(abs(n_a), 1.0)))
        limit = max(min_incidence_rad, n_sigma_grazing * sigma_max)
        if incidence <= limit:
            return NoObservation(
                NoObservationReason.GRAZING,
                f"ray meets the plane at {np.rad2deg(incidence):.2f}° ≤ {np.rad2deg(limit):.2f}°",
            )
        # s₀ = (d − n·c) / (n·a)
        s0 = (offset - float(n @ self.apex_m)) / n_a
        if s0 <= 1e-9:
            return NoObservation(
                NoObservationReason.BEHIND_CAMERA, f"plane is {s0:.3g} m along the ray"
            )
        x0 = self.apex_m + s0 * self.axis
        # J = s₀ (I − a nᵀ/(n·a)) P
        jac = s0 * (np.eye(3) - np.outer(self.axis, n) / n_a) @ self.basis
        # Σ = J Σ_θ Jᵀ + σ_p² a aᵀ/(n·a)²
        cov = jac @ self.ang_cov_rad2 @ jac.T + (sigma_p / n_a) ** 2 * np.outer(
            self.axis, self.axis
        )
        return InfoGaussian.from_mean_cov(x0, symmetrise(cov))

    def intersect_height_map(
        self,
        height_fn: HeightFn,
        height_sigma_m: float,
        *,
        gradient_fn: GradientFn | None = None,
        height_above_ground_m: float = 0.0,
        grad_step_m: float = 0.5,
        tol_m: float = 1e-3,
        max_iter: int = 20,
    ) -> InfoGaussian | NoObservation:
        """Intersect with terrain ``height_fn(north_m, east_m) → height up, m`` (NED frame).

        Newton's iteration on the ray: intersect the axis with the terrain's tangent
        plane at the current point, move there, repeat until the step is below
        ``tol_m``; then :meth:`intersect_plane` with that tangent plane, whose offset
        σ along its unit normal is ``height_sigma_m / |(∂h/∂N, ∂h/∂E, 1)|``. The
        subject's centre is ``height_above_ground_m`` above the surface. Starts from
        the horizontal plane at the terrain height below the apex, so on very rugged
        terrain it finds the intersection nearest that start, not necessarily the first.
        """
        sigma_h = _positive(height_sigma_m, "height_sigma_m")

        def grad(north: float, east: float) -> tuple[float, float]:
            if gradient_fn is not None:
                gn, ge = gradient_fn(north, east)
                return float(gn), float(ge)
            st = grad_step_m
            gn = (height_fn(north + st, east) - height_fn(north - st, east)) / (2 * st)
            ge = (height_fn(north, east + st) - height_fn(north, east - st)) / (2 * st)
            return float(gn), float(ge)

        c, a = self.apex_m, self.axis
        point = np.array([c[0], c[1], 0.0])
        s_prev = None
        for _ in range(max_iter):
            h = float(height_fn(point[0], point[1])) + height_above_ground_m
            gn, ge = (0.0, 0.0) if s_prev is None else grad(point[0], point[1])
            # tangent plane: x_D + h + ∇h·(x_NE − p_NE) = 0  ⇔  n·x = offset
            n_raw = np.array([gn, ge, 1.0])
            offset = -h + gn * point[0] + ge * point[1]
            n_a = float(n_raw @ a)
            if abs(n_a) < 1e-12:
                return NoObservation(NoObservationReason.NO_INTERSECTION, "ray parallel to terrain")
            s = (offset - float(n_raw @ c)) / n_a
            if not np.isfinite(s) or s <= 0.0:
                return NoObservation(
                    NoObservationReason.NO_INTERSECTION, f"terrain is {s:.3g} m along the ray"
                )
            point = c + s * a
            if s_prev is not None and abs(s - s_prev) < tol_m:
                # vertical σ_h moves the plane by σ_h·n̂_D = σ_h/|n_raw| along its unit normal
                return self.intersect_plane(n_raw, offset, sigma_h / float(np.linalg.norm(n_raw)))
            s_prev = s
        return NoObservation(
            NoObservationReason.NO_CONVERGENCE, f"terrain iteration did not settle in {max_iter}"
        )

    def fuse_with(
        self, ellipsoid: InfoGaussian, max_iter: int = 10, tol_m: float = 1e-6
    ) -> InfoGaussian | NoObservation:
        """Fuse this bearing with a 3-D estimate (e.g. a track's predicted position).

        The cone is linearised (:meth:`at_range`) at the range of the estimate's mean
        projected on the axis, fused (A = A_cone + A_e, η = η_cone + η_e), and
        relinearised at the fused mean's range until that moves less than ``tol_m``.
        Returns BEHIND_CAMERA if the estimate lies behind the apex.
        """
        if ellipsoid.dim != 3:
            raise ValueError(f"ellipsoid must be 3-D; got dim {ellipsoid.dim}")
        point = ellipsoid.mean() if ellipsoid.is_proper() else ellipsoid.mean_lstsq()
        r = float(self.axis @ (point - self.apex_m))
        fused = ellipsoid
        for _ in range(max_iter):
            if r <= 0.0:
                return NoObservation(
                    NoObservationReason.BEHIND_CAMERA, f"estimate is {r:.3g} m along the ray"
                )
            fused = self.at_range(r).fuse(ellipsoid)
            point = fused.mean() if fused.is_proper() else fused.mean_lstsq()
            r_new = float(self.axis @ (point - self.apex_m))
            if abs(r_new - r) < tol_m:
                break
            r = r_new
        return fused


def density_axis_normalised(cone: BearingCone, points: ArrayLike) -> FloatArray:
    """Cone density with value 1 on the axis (thesis Fig. 3b); points (..., 3)."""
    return cone.density(points, "axis")


def density_section_normalised(cone: BearingCone, points: ArrayLike) -> FloatArray:
    """Cone density integrating to 1 over each cross-section (thesis Fig. 3c)."""
    return cone.density(points, "section")


def _perpendicular_basis(axis: FloatArray) -> FloatArray:
    """Deterministic orthonormal (3, 2) basis perpendicular to a unit vector."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return np.column_stack([e1, e2])


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _points(points: ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3); got {p.shape}")
    return p


def _positive(value: float, name: str) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a positive finite number; got {value}")
    return v
