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

import math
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
    return _rot(angle_rad, 0, 1, 2)


def rot_y(angle_rad: ArrayLike) -> FloatArray:
    """Active rotation by ``angle_rad`` about y, shape (..., 3, 3)."""
    return _rot(angle_rad, 1, 2, 0)


def rot_z(angle_rad: ArrayLike) -> FloatArray:
    """Active rotation by ``angle_rad`` about z, shape (..., 3, 3)."""
    return _rot(angle_rad, 2, 0, 1)


def R_NB_from_euler(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> FloatArray:
    """Body FRD → NED rotation from ZYX Euler angles: R_NB = R_z(ψ) R_y(θ) R_x(φ).

    Written out element by element (the product of the three, multiplied through), so one
    call costs a few array operations whatever the batch size.
    """
    if np.ndim(roll_rad) == np.ndim(pitch_rad) == np.ndim(yaw_rad) == 0:
        # one rotation (the simulator's and the link's case): the same products in floats
        a = (float(roll_rad), float(pitch_rad), float(yaw_rad))  # type: ignore[arg-type]
        if not all(math.isfinite(v) for v in a):
            raise ValueError("angle contains NaN or inf")
        cr, sr, cp, sp = math.cos(a[0]), math.sin(a[0]), math.cos(a[1]), math.sin(a[1])
        cy, sy = math.cos(a[2]), math.sin(a[2])
        return np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
    cr, sr = _cos_sin(roll_rad)
    cp, sp = _cos_sin(pitch_rad)
    cy, sy = _cos_sin(yaw_rad)
    cr, sr, cp, sp, cy, sy = np.broadcast_arrays(cr, sr, cp, sp, cy, sy)
    R = np.empty(cr.shape + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def euler_from_R_NB(R_NB: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Inverse of :func:`R_NB_from_euler`: (roll, pitch, yaw) in radians.

    Pitch is in [−π/2, π/2], roll and yaw in (−π, π]. At pitch = ±π/2 (gimbal lock)
    roll and yaw are not separable; roll is then reported as 0.
    """
    r = _check_rot(R_NB, "R_NB")
    if r.ndim == 2:  # one rotation: the same formulas in floats
        (r00, r01, _), (r10, r11, _), (r20, r21, r22) = r.tolist()
        p = -math.asin(min(1.0, max(-1.0, r20)))
        if abs(r20) > 1.0 - 1e-12:
            return np.float64(0.0), np.float64(p), np.float64(math.atan2(-r01, r11))
        return (
            np.float64(math.atan2(r21, r22)),
            np.float64(p),
            np.float64(math.atan2(r10, r00)),
        )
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

    The quaternion is normalised first; a zero quaternion raises ``ValueError``. R is
    quadratic in q: its nine entries are a fixed linear map of the sixteen products qᵢqⱼ.
    """
    q = np.asarray(quat_wxyz, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternion must have shape (..., 4) as (w, x, y, z); got {q.shape}")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(q)) or np.any(norm < 1e-12):
        raise ValueError("quaternion contains NaN/inf or has zero norm")
    u = q / norm
    qq = (u[..., :, None] * u[..., None, :]).reshape(q.shape[:-1] + (16,))
    return (qq @ _QQ_TO_R.T).reshape(q.shape[:-1] + (3, 3))


def R_to_quat(rotation: ArrayLike) -> FloatArray:
    """Quaternion (..., 4) as (w, x, y, z) with w ≥ 0 from rotation matrices (..., 3, 3).

    Shepperd's method: K = 4 q qᵀ is linear in R's entries; its row with the largest
    diagonal entry (the largest of w², x², y², z²) is q scaled by 4 qₖ, the best
    conditioned of the four, so normalising that row gives q.
    """
    r = _check_rot(rotation, "R")
    K = (r.reshape(r.shape[:-2] + (9,)) @ _R_TO_K.T + _K0).reshape(r.shape[:-2] + (4, 4))
    if r.ndim == 2:
        q1 = K[int(np.argmax(np.diagonal(K)))]
        q1 = q1 / math.sqrt(float(q1 @ q1))
        return -q1 if q1[0] < 0 else q1
    pick = np.argmax(np.diagonal(K, axis1=-2, axis2=-1), axis=-1)
    q = np.take_along_axis(K, pick[..., None, None], -2)[..., 0, :]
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


def _cos_sin(angle_rad: ArrayLike) -> tuple[FloatArray, FloatArray]:
    a = np.asarray(angle_rad, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError("angle contains NaN or inf")
    return np.cos(a), np.sin(a)


def _rot(angle_rad: ArrayLike, k: int, i: int, j: int) -> FloatArray:
    """Rotation about axis k; (k, i, j) a cyclic order of (0, 1, 2)."""
    c, s = _cos_sin(angle_rad)
    R = np.zeros(c.shape + (3, 3))
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def _linear_maps() -> tuple[FloatArray, FloatArray, FloatArray]:
    """The fixed matrices of :func:`quat_to_R` (qqᵀ → R) and :func:`R_to_quat` (R → 4qqᵀ)."""
    w, x, y, z = range(4)

    def e(a: int, b: int) -> int:  # index of q_a q_b in the flattened outer product
        return 4 * a + b

    qq_to_r = np.zeros((9, 16))
    # R = [[w²+x²−y²−z², 2(xy−wz), 2(xz+wy)], [2(xy+wz), w²−x²+y²−z², 2(yz−wx)],
    #      [2(xz−wy), 2(yz+wx), w²−x²−y²+z²]]
    terms = {
        0: [(w, w, 1), (x, x, 1), (y, y, -1), (z, z, -1)],
        1: [(x, y, 2), (w, z, -2)],
        2: [(x, z, 2), (w, y, 2)],
        3: [(x, y, 2), (w, z, 2)],
        4: [(w, w, 1), (x, x, -1), (y, y, 1), (z, z, -1)],
        5: [(y, z, 2), (w, x, -2)],
        6: [(x, z, 2), (w, y, -2)],
        7: [(y, z, 2), (w, x, 2)],
        8: [(w, w, 1), (x, x, -1), (y, y, -1), (z, z, 1)],
    }
    for row, ts in terms.items():
        for a, b, c in ts:
            qq_to_r[row, e(a, b)] += c
    # K = 4 q qᵀ = [[1+tr, r21−r12, r02−r20, r10−r01], [·, 1+2r00−tr, r10+r01, r02+r20],
    #               [·, ·, 1+2r11−tr, r21+r12], [·, ·, ·, 1+2r22−tr]]  (symmetric)
    r_to_k = np.zeros((16, 9))
    k0 = np.zeros(16)

    def rr(i: int, j: int) -> int:
        return 3 * i + j

    diag = {w: (1, 1, 1), x: (1, -1, -1), y: (-1, 1, -1), z: (-1, -1, 1)}
    for a, signs in diag.items():
        k0[e(a, a)] = 1.0
        for i, sgn in enumerate(signs):
            r_to_k[e(a, a), rr(i, i)] = sgn
    off = {
        (w, x): ((2, 1, 1), (1, 2, -1)),
        (w, y): ((0, 2, 1), (2, 0, -1)),
        (w, z): ((1, 0, 1), (0, 1, -1)),
        (x, y): ((1, 0, 1), (0, 1, 1)),
        (x, z): ((0, 2, 1), (2, 0, 1)),
        (y, z): ((2, 1, 1), (1, 2, 1)),
    }
    for (a, b), parts in off.items():
        for i, j, sgn in parts:
            r_to_k[e(a, b), rr(i, j)] = sgn
            r_to_k[e(b, a), rr(i, j)] = sgn
    return qq_to_r, r_to_k, k0


_QQ_TO_R, _R_TO_K, _K0 = _linear_maps()
_I3 = np.eye(3)


def _check_rot(rotation: ArrayLike, name: str) -> FloatArray:
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3); got {r.shape}")
    err = np.abs(np.swapaxes(r, -1, -2) @ r - _I3)  # NaN/inf make err non-finite
    if not np.isfinite(err).all():
        raise ValueError(f"{name} contains NaN or inf")
    if (err > 1e-6).any():
        raise ValueError(f"{name} is not a rotation matrix (RᵀR ≠ I by {float(err.max()):.3g})")
    return r
