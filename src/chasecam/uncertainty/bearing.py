"""Bearing cones from camera measurements (pinhole model, undistorted coordinates).

A detection at normalised image coordinates ``(x, y)`` (``x = (u − c_x)/f_x`` and so on,
after undistortion, e.g. ``cv2.undistortPoints``) is the camera-frame ray
``v = (x, y, 1)``. Its tangent-plane angles about the unit axis ``a = v/|v|``, in a basis
``P`` perpendicular to ``a``, are ``θ = Pᵀ v' / aᵀ v'`` for a perturbed ray
``v' = v + (δx, δy, 0)``, so to first order::

    θ ≈ J (δx, δy),    J = Pᵀ E / |v|,    E = [e_x e_y]  (since Pᵀ v = 0)
    Σ_θ = J Σ_xy Jᵀ

and the cone in the world frame has axis ``R_NC a`` and basis ``R_NC P``. Camera
attitude, gimbal and calibration errors are added afterwards with
:meth:`BearingCone.with_rotation_noise`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import FloatArray, as_matrix, as_symmetric, as_vector
from chasecam.uncertainty.cone import BearingCone, NoObservation, NoObservationReason
from chasecam.uncertainty.gaussian import InfoGaussian, SingularInformationError


def bearing_from_image_point(
    apex_m: ArrayLike, R_NC: ArrayLike, xy_norm: ArrayLike, cov_xy: ArrayLike
) -> BearingCone:
    """Cone of a detection at normalised image coordinates.

    Parameters
    ----------
    apex_m : (3,) camera centre, NED metres.
    R_NC : (3, 3) camera optical frame → NED rotation.
    xy_norm : (2,) undistorted normalised image coordinates (x right, y down).
    cov_xy : (2, 2) their covariance (dimensionless², i.e. px² / f²).
    """
    r_nc = as_matrix(R_NC, "R_NC", (3, 3))
    if not np.allclose(r_nc.T @ r_nc, np.eye(3), atol=1e-6) or np.linalg.det(r_nc) < 0:
        raise ValueError("R_NC must be a rotation matrix")
    xy = as_vector(xy_norm, "xy_norm", 2)
    cov = as_symmetric(cov_xy, "cov_xy", 2)
    v = np.array([xy[0], xy[1], 1.0])
    norm = float(np.linalg.norm(v))
    axis_c = v / norm
    basis_c = _image_aligned_basis(axis_c)
    # J = Pᵀ E / |v|
    jac = basis_c[:2, :].T / norm
    # Σ_θ = J Σ_xy Jᵀ
    ang_cov = jac @ cov @ jac.T
    return BearingCone(as_vector(apex_m, "apex_m", 3), r_nc @ axis_c, ang_cov, r_nc @ basis_c)


def bearing_from_pixel(
    apex_m: ArrayLike,
    R_NC: ArrayLike,
    pixel_uv: ArrayLike,
    camera_matrix: ArrayLike,
    pixel_cov_px2: ArrayLike,
) -> BearingCone:
    """Cone of a detection at pixel ``(u, v)`` of an undistorted pinhole camera.

    Parameters
    ----------
    apex_m : (3,) camera centre, NED metres;  R_NC : (3, 3) camera → NED.
    pixel_uv : (2,) pixel coordinates (undistorted).
    camera_matrix : (3, 3) OpenCV intrinsics K = [[f_x, s, c_x], [0, f_y, c_y], [0, 0, 1]].
    pixel_cov_px2 : (2, 2) pixel covariance, px².
    """
    k = as_matrix(camera_matrix, "camera_matrix", (3, 3))
    if not np.allclose(k[2], [0.0, 0.0, 1.0]) or k[1, 0] != 0.0 or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise ValueError("camera_matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with f > 0")
    uv = as_vector(pixel_uv, "pixel_uv", 2)
    cov_px = as_symmetric(pixel_cov_px2, "pixel_cov_px2", 2)
    # (x, y, 1) = K⁻¹ (u, v, 1); the linear part K₂⁻¹ maps pixel noise to (δx, δy)
    xy = np.linalg.solve(k, np.array([uv[0], uv[1], 1.0]))[:2]
    k2_inv = np.linalg.inv(k[:2, :2])
    return bearing_from_image_point(apex_m, R_NC, xy, k2_inv @ cov_px @ k2_inv.T)


def triangulate(
    cones: Sequence[BearingCone],
    prior: InfoGaussian | None = None,
    max_iter: int = 20,
    tol_m: float = 1e-6,
    apex_covs_m2: Sequence[ArrayLike] | None = None,
) -> InfoGaussian | NoObservation:
    """Fuse bearings from several viewpoints (stereo, several drones) into a 3-D estimate.

    Each cone is linearised at the range of the current estimate along its axis
    (:meth:`BearingCone.at_range`) and the slices are fused, A = Σ Aᵢ (+ A_prior),
    η = Σ ηᵢ (+ η_prior), until the estimate moves less than ``tol_m``. The start is the
    same fusion with every slice at unit range (the weighted closest point of the axes).

    ``apex_covs_m2`` (one (3, 3) covariance per cone, NED m²) is the uncertainty of each
    camera's position: across the ray it is an angle of Pᵀ Σ_c P / r² at range r, so each
    slice's angular covariance is widened by that before it is linearised.

    Returns NO_INTERSECTION when the bearings are parallel (and there is no prior to
    break the tie) and BEHIND_CAMERA when the estimate falls behind one of the cameras.
    """
    if not cones or (len(cones) < 2 and prior is None):
        raise ValueError("triangulate needs two or more cones, or one cone and a prior")
    base = InfoGaussian.vacuous(3) if prior is None else prior
    if base.dim != 3:
        raise ValueError(f"prior must be 3-D; got dim {base.dim}")

    covs = (
        [None] * len(cones)
        if apex_covs_m2 is None
        else [as_symmetric(c, "apex_covs_m2[i]", 3) for c in apex_covs_m2]
    )
    if len(covs) != len(cones):
        raise ValueError(f"{len(cones)} cones but {len(covs)} apex covariances")

    def fused_at(ranges: list[float]) -> InfoGaussian:
        est = base
        for cone, r, cov in zip(cones, ranges, covs, strict=True):
            if cov is not None:
                P = cone.basis
                cone = BearingCone(
                    cone.apex_m, cone.axis, cone.ang_cov_rad2 + P.T @ cov @ P / r**2, P
                )
            est = est.fuse(cone.at_range(r))
        return est

    est = fused_at([1.0] * len(cones))
    try:
        point = est.mean()
    except SingularInformationError:
        return NoObservation(NoObservationReason.NO_INTERSECTION, "the bearings are parallel")
    for _ in range(max_iter):
        ranges = [float(c.axis @ (point - c.apex_m)) for c in cones]
        if min(ranges) <= 0.0:
            return NoObservation(
                NoObservationReason.BEHIND_CAMERA, f"estimate is {min(ranges):.3g} m along a ray"
            )
        est = fused_at(ranges)
        try:
            new_point = est.mean()
        except SingularInformationError:
            return NoObservation(
                NoObservationReason.DEGENERATE, f"ranges {ranges} too unequal to combine"
            )
        moved = float(np.linalg.norm(new_point - point))
        point = new_point
        if moved < tol_m:
            return est
    return NoObservation(
        NoObservationReason.NO_CONVERGENCE, f"triangulation did not settle in {max_iter}"
    )


def _image_aligned_basis(axis_c: FloatArray) -> FloatArray:
    """Basis ⟂ axis whose columns are the image x and y directions made orthogonal to it."""
    e1 = np.array([1.0, 0.0, 0.0]) - axis_c[0] * axis_c
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis_c, e1)
    return np.column_stack([e1, e2])
