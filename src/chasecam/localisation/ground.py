"""Flat-ground geolocation of detections: the bearing intersected with a height plane.

For each detection the ray through its pixel (undistorted) is rotated into NED with the
camera pose at the frame's exposure and intersected with the plane at the tracked point's
height above flat ground, ``z = −h``. Its uncertainty is propagated to first order by a
(batched, central-difference) Jacobian of the intersection point with respect to every
uncertain input — pixel centre, camera yaw/pitch/roll, the point's height above ground,
and the camera position — so rotational uncertainty is included, which the thesis left
out (§4.2.5.5) and which made its estimates over-confident:

    P = f(u, v, ψ, θ, φ, h, c)          Σ_P = J Σ_in Jᵀ,   J = ∂f/∂(u, v, ψ, θ, φ, h, c)

Rays that are above the horizon, too grazing, or beyond ``max_range_m`` give a
:class:`NoObservation` with a reason instead of an observation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import R_BC, PinholeCamera
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.msgs import Detection, Observation
from chasecam.schema import param


@dataclass(frozen=True)
class GroundConfig:
    """The ground model and the tracked point's height."""

    target_height_m: float = param(
        1.15, unit="m", lo=0.0, hi=10.0, doc="Height of the detected part above the ground."
    )
    target_height_sigma_m: float = param(
        0.15, unit="m", lo=0.01, hi=5.0, doc="Spread of that height."
    )
    min_depression_deg: float = param(
        3.0,
        unit="deg",
        lo=0.5,
        hi=45.0,
        doc="Rays flatter than this below the horizon are refused.",
    )
    max_range_m: float = param(400.0, unit="m", lo=10.0, hi=5000.0, doc="Longest accepted range.")


@dataclass(frozen=True)
class NoObservation:
    """Why a detection produced no observation."""

    detection: Detection
    reason: str


_STEPS = np.array([0.5, 0.5, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3])


def _euler_R_NC(
    yaw: NDArray[np.float64], pitch: NDArray[np.float64], roll: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Batched camera→NED rotations, shape (N, 3, 3): Rz(ψ) Ry(θ) Rx(φ) R_BC."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    R = np.empty((len(yaw), 3, 3))
    R[:, 0, 0] = cy * cp
    R[:, 0, 1] = cy * sp * sr - sy * cr
    R[:, 0, 2] = cy * sp * cr + sy * sr
    R[:, 1, 0] = sy * cp
    R[:, 1, 1] = sy * sp * sr + cy * cr
    R[:, 1, 2] = sy * sp * cr - cy * sr
    R[:, 2, 0] = -sp
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    return R @ R_BC


class FlatGroundLocaliser:
    """Turns detections into 3-D observations on flat ground (batched over detections)."""

    def __init__(self, camera: PinholeCamera, cfg: GroundConfig | None = None) -> None:
        self.camera = camera
        self.cfg = cfg or GroundConfig()

    def _intersect(self, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Rows of p = (u, v, ψ, θ, φ, h, cn, ce, cd) → (points (M, 3), ray down-component)."""
        rays_C = self.camera.pixel_to_ray(p[:, :2])
        R = _euler_R_NC(p[:, 2], p[:, 3], p[:, 4])
        rays_N = np.einsum("nij,nj->ni", R, rays_C)
        cam = p[:, 6:9]
        down = rays_N[:, 2]
        safe = np.where(down > 1e-6, down, 1.0)
        lam = (-p[:, 5] - cam[:, 2]) / safe
        return cam + lam[:, None] * rays_N, down

    def localise(
        self, detections: tuple[Detection, ...], pose: CameraPose
    ) -> tuple[list[Observation], list[NoObservation]]:
        """Observations for ``detections`` seen from ``pose``; refused ones with reasons."""
        if not detections:
            return [], []
        cfg = self.cfg
        n = len(detections)
        base = np.empty((n, 9))
        base[:, :2] = np.array([d.centre_px for d in detections])
        base[:, 2:6] = [pose.yaw_rad, pose.pitch_rad, pose.roll_rad, cfg.target_height_m]
        base[:, 6:9] = pose.pos_ned_m
        # Central differences: 9 inputs × 2 signs, plus the base point, in one batch.
        k = base.shape[1]
        pert = np.repeat(base[None], 2 * k + 1, axis=0)
        for i in range(k):
            pert[1 + i, :, i] += _STEPS[i]
            pert[1 + k + i, :, i] -= _STEPS[i]
        pts, down = self._intersect(pert.reshape(-1, k))
        pts = pts.reshape(2 * k + 1, n, 3)
        down0 = down.reshape(2 * k + 1, n)[0]
        J = (pts[1 : 1 + k] - pts[1 + k :]) / (2 * _STEPS[:, None, None])  # (k, n, 3)
        J = np.transpose(J, (1, 2, 0))  # (n, 3, k)
        obs: list[Observation] = []
        bad: list[NoObservation] = []
        min_down = np.sin(np.radians(cfg.min_depression_deg))
        for j, det in enumerate(detections):
            u, v = det.centre_px
            if not (0 <= u < self.camera.width_px and 0 <= v < self.camera.height_px):
                bad.append(NoObservation(det, "pixel outside the image"))
                continue
            if down0[j] <= min_down:
                bad.append(
                    NoObservation(
                        det,
                        "ray does not reach the ground (at or above the horizon, or too grazing)",
                    )
                )
                continue
            P = pts[0, j]
            rng = float(np.linalg.norm(P - pose.pos_ned_m))
            if rng > cfg.max_range_m:
                bad.append(NoObservation(det, f"range {rng:.0f} m beyond {cfg.max_range_m:.0f} m"))
                continue
            S = np.zeros((k, k))
            S[:2, :2] = det.cov_px2
            S[2, 2] = pose.yaw_sigma_rad**2
            S[3, 3] = pose.pitch_sigma_rad**2
            S[4, 4] = pose.roll_sigma_rad**2
            S[5, 5] = cfg.target_height_sigma_m**2
            S[6:9, 6:9] = pose.pos_cov_ned_m2
            Jj = J[j]
            cov = Jj @ S @ Jj.T
            cov = 0.5 * (cov + cov.T)
            if not (np.all(np.isfinite(cov)) and np.all(np.isfinite(P))):
                bad.append(NoObservation(det, "non-finite geometry"))
                continue
            obs.append(Observation(det.stamp_s, P, cov, "camera", det))
        return obs, bad
