"""Pinhole camera with OpenCV's distortion model, shared by renderer and localiser."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and distortion of one camera (OpenCV conventions).

    Attributes
    ----------
    width_px, height_px : int
        Image size, px.
    fx_px, fy_px, cx_px, cy_px : float
        Focal lengths and principal point, px.
    dist : ndarray, shape (5,)
        OpenCV distortion (k1, k2, p1, p2, k3); zeros for an ideal lens.
    """

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    dist: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        d = np.asarray(self.dist, dtype=float).reshape(-1)
        if d.shape != (5,) or not np.all(np.isfinite(d)):
            raise ValueError(f"PinholeCamera.dist: expected 5 finite values, got {d}")
        object.__setattr__(self, "dist", d)
        for name in ("fx_px", "fy_px", "cx_px", "cy_px"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"PinholeCamera.{name}: non-finite {v}")
        if self.fx_px <= 0 or self.fy_px <= 0 or self.width_px <= 0 or self.height_px <= 0:
            raise ValueError("PinholeCamera: focal lengths and image size must be positive")

    @classmethod
    def from_hfov(cls, width_px: int, height_px: int, hfov_deg: float) -> PinholeCamera:
        """An ideal camera with square pixels and the given horizontal field of view."""
        if not 1.0 <= hfov_deg <= 170.0:
            raise ValueError(f"hfov_deg must be in [1, 170], got {hfov_deg}")
        f = (width_px / 2) / math.tan(math.radians(hfov_deg) / 2)
        return cls(width_px, height_px, f, f, width_px / 2, height_px / 2)

    @property
    def K(self) -> NDArray[np.float64]:
        """3×3 intrinsic matrix."""
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @property
    def has_distortion(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.dist != 0.0))

    def project(self, pts_C: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Project camera-frame points to pixels.

        Parameters
        ----------
        pts_C : ndarray, shape (N, 3)
            Points in the camera optical frame, m.

        Returns
        -------
        px : ndarray, shape (N, 2)
            Pixel coordinates (meaningless where ``in_front`` is false).
        in_front : ndarray, shape (N,), bool
            True where the point is in front of the camera (z > 1 cm).
        """
        p = np.asarray(pts_C, dtype=float).reshape(-1, 3)
        z = p[:, 2]
        in_front = z > 0.01
        zs = np.where(in_front, z, 1.0)
        x, y = p[:, 0] / zs, p[:, 1] / zs
        if self.has_distortion:
            k1, k2, p1, p2, k3 = self.dist
            r2 = x * x + y * y
            radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
            xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x, y = xd, yd
        px = np.stack([self.fx_px * x + self.cx_px, self.fy_px * y + self.cy_px], axis=1)
        return px, in_front

    def pixel_to_ray(self, px: NDArray[np.float64]) -> NDArray[np.float64]:
        """Unit rays in the camera frame through pixel(s) ``px`` (N, 2), undistorting first."""
        p = np.asarray(px, dtype=float).reshape(-1, 2)
        if self.has_distortion:
            und = cv2.undistortPoints(p.reshape(-1, 1, 2), self.K, self.dist).reshape(-1, 2)
        else:
            und = np.stack(
                [(p[:, 0] - self.cx_px) / self.fx_px, (p[:, 1] - self.cy_px) / self.fy_px], axis=1
            )
        rays = np.concatenate([und, np.ones((len(und), 1))], axis=1)
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def in_image(self, px: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True where pixel coordinates lie inside the image."""
        p = np.asarray(px, dtype=float).reshape(-1, 2)
        return (
            (p[:, 0] >= 0) & (p[:, 0] < self.width_px) & (p[:, 1] >= 0) & (p[:, 1] < self.height_px)
        )
