"""Positions and covariances from one vehicle's NED frame (about its home) to another's.

Two drones of a fleet take off from different places, so each has its own NED origin.
A point moves exactly through ECEF (pymap3d); a covariance (or a velocity) rotates with
the two frames' relative rotation R = R_NE(home_to) · R_NE(home_from)ᵀ, which differs from
the identity by about the homes' distance over the Earth's radius (1.6e-4 rad per km).
"""

from __future__ import annotations

import math

import numpy as np
import pymap3d
from numpy.typing import NDArray

Home = tuple[float, float, float]  # lat_deg, lon_deg, alt_amsl_m
FloatArray = NDArray[np.float64]


def _R_ned_from_ecef(lat_deg: float, lon_deg: float) -> FloatArray:
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
    return np.array(
        [
            [-sl * co, -sl * so, cl],
            [-so, co, 0.0],
            [-cl * co, -cl * so, -sl],
        ]
    )


def rotation(home_from: Home, home_to: Home) -> FloatArray:
    """The rotation taking NED vectors about ``home_from`` to NED about ``home_to``."""
    return _R_ned_from_ecef(home_to[0], home_to[1]) @ _R_ned_from_ecef(home_from[0], home_from[1]).T


def point(pos_ned_m: FloatArray, home_from: Home, home_to: Home) -> FloatArray:
    """A NED point about ``home_from`` as NED about ``home_to`` (exact, through ECEF)."""
    if home_from == home_to:
        return np.asarray(pos_ned_m, dtype=float).copy()
    x, y, z = pymap3d.ned2ecef(*np.asarray(pos_ned_m, dtype=float), *home_from)
    n, e, d = pymap3d.ecef2ned(x, y, z, *home_to)
    return np.array([n, e, d], dtype=float)


def state6(
    x: FloatArray, P: FloatArray, home_from: Home, home_to: Home
) -> tuple[FloatArray, FloatArray]:
    """A [position, velocity] estimate and its 6×6 covariance in the other frame."""
    if home_from == home_to:
        return np.asarray(x, float).copy(), np.asarray(P, float).copy()
    R = rotation(home_from, home_to)
    T = np.zeros((6, 6))
    T[:3, :3] = R
    T[3:, 3:] = R
    x2 = np.concatenate([point(x[:3], home_from, home_to), R @ x[3:]])
    P2 = T @ P @ T.T
    return x2, 0.5 * (P2 + P2.T)
