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

import numpy as np
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import FloatArray, as_matrix, as_symmetric, as_vector
from chasecam.uncertainty.cone import BearingCone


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


def _image_aligned_basis(axis_c: FloatArray) -> FloatArray:
    """Basis ⟂ axis whose columns are the image x and y directions made orthogonal to it."""
    e1 = np.array([1.0, 0.0, 0.0]) - axis_c[0] * axis_c
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis_c, e1)
    return np.column_stack([e1, e2])
