"""Camera effects applied to the real (distorted) image: exposure, motion blur, noise.

Sensor noise comes from a bank of pre-drawn signed noise images (each a pair of uint8
images, added and subtracted with saturation), one picked per frame by the camera RNG:
two saturating adds per frame, and one seed gives byte-identical frames.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.sim.config import CameraConfig

NOISE_BANK = 6  # pre-drawn noise images


class Effects:
    """Exposure changes, motion blur and sensor noise of one camera.

    Parameters
    ----------
    camera : PinholeCamera
        The real camera (image size, focal lengths for the blur length).
    cfg : CameraConfig
        ``noise_sigma``, ``exposure_*``, ``motion_blur``, ``fps``.
    rng : numpy.random.Generator
        The camera image's random stream (noise bank now, exposure and noise picks later).
    """

    def __init__(self, camera: PinholeCamera, cfg: CameraConfig, rng: np.random.Generator) -> None:
        self.camera, self.cfg, self.rng = camera, cfg, rng
        shape = (camera.height_px, camera.width_px, 3)
        sigma = cfg.noise_sigma
        self._noise = []
        for _ in range(NOISE_BANK if sigma > 0 else 0):
            n = np.clip(np.round(rng.normal(0.0, sigma, shape)), -127, 127)
            self._noise.append(
                (np.maximum(n, 0).astype(np.uint8), np.maximum(-n, 0).astype(np.uint8))
            )
        self._gain = 1.0
        self._gain_target = 1.0
        self._next_exposure_s = 0.0
        self._prev_R_NC: NDArray[np.float64] | None = None

    def apply(
        self, img: NDArray[np.uint8], R_NC: NDArray[np.float64], t_s: float
    ) -> NDArray[np.uint8]:
        """The image with this frame's exposure gain, blur and noise (``R_NC``: camera→NED).

        ``img`` is modified in place (the caller hands over this frame's own image)."""
        c = self.cfg
        if c.exposure_change > 0:
            if t_s >= self._next_exposure_s:
                self._next_exposure_s = t_s + float(self.rng.exponential(c.exposure_interval_s))
                self._gain_target = 1.0 + c.exposure_change * float(self.rng.uniform(-1, 1))
            self._gain += (self._gain_target - self._gain) * min(1.0, 1.0 / (0.5 * c.fps))
            img = cv2.convertScaleAbs(img, alpha=self._gain)
        if c.motion_blur and self._prev_R_NC is not None:
            img = self._blur(img, R_NC)
        self._prev_R_NC = R_NC.copy()
        if self._noise:
            pos, neg = self._noise[int(self.rng.integers(len(self._noise)))]
            cv2.add(img, pos, dst=img)  # the image is this frame's own: noise in place
            cv2.subtract(img, neg, dst=img)
        return img

    def _blur(self, img: NDArray[np.uint8], R_NC: NDArray[np.float64]) -> NDArray[np.uint8]:
        """Blur along the image motion since the last frame during the exposure."""
        c, cam = self.cfg, self.camera
        assert self._prev_R_NC is not None
        ray = R_NC.T @ self._prev_R_NC @ np.array([0.0, 0.0, 1.0])
        if ray[2] <= 0.1:
            return img
        du = cam.fx_px * ray[0] / ray[2]
        dv = cam.fy_px * ray[1] / ray[2]
        length = math.hypot(du, dv) * c.exposure_s * c.fps
        if length <= 0.7:
            return img
        n = min(31, int(math.ceil(length)) | 1)
        kern = np.zeros((n, n), np.float32)
        m = n // 2
        ang = math.atan2(dv, du)
        cv2.line(
            kern,
            (int(round(m - m * math.cos(ang))), int(round(m - m * math.sin(ang)))),
            (int(round(m + m * math.cos(ang))), int(round(m + m * math.sin(ang)))),
            1.0,
            1,
        )
        return cv2.filter2D(img, -1, kern / kern.sum())
