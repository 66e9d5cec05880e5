"""The thesis's vantage point (§4.2.2) and the camera angles that frame the subject.

Cone vantage: the nearest point, at the chase altitude, on a cone of elevation angle ε
rising from the subject. At height Δh above the subject the cone's radius is
r = Δh / tan ε, so the vantage is the subject's position plus r along the horizontal
direction from the subject to the vehicle (kept when the vehicle is right above it).
The subject position is led by ``lead_s`` of its velocity to make up for the vehicle's
response lag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.schema import param


@dataclass(frozen=True)
class ChaseConfig:
    """How to film the subject."""

    altitude_m: float = param(12.0, unit="m", lo=2.0, hi=120.0, doc="Chase height above home.")
    elevation_deg: float = param(
        35.0, unit="deg", lo=5.0, hi=85.0, doc="Cone slope: camera elevation above the subject."
    )
    lead_s: float = param(
        0.6, unit="s", lo=0.0, hi=5.0, doc="Lead the subject by this much of its velocity."
    )
    setpoint_hz: float = param(10.0, unit="Hz", lo=1.0, hi=50.0, doc="Setpoint rate.")
    search_yaw_rate_deg_s: float = param(
        25.0, unit="deg/s", lo=0.0, hi=180.0, doc="Yaw rate while searching for the subject."
    )
    search_pitch_deg: float = param(
        -40.0, unit="deg", lo=-90.0, hi=0.0, doc="Gimbal pitch while searching."
    )
    lost_hold_s: float = param(
        3.0, unit="s", lo=0.0, hi=60.0, doc="Keep pointing at the prediction this long when lost."
    )


def cone_vantage(
    subject_ned_m: NDArray[np.float64], vehicle_ned_m: NDArray[np.float64], cfg: ChaseConfig
) -> NDArray[np.float64]:
    """Nearest point at the chase altitude on the cone above ``subject_ned_m``."""
    dh = cfg.altitude_m + float(subject_ned_m[2])  # subject z is negative above ground
    r = max(0.0, dh) / math.tan(math.radians(cfg.elevation_deg))
    d = np.asarray(vehicle_ned_m[:2], float) - np.asarray(subject_ned_m[:2], float)
    n = float(np.hypot(*d))
    u = d / n if n > 1e-3 else np.array([-1.0, 0.0])
    xy = np.asarray(subject_ned_m[:2], float) + r * u
    return np.array([xy[0], xy[1], -cfg.altitude_m])


def framing(
    camera_ned_m: NDArray[np.float64], subject_ned_m: NDArray[np.float64]
) -> tuple[float, float]:
    """(yaw, gimbal pitch) in rad that put the subject at the image centre from the camera."""
    d = np.asarray(subject_ned_m, float) - np.asarray(camera_ned_m, float)
    yaw = math.atan2(d[1], d[0])
    pitch = -math.atan2(d[2], math.hypot(d[0], d[1]))
    return yaw, pitch
