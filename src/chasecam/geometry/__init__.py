"""Shared geometry at the bottom of the stack: rotations, frames and the camera model.

Both the simulator (which renders with it) and the companion (which localises with it)
use these, so they live beneath both.
"""

from chasecam.geometry.camera import PinholeCamera
from chasecam.geometry.rotations import (
    R_BC,
    R_from_quat,
    R_NB_from_euler,
    R_NC_from_gimbal,
    euler_from_R_NB,
    quat_from_R,
    rot_x,
    rot_y,
    rot_z,
    wrap_pi,
)

__all__ = [
    "R_BC",
    "PinholeCamera",
    "R_NB_from_euler",
    "R_NC_from_gimbal",
    "R_from_quat",
    "euler_from_R_NB",
    "quat_from_R",
    "rot_x",
    "rot_y",
    "rot_z",
    "wrap_pi",
]
