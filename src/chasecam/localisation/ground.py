"""Geolocation of detections: the bearing intersected with the ground model.

For each detection the ray through its pixel (undistorted) is rotated into NED with the
camera pose at the frame's exposure and intersected with the surface at the tracked
point's height above the ground, ``z = −(g(n, e) + h)``, where ``g`` is the ground model
(flat, or a terrain height map with its own σ). Its uncertainty is propagated to first
order by a batched central-difference Jacobian of the intersection point with respect to
every uncertain input — pixel centre, camera yaw/pitch/roll, the point's height above the
ground (target height σ and terrain σ combined), and the camera position — so rotational
uncertainty is included, which the thesis left out (§4.2.5.5) and which made its
estimates over-confident:

    P = f(u, v, ψ, θ, φ, h, c)          Σ_P = J Σ_in Jᵀ,   J = ∂f/∂(u, v, ψ, θ, φ, h, c)

The covariance is reported in two parts, Σ_P = J_px Σ_px J_pxᵀ + L Lᵀ: the pixel noise,
new in every frame, and the common-mode factor L (``Observation.common_ned_m``, one column
per source of ``msgs.core.COMMON_SOURCES``: camera position, yaw, pitch, roll, height),
errors shared by every observation of a frame and slowly varying, which the tracker fuses
as considered Gauss–Markov sources (docs/uncertainty.md, "Correlated errors").

On terrain the intersection is found by Newton iteration along the ray. Rays above the
horizon, too grazing, that miss the terrain, or beyond ``max_range_m`` give a
:class:`NoObservation` with a reason instead of an observation; nothing raises.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.msgs import Detection, Observation
from chasecam.msgs.core import COMMON_SOURCES
from chasecam.schema import param
from chasecam.uncertainty.frames import R_NC

HeightFn = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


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
    attitude_sigma_deg: float | None = param(
        None,
        unit="deg",
        lo=0.0,
        hi=30.0,
        doc="One-sigma heading error of the flight controller (its spec); "
        "None: the σ the link reports.",
    )
    gimbal_sigma_deg: float | None = param(
        None,
        unit="deg",
        lo=0.0,
        hi=30.0,
        doc="One-sigma error of the gimbal's reported earth-frame pitch and roll (its "
        "spec); None: the σ the link reports.",
    )


@dataclass(frozen=True)
class Terrain:
    """A ground height model: ``height_fn(n, e)`` in metres above home (up), vectorised.

    ``sigma_m`` is the model's own one-sigma height error. ``Terrain.flat()`` is the plane
    through home.
    """

    height_fn: HeightFn
    sigma_m: float = 0.0

    @staticmethod
    def flat(height_m: float = 0.0, sigma_m: float = 0.0) -> Terrain:
        """A flat plane ``height_m`` above home."""
        return Terrain(lambda n, e: np.full(np.shape(n), height_m, dtype=float), sigma_m)


@dataclass(frozen=True)
class NoObservation:
    """Why a measurement produced no observation (a value, never an exception)."""

    reason: str
    detection: Detection | None = None


# Central-difference steps: px, px, rad, rad, rad, m, m, m, m.
_STEPS = np.array([0.5, 0.5, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3])
_NEWTON_ITERS = 8


class GroundLocaliser:
    """Turns detections into 3-D observations on a ground model (batched over detections).

    Parameters
    ----------
    camera : PinholeCamera
        Calibrated intrinsics and distortion.
    cfg : GroundConfig
        Tracked point's height and the acceptance limits.
    terrain : Terrain, optional
        The ground; flat through home by default.
    """

    def __init__(
        self, camera: PinholeCamera, cfg: GroundConfig | None = None, terrain: Terrain | None = None
    ) -> None:
        self.camera = camera
        self.cfg = cfg or GroundConfig()
        self.terrain = terrain or Terrain.flat()
        self._flat = terrain is None

    def _intersect(
        self, p: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """Rows p = (u, v, ψ, θ, φ, h, cn, ce, cd) → (points (M, 3), ray down-part, converged)."""
        rays_C = self.camera.pixel_to_ray(p[:, :2])
        rays_N = np.einsum("nij,nj->ni", R_NC(p[:, 2], p[:, 3], p[:, 4]), rays_C)
        cam = p[:, 6:9]
        down = rays_N[:, 2]
        safe = np.where(down > 1e-6, down, 1.0)
        # Plane through home at height h: c_z + λ r_z = −h.
        lam = (-p[:, 5] - cam[:, 2]) / safe
        ok = np.ones(len(p), bool)
        if not self._flat:
            # Newton on f(λ) = c_z + λ r_z + g(c_xy + λ r_xy) + h = 0 (g up, z down).
            g = self.terrain.height_fn
            eps = 0.05
            for _ in range(_NEWTON_ITERS):
                xy = cam[:, :2] + lam[:, None] * rays_N[:, :2]
                gv = g(xy[:, 0], xy[:, 1])
                f = cam[:, 2] + lam * down + gv + p[:, 5]
                gn = (g(xy[:, 0] + eps, xy[:, 1]) - g(xy[:, 0] - eps, xy[:, 1])) / (2 * eps)
                ge = (g(xy[:, 0], xy[:, 1] + eps) - g(xy[:, 0], xy[:, 1] - eps)) / (2 * eps)
                df = down + gn * rays_N[:, 0] + ge * rays_N[:, 1]
                df = np.where(np.abs(df) > 1e-6, df, 1e-6)
                lam = np.maximum(lam - f / df, 0.0)
            xy = cam[:, :2] + lam[:, None] * rays_N[:, :2]
            res = cam[:, 2] + lam * down + g(xy[:, 0], xy[:, 1]) + p[:, 5]
            ok = np.abs(res) < 0.01
        return cam + lam[:, None] * rays_N, down, ok

    def localise(
        self, detections: tuple[Detection, ...], pose: CameraPose
    ) -> tuple[list[Observation], list[NoObservation]]:
        """Observations for ``detections`` seen from ``pose``; refused ones with reasons."""
        if not detections:
            return [], []
        cfg = self.cfg
        n = len(detections)
        k = len(_STEPS)
        centres = np.array([d.centre_px for d in detections])
        base = np.empty((n, k))
        base[:, :2] = centres
        base[:, 2:6] = [pose.yaw_rad, pose.pitch_rad, pose.roll_rad, cfg.target_height_m]
        base[:, 6:9] = pose.pos_ned_m
        if not np.all(np.isfinite(base)):
            return [], [NoObservation("non-finite pose or pixel", d) for d in detections]
        # Central differences: k inputs × 2 signs, plus the base point, in one batch.
        pert = np.repeat(base[None], 2 * k + 1, axis=0)
        idx = np.arange(k)
        pert[1 + idx, :, idx] += _STEPS[:, None]
        pert[1 + k + idx, :, idx] -= _STEPS[:, None]
        pts, down, ok = self._intersect(pert.reshape(-1, k))
        pts = pts.reshape(2 * k + 1, n, 3)
        down0 = down.reshape(2 * k + 1, n)[0]
        ok_all = ok.reshape(2 * k + 1, n).all(axis=0)
        J = np.transpose((pts[1 : 1 + k] - pts[1 + k :]) / (2 * _STEPS[:, None, None]), (1, 2, 0))
        # Σ_P = J Σ_in Jᵀ = J_px Σ_px J_pxᵀ + L Lᵀ: the pixel part is independent from
        # frame to frame; the rest (camera position, angles, height) is common-mode, L its
        # factor with one column per unit source (msgs.COMMON_SOURCES).
        L = self._common_factor(J, pose)
        S_px = np.array([d.cov_px2 for d in detections])
        J_px = J[:, :, :2]
        cov = np.einsum("nij,njk,nlk->nil", J_px, S_px, J_px) + L @ np.transpose(L, (0, 2, 1))
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        P = pts[0]
        rng = np.linalg.norm(P - pose.pos_ned_m, axis=1)
        inside = (
            (centres[:, 0] >= 0)
            & (centres[:, 0] < self.camera.width_px)
            & (centres[:, 1] >= 0)
            & (centres[:, 1] < self.camera.height_px)
        )
        min_down = np.sin(np.radians(cfg.min_depression_deg))
        # the box's longer side at the point's range, m (the tracker's size consistency)
        boxes = np.array([d.box_xywh_px for d in detections])
        extent_m = np.max(boxes[:, 2:4], axis=1) * rng / self.camera.fx_px
        finite = np.all(np.isfinite(cov), axis=(1, 2)) & np.all(np.isfinite(P), axis=1)
        obs: list[Observation] = []
        bad: list[NoObservation] = []
        grazing = "ray does not reach the ground (at or above the horizon, or too grazing)"
        for j, det in enumerate(detections):
            if not inside[j]:
                bad.append(NoObservation("pixel outside the image", det))
            elif down0[j] <= min_down:
                bad.append(NoObservation(grazing, det))
            elif not ok_all[j]:
                bad.append(NoObservation("ray does not meet the terrain", det))
            elif rng[j] > cfg.max_range_m:
                bad.append(
                    NoObservation(f"range {rng[j]:.0f} m beyond {cfg.max_range_m:.0f} m", det)
                )
            elif not finite[j]:
                bad.append(NoObservation("non-finite geometry", det))
            else:
                ext = float(extent_m[j]) if extent_m[j] > 0.0 else math.nan
                obs.append(Observation(det.stamp_s, P[j], cov[j], "camera", det, L[j], ext))
        return obs, bad

    def _common_factor(self, J: NDArray[np.float64], pose: CameraPose) -> NDArray[np.float64]:
        """L (n, 3, 7): the point's error per one-sigma error of each common source.

        Sources in the order of ``COMMON_SOURCES``: the camera position along the columns
        of the Cholesky factor of its covariance (the same directions every frame, so a
        column means the same error over time), yaw, pitch, roll, and the tracked point's
        height (target height σ and terrain σ combined).
        """
        cfg = self.cfg
        yaw_s, pitch_s, roll_s = self._angle_sigmas(pose)
        h_s = math.hypot(cfg.target_height_sigma_m, self.terrain.sigma_m)
        sig = np.array([yaw_s, pitch_s, roll_s, h_s])
        L = np.empty((len(J), 3, len(COMMON_SOURCES)))
        L[:, :, :3] = J[:, :, 6:9] @ _cholesky_psd(pose.pos_cov_ned_m2)
        L[:, :, 3:] = J[:, :, 2:6] * sig
        return L

    def _angle_sigmas(self, pose: CameraPose) -> tuple[float, float, float]:
        """(yaw, pitch, roll) σ, rad: the configured specs where set, else the pose's."""
        cfg = self.cfg
        yaw = pose.yaw_sigma_rad
        pitch, roll = pose.pitch_sigma_rad, pose.roll_sigma_rad
        if cfg.attitude_sigma_deg is not None:
            yaw = math.radians(cfg.attitude_sigma_deg)
        if cfg.gimbal_sigma_deg is not None:
            pitch = roll = math.radians(cfg.gimbal_sigma_deg)
        return yaw, pitch, roll


def _cholesky_psd(C: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lower factor F with F Fᵀ = C for a PSD 3×3 C (zero rows where C has no variance)."""
    d = np.sqrt(np.clip(np.diag(C), 0.0, None))
    scale = np.where(d > 0, d, 1.0)
    corr = C / np.outer(scale, scale) + np.diag(np.where(d > 0, 0.0, 1.0))
    try:
        return np.linalg.cholesky(corr + 1e-12 * np.eye(3)) * scale[:, None] * (d > 0)[:, None]
    except np.linalg.LinAlgError:
        return np.diag(d)
