"""Where the simulated camera is and where it looks: on a gimbal or fixed to the body.

One pure function used by the lockstep simulator and by the ``chasecam world`` process,
so both render the same view from the same pose.

- **Gimbal** (MNT1_TYPE ≠ 0): a stabilised mount holds the camera's earth-frame pitch and
  roll; its yaw is the vehicle's heading plus the gimbal's pan
  (``R_NC = R_z(ψ) R_y(θ) R_x(φ) · R_BC``, all earth-frame).
- **Fixed mount** (MNT1_TYPE 0): the camera is rigid on the airframe with its optical axis
  pitched ``mount_pitch_rad`` about the body y axis (negative looks down), so every
  roll, pitch and yaw of the vehicle moves the view: ``R_NC = R_NB · R_y(θ_m) · R_BC``.

In both the camera centre sits at the mount offset (body FRD) from the vehicle's centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import R_BC, R_NB_from_euler, R_NC_from_gimbal, rot_y


@dataclass(frozen=True)
class GimbalAngles:
    """A stabilised gimbal's attitude: earth-frame pitch and roll, heading from north (rad)."""

    pitch_rad: float
    roll_rad: float
    yaw_ned_rad: float


def camera_pose(
    pos_ned_m: NDArray[np.float64],
    roll_rad: float,
    pitch_rad: float,
    yaw_rad: float,
    mount_frd_m: NDArray[np.float64],
    gimbal: GimbalAngles | None,
    mount_pitch_rad: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera centre (NED, m) and camera→NED rotation.

    Parameters
    ----------
    pos_ned_m : (3,)
        Vehicle centre, NED m.
    roll_rad, pitch_rad, yaw_rad : float
        Vehicle attitude (ZYX Euler, rad).
    mount_frd_m : (3,)
        Camera offset from the vehicle centre, body FRD m.
    gimbal : GimbalAngles or None
        The gimbal's attitude, or None for a camera fixed to the body.
    mount_pitch_rad : float
        Fixed mount only: body-frame pitch of the optical axis, rad (negative down).
    """
    R_NB = R_NB_from_euler(roll_rad, pitch_rad, yaw_rad)
    pos = pos_ned_m + R_NB @ mount_frd_m
    if gimbal is not None:
        return pos, R_NC_from_gimbal(gimbal.yaw_ned_rad, gimbal.pitch_rad, gimbal.roll_rad)
    return pos, R_NB @ rot_y(mount_pitch_rad) @ R_BC


def optical_axis_pitch_rad(R_NC: NDArray[np.float64]) -> float:
    """Earth-frame elevation of the optical axis (rad, positive up) of a camera→NED rotation."""
    z = R_NC[:, 2]
    return float(np.arctan2(-z[2], np.hypot(z[0], z[1])))
