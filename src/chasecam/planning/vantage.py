"""The thesis's vantage point (§4.2.2) and the camera angles that frame the subject.

Cone vantage: the nearest point, at the chase altitude, on a cone of elevation angle ε
rising from the subject. At height Δh above the subject the cone's radius is
r = Δh / tan ε, so the vantage is the subject's position plus r along the horizontal
direction from the subject to the vehicle (kept when the vehicle is right above it).
The subject position is led by ``lead_s`` of its velocity to make up for the vehicle's
response lag.

Over terrain (a ``ground_fn`` giving the ground height above home, up, m) the chase
altitude is a height above the ground *under the vantage*: the vantage's height
z(x) = g(x) + altitude_m depends on where it is, so the point is found by fixed-point
iteration x ← s + r(x)·u with r(x) = (z(x) − z_s)/tan ε, which contracts while the
ground's rise toward the vehicle is flatter than the cone (slope < ε); the radius is
capped at ``MAX_RADIUS_FACTOR`` × the flat radius for steeper ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.schema import param

GroundFn = Callable[[float, float], float]
MAX_RADIUS_FACTOR = 4.0
_ITERATIONS = 8


@dataclass(frozen=True)
class ChaseConfig:
    """How to film the subject."""

    altitude_m: float = param(
        12.0,
        unit="m",
        lo=2.0,
        hi=120.0,
        doc="Chase height above home (above the terrain under the vantage when the "
        "companion has a terrain map).",
    )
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
    hold_on_nav_fault: bool = param(
        True,
        doc="Stop moving (hold, keep framing) while the vehicle's position is not "
        "trustworthy: EKF GPS_GLITCHING, no absolute position, or variance above nav_var_max.",
    )
    nav_var_max: float = param(
        0.8, lo=0.05, hi=10.0, doc="EKF position variance ratio above which it is not trusted."
    )
    nav_resume_s: float = param(
        2.0, unit="s", lo=0.0, hi=60.0, doc="Resume the chase after this long of a good EKF."
    )
    beacon_fresh_s: float = param(
        2.5,
        unit="s",
        lo=0.1,
        hi=30.0,
        doc="A subject track last updated by its beacon counts as seen for this long.",
    )


def cone_vantage(
    subject_ned_m: NDArray[np.float64],
    vehicle_ned_m: NDArray[np.float64],
    cfg: ChaseConfig,
    ground_fn: GroundFn | None = None,
) -> NDArray[np.float64]:
    """Nearest point at the chase altitude on the cone above ``subject_ned_m``.

    ``ground_fn(n, e)`` (ground height above home, up, m) makes the altitude a height
    above the ground under the vantage (see the module docstring).
    """
    tan_e = math.tan(math.radians(cfg.elevation_deg))
    s_xy = np.asarray(subject_ned_m[:2], float)
    s_up = -float(subject_ned_m[2])  # subject z is negative above home
    d = np.asarray(vehicle_ned_m[:2], float) - s_xy
    n = float(np.hypot(*d))
    u = d / n if n > 1e-3 else np.array([-1.0, 0.0])
    if ground_fn is None:
        r = max(0.0, cfg.altitude_m - s_up) / tan_e
        xy = s_xy + r * u
        return np.array([xy[0], xy[1], -cfg.altitude_m])
    g0 = float(ground_fn(s_xy[0], s_xy[1]))
    r_cap = MAX_RADIUS_FACTOR * max(cfg.altitude_m + g0 - s_up, cfg.altitude_m) / tan_e
    xy, up = s_xy, g0 + cfg.altitude_m
    for _ in range(_ITERATIONS):
        r = min(max(0.0, up - s_up) / tan_e, r_cap)
        xy = s_xy + r * u
        up = float(ground_fn(xy[0], xy[1])) + cfg.altitude_m
    return np.array([xy[0], xy[1], -up])


def framing(
    camera_ned_m: NDArray[np.float64], subject_ned_m: NDArray[np.float64]
) -> tuple[float, float]:
    """(yaw, gimbal pitch) in rad that put the subject at the image centre from the camera."""
    d = np.asarray(subject_ned_m, float) - np.asarray(camera_ned_m, float)
    yaw = math.atan2(d[1], d[0])
    pitch = -math.atan2(d[2], math.hypot(d[0], d[1]))
    return yaw, pitch
