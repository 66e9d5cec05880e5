"""Rotation matrices named by what they map (DESIGN §2), for the simulator and the stages.

``R_NB`` maps body (FRD) vectors into NED; ``R_BC`` maps camera-optical vectors (x right,
y down, z forward) into body; ``R_NC = R_NB' @ R_BC`` maps camera into NED. Euler angles
are ZYX (yaw, pitch, roll) as in MAVLink ATTITUDE. Quaternions are (w, x, y, z) as in
MAVLink.

There is one implementation of these rotations, in :mod:`chasecam.uncertainty.frames`
(batched over angle arrays, validated); this module gives it the names the simulator and
the stages use, with floats where they expect floats.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from chasecam.uncertainty.frames import R_BC as R_BC
from chasecam.uncertainty.frames import R_NC, R_to_quat, quat_to_R
from chasecam.uncertainty.frames import R_NB_from_euler as _R_NB_from_euler
from chasecam.uncertainty.frames import euler_from_R_NB as _euler_from_R_NB
from chasecam.uncertainty.frames import rot_x as rot_x
from chasecam.uncertainty.frames import rot_y as rot_y
from chasecam.uncertainty.frames import rot_z as rot_z

Mat3 = NDArray[np.float64]


def R_NB_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Mat3:
    """Body→NED rotation from ZYX Euler angles: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    return _R_NB_from_euler(roll_rad, pitch_rad, yaw_rad)


def euler_from_R_NB(R_NB: Mat3) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad from a body→NED rotation (inverse of R_NB_from_euler)."""
    roll, pitch, yaw = _euler_from_R_NB(R_NB)
    return float(roll), float(pitch), float(yaw)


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
    return R_NC(yaw_rad, gimbal_pitch_rad, gimbal_roll_rad)


def quat_from_R(R: Mat3) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of rotation matrix ``R`` (w ≥ 0)."""
    return R_to_quat(R)


def R_from_quat(q: NDArray[np.float64] | list[float]) -> Mat3:
    """Rotation matrix of quaternion (w, x, y, z); normalises, rejects a zero quaternion."""
    return quat_to_R(q)


def wrap_pi(a: float) -> float:
    """Wrap an angle to [−π, π)."""
    return (a + math.pi) % (2 * math.pi) - math.pi
