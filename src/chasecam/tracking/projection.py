"""Tracks into the image: where each track's position projects, and how uncertain it is.

A tap on the video must take only a track whose image position is at the tap within its
projected uncertainty (:meth:`chasecam.tracking.subject.SubjectKeeper.select`). The
projection of a position x (NED) seen from a camera pose is ``camera.project(R_NCᵀ (x −
c))``; its 2 × 2 covariance is J (P + B) Jᵀ with J the projection's Jacobian (central
differences, so lens distortion is included) and B = ``BODY_SIGMA_M``² I the extent of a
body round its tracked point (a person taps the body, not the shirt's centre).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.uncertainty.frames import R_NC

FloatArray = NDArray[np.float64]
BODY_SIGMA_M = 0.5  # a body round its tracked point, 1 σ per axis
_EPS_M = 0.05

# (positions (N, 3), covariances (N, 3, 3)) → (pixels (N, 2), covariances (N, 2, 2),
# in front of the camera (N,))
Projector = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray, NDArray[np.bool_]]]


def projector(camera: PinholeCamera, pose: CameraPose) -> Projector:
    """The projection of tracks seen from ``pose`` (see the module docstring)."""
    R = R_NC(pose.yaw_rad, pose.pitch_rad, pose.roll_rad)
    c = np.asarray(pose.pos_ned_m, dtype=np.float64)

    def px_of(x: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        return camera.project((x - c) @ R)  # rows: R_NCᵀ (x − c)

    def project(x: FloatArray, P: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        n = len(x)
        px, front = px_of(x)
        J = np.empty((n, 2, 3))
        for k in range(3):
            d = np.zeros(3)
            d[k] = _EPS_M
            p1, f1 = px_of(x + d)
            p0, f0 = px_of(x - d)
            front &= f1 & f0
            J[:, :, k] = (p1 - p0) / (2 * _EPS_M)
        Pb = np.asarray(P, dtype=np.float64).reshape(n, 3, 3) + BODY_SIGMA_M**2 * np.eye(3)
        S = np.einsum("nij,njk,nlk->nil", J, Pb, J)
        return px, S, front

    return project
