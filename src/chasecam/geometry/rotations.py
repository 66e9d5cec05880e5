"""Rotation matrices named by what they map (DESIGN §2).

``R_NB`` maps body (FRD) vectors into NED; ``R_BC`` maps camera-optical vectors (x right,
y down, z forward) into body; ``R_NC = R_NB' @ R_BC`` maps camera into NED. Euler angles
are ZYX (yaw, pitch, roll) as in MAVLink ATTITUDE. Quaternions are (w, x, y, z) as in
MAVLink.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Mat3 = NDArray[np.float64]


def rot_x(a: float) -> Mat3:
    """Rotation by ``a`` rad about x (maps rotated-frame vectors into the parent frame)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> Mat3:
    """Rotation by ``a`` rad about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> Mat3:
    """Rotation by ``a`` rad about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def R_NB_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Mat3:
    """Body→NED rotation from ZYX Euler angles: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


def euler_from_R_NB(R_NB: Mat3) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad from a body→NED rotation (inverse of R_NB_from_euler)."""
    pitch = -math.asin(max(-1.0, min(1.0, float(R_NB[2, 0]))))
    roll = math.atan2(float(R_NB[2, 1]), float(R_NB[2, 2]))
    yaw = math.atan2(float(R_NB[1, 0]), float(R_NB[0, 0]))
    return roll, pitch, yaw


# Camera optical axes expressed in body FRD: x_cam = right = y_body, y_cam = down = z_body,
# z_cam = forward = x_body. Columns are the camera axes in body coordinates.
R_BC: Mat3 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
R_BC.setflags(write=False)


def R_NC_from_gimbal(yaw_rad: float, gimbal_pitch_rad: float, gimbal_roll_rad: float = 0.0) -> Mat3:
    """Camera→NED rotation for a stabilised gimbal.

    Parameters
    ----------
    yaw_rad : float
        Heading of the camera (the vehicle's yaw plus any gimbal yaw), rad, clockwise from
        north.
    gimbal_pitch_rad : float
        Earth-frame camera pitch, positive up (−π/2 looks straight down), rad.
    gimbal_roll_rad : float
        Earth-frame camera roll, rad (0 for a levelled gimbal).
    """
    return R_NB_from_euler(gimbal_roll_rad, gimbal_pitch_rad, yaw_rad) @ R_BC


def quat_from_R(R: Mat3) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of rotation matrix ``R`` (w ≥ 0)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    qa = np.array(q)
    qa /= np.linalg.norm(qa)
    return qa if qa[0] >= 0 else -qa


def R_from_quat(q: NDArray[np.float64] | list[float]) -> Mat3:
    """Rotation matrix of quaternion (w, x, y, z); normalises, rejects a zero quaternion."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 1e-9 or not math.isfinite(n):
        raise ValueError(f"R_from_quat: invalid quaternion {list(q)}")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def wrap_pi(a: float) -> float:
    """Wrap an angle to [−π, π)."""
    return (a + math.pi) % (2 * math.pi) - math.pi
