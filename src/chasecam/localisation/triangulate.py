"""Triangulation of one point from bearings taken at two or more poses — no ground model.

Each bearing is the thesis's cone (§4.2.5.7): apex at the camera, axis through the pixel,
angular covariance from the pixel covariance (mapped through the ray's Jacobian) plus the
gimbal/attitude pointing error (:meth:`BearingCone.with_rotation_noise`). Linearised at its
current range r it is a rank-2 information matrix — a ray, nothing known along it
(:meth:`BearingCone.at_range`). Bearings from different places fuse by adding information
(eq. 5–6) into a proper 3-D estimate; the ranges are then updated from the fused point and
the fusion repeated. The camera position's covariance widens each ray across its axis.
The fusion itself is :func:`chasecam.uncertainty.triangulate`; this module builds the
cones from camera poses and detections (with lens distortion) and makes the message.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.localisation.ground import NoObservation
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.msgs import Detection, Observation
from chasecam.uncertainty import BearingCone, NoObservationReason
from chasecam.uncertainty import NoObservation as UncertaintyNoObservation
from chasecam.uncertainty import triangulate as triangulate_cones

MIN_ANGLE_RAD = np.radians(3.0)


def bearing_cone(pose: CameraPose, det: Detection, camera: PinholeCamera) -> BearingCone:
    """The cone of detection ``det`` seen from ``pose``: apex at the camera, axis through
    its centre pixel, angular covariance from its pixel covariance and the pointing error."""
    R = R_NC_from_gimbal(pose.yaw_rad, pose.pitch_rad, pose.roll_rad)
    u = det.centre_px
    d = 0.5
    rays = camera.pixel_to_ray(np.array([u, u + [d, 0], u - [d, 0], u + [0, d], u - [0, d]]))
    axis = R @ rays[0]
    # Perpendicular basis: the camera's x and y axes, made orthogonal to this ray.
    P = np.linalg.qr(np.column_stack([R[:, 0], R[:, 1]]) - np.outer(axis, axis @ R[:, :2]))[0]
    # Gnomonic angle Jacobian w.r.t. the pixel: θ = Pᵀ ray / (aᵀ ray).
    dray = np.column_stack(
        [(R @ (rays[1] - rays[2])) / (2 * d), (R @ (rays[3] - rays[4])) / (2 * d)]
    )
    J = P.T @ dray
    ang = J @ det.cov_px2 @ J.T
    # Pointing error as a world-frame rotation vector (ZYX order): yaw about down, pitch
    # about the horizontal right axis, roll about the camera's boresight.
    right = np.array([-np.sin(pose.yaw_rad), np.cos(pose.yaw_rad), 0.0])
    bore = R[:, 2]
    rot = (
        pose.pitch_sigma_rad**2 * np.outer(right, right)
        + pose.roll_sigma_rad**2 * np.outer(bore, bore)
        + pose.yaw_sigma_rad**2 * np.diag([0.0, 0.0, 1.0])
    )
    return BearingCone(pose.pos_ned_m, axis, 0.5 * (ang + ang.T), P).with_rotation_noise(rot)


def triangulate(
    sightings: Sequence[tuple[CameraPose, Detection]], camera: PinholeCamera
) -> Observation | NoObservation:
    """Fuse bearings of the same point seen from different poses into one observation.

    The fusion is :func:`chasecam.uncertainty.triangulate` (each cone linearised at its
    range, widened by its camera's position covariance, information added, ranges
    refined until the point settles); this adds the poses, the checks and the message.
    """
    if len(sightings) < 2:
        return NoObservation("triangulation needs at least two bearings")
    try:
        cones = [bearing_cone(p, d, camera) for p, d in sightings]
    except ValueError as exc:
        return NoObservation(f"bad bearing: {exc}")
    axes = np.array([c.axis for c in cones])
    cosines = np.clip(axes @ axes.T, -1.0, 1.0)
    if np.max(np.arccos(cosines)) < MIN_ANGLE_RAD:
        return NoObservation("bearings are nearly parallel: no baseline to triangulate")
    fused = triangulate_cones(cones, apex_covs_m2=[p.pos_cov_ned_m2 for p, _ in sightings])
    if isinstance(fused, UncertaintyNoObservation):
        reasons = {
            NoObservationReason.BEHIND_CAMERA: "the bearings meet behind a camera",
            NoObservationReason.NO_INTERSECTION: "bearings do not localise the point",
            NoObservationReason.DEGENERATE: "bearings do not localise the point",
        }
        return NoObservation(reasons.get(fused.reason, f"triangulation failed: {fused.detail}"))
    if not fused.is_proper():
        return NoObservation("bearings do not localise the point")
    stamp = max(d.stamp_s for _, d in sightings)
    return Observation(stamp, fused.mean(), fused.cov(), "triangulation", sightings[-1][1])
