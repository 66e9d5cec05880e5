"""The subject triangulated from this camera's bearing and a fleet peer's (issue #18).

One camera's bearing to the subject is a cone, singular along its axis; the ground
localiser closes it with the subject's assumed height. Two drones' cones meet in a
full-rank 3-D estimate with no height assumption (the thesis's §4.2.5): the information
of each, linearised at its range, adds (:func:`chasecam.uncertainty.triangulate`).

The peer's sighting is from another time (its frame, then the fleet link's delay): the
subject has moved by v·dt since, so the peer's cone is carried along with the subject
track's velocity, and that velocity's uncertainty widens it across its axis
(dt² Σ_v projected, over the range²). Each of this frame's observations is tried;
the one whose triangulation both cones accept (each cone's miss of the fused point, in
its own angular uncertainty, within the χ²₂ gate) with the smallest total miss replaces
its ground-plane observation. Nearly parallel bearings (under ``MIN_ANGLE_RAD``) do not
triangulate: the ground observation stays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.localisation.triangulate import MIN_ANGLE_RAD, bearing_cone
from chasecam.msgs import Detection, Observation
from chasecam.msgs.fleet import PeerSighting
from chasecam.uncertainty import BearingCone
from chasecam.uncertainty import NoObservation as UncertaintyNoObservation
from chasecam.uncertainty import triangulate as triangulate_cones
from chasecam.uncertainty.distance import chi2_quantile

FloatArray = NDArray[np.float64]
GATE_PROB = 0.999
MAX_AGE_S = 0.3


def sighting(pose: CameraPose, det: Detection, camera: PinholeCamera) -> PeerSighting:
    """This camera's bearing to a detection, as the fleet shares it."""
    c = bearing_cone(pose, det, camera)
    return PeerSighting(det.stamp_s, c.apex_m, c.axis, c.ang_cov_rad2, c.basis, pose.pos_cov_ned_m2)


def _miss_d2(cone: BearingCone, apex_cov: FloatArray, x: FloatArray) -> float:
    """The fused point's miss of a cone, squared, in the cone's own uncertainty."""
    d = x - cone.apex_m
    r = float(cone.axis @ d)
    if r <= 0:
        return np.inf
    P = cone.basis
    theta = P.T @ d / r
    S = cone.ang_cov_rad2 + P.T @ apex_cov @ P / r**2
    return float(theta @ np.linalg.solve(S, theta))


def with_peer(
    observations: Sequence[Observation],
    pose: CameraPose,
    camera: PinholeCamera,
    peer: PeerSighting,
    subject_vel: FloatArray,
    subject_vel_cov: FloatArray,
) -> tuple[int, Observation] | None:
    """The index of the observation the peer's sighting triangulates, and the
    triangulated observation; None if none does (see the module docstring)."""
    gate = float(chi2_quantile(GATE_PROB, 2))
    best: tuple[float, int, Observation] | None = None
    for i, o in enumerate(observations):
        det = o.detection
        if det is None:
            continue
        dt = det.stamp_s - peer.stamp_s
        if abs(dt) > MAX_AGE_S:
            continue
        own = bearing_cone(pose, det, camera)
        if float(np.arccos(np.clip(own.axis @ peer.axis, -1.0, 1.0))) < MIN_ANGLE_RAD:
            continue
        r_guess = float(np.linalg.norm(o.pos_ned_m - peer.apex_ned_m))
        P = peer.basis
        widen = P.T @ (dt * dt * subject_vel_cov) @ P / max(r_guess, 1.0) ** 2
        theirs = BearingCone(
            peer.apex_ned_m + dt * subject_vel, peer.axis, peer.ang_cov_rad2 + widen, P
        )
        covs = [pose.pos_cov_ned_m2, peer.apex_cov_ned_m2]
        fused = triangulate_cones([own, theirs], apex_covs_m2=covs)
        if isinstance(fused, UncertaintyNoObservation) or not fused.is_proper():
            continue
        x = fused.mean()
        d2 = [_miss_d2(c, cv, x) for c, cv in zip((own, theirs), covs, strict=True)]
        if max(d2) > gate:
            continue
        score = sum(d2)
        if best is None or score < best[0]:
            best = (score, i, Observation(o.stamp_s, x, fused.cov(), "triangulation", det))
    if best is None:
        return None
    return best[1], best[2]
