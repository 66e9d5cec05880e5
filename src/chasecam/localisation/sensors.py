"""Observations from sensors other than the camera image: a beacon GPS fix, a rangefinder.

Beacon: the fix converted to local NED (pymap3d) with covariance diag(σh², σh², σv²) from
the receiver's reported accuracies. Rangefinder: the point ``c + r a`` along the camera
axis ``a``; along the axis the range noise σ_r, across it ``r·σ_t`` with σ_t² the beam's
half-width variance (a uniform beam's half angle β gives σ ≈ β/2) plus the pointing error
of the gimbal and attitude; the camera position's covariance adds.
"""

from __future__ import annotations

import math

import numpy as np
import pymap3d

from chasecam.geometry import R_NC_from_gimbal
from chasecam.localisation.ground import NoObservation
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.msgs import BeaconFix, Observation, RangeReading

MAX_BEACON_RANGE_M = 20000.0


def beacon_observation(
    fix: BeaconFix, home: tuple[float, float, float]
) -> Observation | NoObservation:
    """The subject's position from its own GPS fix, relative to ``home`` (lat, lon, alt AMSL)."""
    vals = (fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, fix.h_acc_m, fix.v_acc_m)
    if not all(math.isfinite(v) for v in vals):
        return NoObservation("beacon fix has a non-finite field")
    if not (-90 <= fix.lat_deg <= 90 and -180 <= fix.lon_deg <= 180):
        return NoObservation("beacon fix latitude/longitude out of range")
    if fix.h_acc_m <= 0 or fix.v_acc_m <= 0:
        return NoObservation("beacon fix without a positive accuracy")
    n, e, d = pymap3d.geodetic2ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, *home)
    pos = np.array([n, e, d], dtype=float)
    if float(np.linalg.norm(pos)) > MAX_BEACON_RANGE_M:
        return NoObservation(f"beacon fix {np.linalg.norm(pos):.0f} m from home: implausible")
    cov = np.diag([fix.h_acc_m**2, fix.h_acc_m**2, fix.v_acc_m**2])
    return Observation(fix.stamp_s, pos, cov, fix.source)


def range_observation(reading: RangeReading, pose: CameraPose) -> Observation | NoObservation:
    """The point the rangefinder hit, along the camera axis at ``pose``."""
    r = reading.range_m
    if not (math.isfinite(r) and math.isfinite(reading.sigma_m) and r > 0 and reading.sigma_m > 0):
        return NoObservation("rangefinder reading is not a positive finite range")
    axis = R_NC_from_gimbal(pose.yaw_rad, pose.pitch_rad, pose.roll_rad) @ np.array([0, 0, 1.0])
    along = np.outer(axis, axis)
    # Transverse angular variance: beam width plus pointing error (pitch/roll/yaw σ).
    sigma_t2 = (
        (reading.beam_half_angle_rad / 2) ** 2
        + pose.pitch_sigma_rad**2
        + max(pose.yaw_sigma_rad, pose.roll_sigma_rad) ** 2 / 2
    )
    cov = reading.sigma_m**2 * along + r * r * sigma_t2 * (np.eye(3) - along)
    cov = cov + pose.pos_cov_ned_m2
    return Observation(
        reading.stamp_s, pose.pos_ned_m + r * axis, 0.5 * (cov + cov.T), "rangefinder"
    )
