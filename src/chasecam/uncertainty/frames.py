"""Rotations and frames with DESIGN §2 names: NED world, FRD body, OpenCV camera.

A matrix ``R_XY`` maps vectors expressed in frame Y into frame X: ``v_X = R_XY @ v_Y``.
All functions accept scalars or arrays of angles and return ``(..., 3, 3)`` stacks;
angles are radians. Euler angles are ArduPilot's ATTITUDE order, yaw–pitch–roll (ZYX,
intrinsic): ``R_NB = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)``; positive pitch raises
the nose, positive yaw turns from north towards east. Quaternions are (w, x, y, z), the
order MAVLink's ATTITUDE_QUATERNION uses, and describe the same body→NED rotation.
Geodetic conversions go through pymap3d, never hand-written spherical maths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike

from chasecam.uncertainty._linalg import FloatArray

#: Camera optical frame (x right, y down, z forward) into body FRD: columns are the
#: camera axes in body coordinates (camera x = body y, y = body z, z = body x).
R_BC: FloatArray = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
R_BC.setflags(write=False)


def rot_x(angle_rad: ArrayLike) -> FloatArray:
    """Active rotation by ``angle_rad`` about x, shape (..., 3, 3)."""
    c, s, o, z = _cs(angle_rad)
    return _assemble([[o, z, z], [z, c, -s], [z, s, c]])


def rot_y(angle_rad: ArrayLike) -> FloatArray:
    """Active rotation by ``angle_rad`` about y, shape (..., 3, 3)."""
    c, s, o, z = _cs(angle_rad)
    return _assemble([[c, z, s], [z, o, z], [-s, z, c]])


def rot_z(angle_rad: ArrayLike) -> FloatArray:
    """Active rotation by ``angle_rad`` about z, shape (..., 3, 3)."""
    c, s, o, z = _cs(angle_rad)
    return _assemble([[c, -s, z], [s, c, z], [z, z, o]])


def R_NB_from_euler(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> FloatArray:
    """Body FRD → NED rotation from ZYX Euler angles: R_NB = R_z(ψ) R_y(θ) R_x(φ)."""
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


def euler_from_R_NB(R_NB: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Inverse of :func:`R_NB_from_euler`: (roll, pitch, yaw) in radians.

    Pitch is in [−π/2, π/2], roll and yaw in (−π, π]. At pitch = ±π/2 (gimbal lock)
    roll and yaw are not separable; roll is then reported as 0.
    """
    r = _check_rot(R_NB, "R_NB")
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    locked = np.abs(r[..., 2, 0]) > 1.0 - 1e-12
    roll = np.where(locked, 0.0, np.arctan2(r[..., 2, 1], r[..., 2, 2]))
    yaw_free = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    # gimbal lock: R = R_z(ψ ∓ φ)·R_y(±π/2); with φ = 0 the yaw is read off row 0/1 col 1
    yaw_locked = np.arctan2(-r[..., 0, 1], r[..., 1, 1])
    yaw = np.where(locked, yaw_locked, yaw_free)
    return roll, pitch, yaw


def quat_to_R(quat_wxyz: ArrayLike) -> FloatArray:
    """Rotation matrix (..., 3, 3) from quaternions (..., 4) ordered (w, x, y, z).

    The quaternion is normalised first; a zero quaternion raises ``ValueError``.
    """
    q = np.asarray(quat_wxyz, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternion must have shape (..., 4) as (w, x, y, z); got {q.shape}")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(q)) or np.any(norm < 1e-12):
        raise ValueError("quaternion contains NaN/inf or has zero norm")
    w, x, y, z = np.moveaxis(q / norm, -1, 0)
    return _assemble(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def R_to_quat(rotation: ArrayLike) -> FloatArray:
    """Quaternion (..., 4) as (w, x, y, z) with w ≥ 0 from rotation matrices (..., 3, 3)."""
    r = _check_rot(rotation, "R")
    tr = np.trace(r, axis1=-2, axis2=-1)
    # Shepperd: build from the largest of (w², x², y², z²) for numerical stability
    cand = np.stack(
        [1 + tr, 1 + 2 * r[..., 0, 0] - tr, 1 + 2 * r[..., 1, 1] - tr, 1 + 2 * r[..., 2, 2] - tr],
        axis=-1,
    )
    pick = np.argmax(cand, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, pick[..., None], -1)[..., 0], 1e-300))
    d21, d02, d10 = (
        r[..., 2, 1] - r[..., 1, 2],
        r[..., 0, 2] - r[..., 2, 0],
        r[..., 1, 0] - r[..., 0, 1],
    )
    s21, s02, s10 = (
        r[..., 2, 1] + r[..., 1, 2],
        r[..., 0, 2] + r[..., 2, 0],
        r[..., 1, 0] + r[..., 0, 1],
    )
    q_w = np.stack([s * s, d21, d02, d10], -1)
    q_x = np.stack([d21, s * s, s10, s02], -1)
    q_y = np.stack([d02, s10, s * s, s21], -1)
    q_z = np.stack([d10, s02, s21, s * s], -1)
    allq = np.stack([q_w, q_x, q_y, q_z], -2)
    q = np.take_along_axis(allq, pick[..., None, None], -2)[..., 0, :] / (2.0 * s[..., None])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def R_NC(
    yaw_rad: ArrayLike,
    pitch_rad: ArrayLike,
    roll_rad: ArrayLike = 0.0,
    R_NB: ArrayLike | None = None,
) -> FloatArray:
    """Camera optical frame → NED rotation from gimbal angles.

    Parameters
    ----------
    yaw_rad, pitch_rad, roll_rad
        Gimbal attitude as ZYX Euler angles of the camera's forward-right-down axes;
        pitch −π/2 looks straight down. With ``R_NB=None`` they are Earth-frame angles
        (yaw from north); otherwise they are relative to the body (the mount's frame).
    R_NB : (..., 3, 3), optional
        Vehicle attitude, for body-relative gimbal angles.

    Returns
    -------
    (..., 3, 3) ``R_NC = [R_NB] · R_z(ψ) R_y(θ) R_x(φ) · R_BC``.
    """
    r_xg = R_NB_from_euler(roll_rad, pitch_rad, yaw_rad)
    if R_NB is not None:
        r_xg = _check_rot(R_NB, "R_NB") @ r_xg
    return r_xg @ R_BC


@dataclass(frozen=True, slots=True)
class GeodeticPoint:
    """A WGS84 position: latitude/longitude in degrees, altitude in metres.

    Use one altitude datum throughout (AMSL as MAVLink reports it, or ellipsoidal);
    local NED offsets are then right to within the geoid's slope over the area.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        if not all(np.isfinite([self.lat_deg, self.lon_deg, self.alt_m])):
            raise ValueError(f"GeodeticPoint has a non-finite field: {self}")
        if not -90.0 <= self.lat_deg <= 90.0:
            raise ValueError(f"lat_deg must be in [-90, 90]; got {self.lat_deg}")
        if not -180.0 <= self.lon_deg <= 360.0:
            raise ValueError(f"lon_deg must be in [-180, 360]; got {self.lon_deg}")


def geodetic_to_ned(
    lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike, home: GeodeticPoint
) -> FloatArray:
    """Geodetic positions → local NED metres about ``home``, shape (..., 3)."""
    north, east, down = pymap3d.geodetic2ned(
        np.asarray(lat_deg, dtype=np.float64),
        np.asarray(lon_deg, dtype=np.float64),
        np.asarray(alt_m, dtype=np.float64),
        home.lat_deg,
        home.lon_deg,
        home.alt_m,
    )
    return np.stack(np.broadcast_arrays(north, east, down), axis=-1).astype(np.float64)


def ned_to_geodetic(
    pos_ned_m: ArrayLike, home: GeodeticPoint
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Local NED metres (..., 3) about ``home`` → (lat_deg, lon_deg, alt_m)."""
    p = np.asarray(pos_ned_m, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ValueError(f"pos_ned_m must have shape (..., 3); got {p.shape}")
    lat, lon, alt = pymap3d.ned2geodetic(
        p[..., 0], p[..., 1], p[..., 2], home.lat_deg, home.lon_deg, home.alt_m
    )
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def _cs(angle_rad: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    a = np.asarray(angle_rad, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError("angle contains NaN or inf")
    return np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)


def _assemble(rows: list[list[FloatArray]]) -> FloatArray:
    """Stack a 3×3 nested list of broadcastable arrays into (..., 3, 3)."""
    parts = np.broadcast_arrays(*[e for row in rows for e in row])
    return np.stack(parts, axis=-1).reshape(parts[0].shape + (3, 3))


def _check_rot(rotation: ArrayLike, name: str) -> FloatArray:
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3); got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"{name} contains NaN or inf")
    err = np.abs(np.swapaxes(r, -1, -2) @ r - np.eye(3))
    if np.any(err > 1e-6):
        raise ValueError(f"{name} is not a rotation matrix (RᵀR ≠ I by {float(err.max()):.3g})")
    return r
