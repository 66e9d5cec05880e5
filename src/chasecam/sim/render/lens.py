"""The camera model as built, and rendering its lens distortion by remapping.

The scene is drawn by an ideal (undistorted) *virtual* pinhole camera whose field covers
every ray the real lens sees; one ``cv2.remap`` with maps precomputed here then gives the
distorted image: output pixel p takes the virtual pixel ``K_v · undistort(p)``, so a 3-D
point lands exactly where ``cv2.projectPoints`` with the same K and distortion puts it.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.schema import ConfigError
from chasecam.sim.config import CameraConfig

MAX_VIRTUAL_SCALE = 1.6  # the virtual image is at most this much larger than the output


def _ros_matrix(d: object, key: str) -> NDArray[np.float64] | None:
    if not isinstance(d, dict) or key not in d:
        return None
    v = d[key]
    data = v.get("data") if isinstance(v, dict) else v
    return None if data is None else np.asarray(data, dtype=float).reshape(-1)


def load_calibration(path: str | Path) -> tuple[int, int, NDArray[np.float64], NDArray[np.float64]]:
    """(width, height, K 3×3, dist (5,)) from an OpenCV (FileStorage) or ROS calibration file.

    Raises
    ------
    ConfigError
        If the file is missing or lacks camera_matrix / distortion_coefficients.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"camera.calibration_file: {p} does not exist")
    text = p.read_text(errors="replace")
    K = dist = None
    w = h = 0
    if not text.lstrip().startswith("%YAML") and p.suffix in (".yaml", ".yml"):
        try:
            d = yaml.safe_load(text)
        except yaml.YAMLError:
            d = None
        K, dist = _ros_matrix(d, "camera_matrix"), _ros_matrix(d, "distortion_coefficients")
        if isinstance(d, dict):
            w, h = int(d.get("image_width", 0)), int(d.get("image_height", 0))
    if K is None:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
        if not fs.isOpened():
            raise ConfigError(
                f"camera.calibration_file: {p} is not an OpenCV or ROS calibration file"
            )
        kn, dn = fs.getNode("camera_matrix"), fs.getNode("distortion_coefficients")
        K = None if kn.empty() else kn.mat().reshape(-1)
        dist = None if dn.empty() else dn.mat().reshape(-1)
        wn, hn = fs.getNode("image_width"), fs.getNode("image_height")
        w = int(wn.real()) if not wn.empty() else 0
        h = int(hn.real()) if not hn.empty() else 0
        fs.release()
    if K is None or K.size != 9 or dist is None:
        raise ConfigError(
            f"camera.calibration_file: {p} needs camera_matrix (3×3) and distortion_coefficients"
        )
    d5 = np.zeros(5)
    d5[: min(5, dist.size)] = dist[:5]
    return w, h, K.reshape(3, 3), d5


def camera_from_config(cfg: CameraConfig) -> PinholeCamera:
    """The camera as built: from the calibration file if given, else from hfov and k1…k3.

    A calibration made at another resolution is scaled to ``width_px × height_px``.
    """
    W, H = cfg.width_px, cfg.height_px
    if cfg.calibration_file:
        cw, ch, K, dist = load_calibration(cfg.calibration_file)
        sx = W / cw if cw else 1.0
        sy = H / ch if ch else 1.0
        return PinholeCamera(W, H, K[0, 0] * sx, K[1, 1] * sy, K[0, 2] * sx, K[1, 2] * sy, dist)
    ideal = PinholeCamera.from_hfov(W, H, cfg.hfov_deg)
    dist = np.array([cfg.k1, cfg.k2, cfg.p1, cfg.p2, cfg.k3])
    return PinholeCamera(W, H, ideal.fx_px, ideal.fy_px, ideal.cx_px, ideal.cy_px, dist)


class Lens:
    """The virtual pinhole camera and the maps that distort its image into the real one.

    Parameters
    ----------
    camera : PinholeCamera
        The real camera (intrinsics and distortion).
    """

    def __init__(self, camera: PinholeCamera) -> None:
        self.camera = camera
        W, H = camera.width_px, camera.height_px
        self.identity = not camera.has_distortion
        if self.identity:
            self.virtual = PinholeCamera(
                W, H, camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px
            )
            self.valid_v: NDArray[np.uint8] | None = None
            return
        self._inverse: tuple[NDArray[np.float32], NDArray[np.float32]] | None = None
        uu, vv = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        und = cv2.undistortPoints(pts, camera.K, camera.dist, None, None, None, crit).reshape(-1, 2)
        lo, hi = und.min(axis=0), und.max(axis=0)
        fx, fy = camera.fx_px, camera.fy_px
        span_x, span_y = fx * (hi[0] - lo[0]), fy * (hi[1] - lo[1])
        scale = min(1.0, MAX_VIRTUAL_SCALE * W / span_x, MAX_VIRTUAL_SCALE * H / span_y)
        fvx, fvy = fx * scale, fy * scale
        margin = 2
        Wv = int(math.ceil(fvx * (hi[0] - lo[0]))) + 2 * margin
        Hv = int(math.ceil(fvy * (hi[1] - lo[1]))) + 2 * margin
        cxv, cyv = margin - fvx * lo[0], margin - fvy * lo[1]
        self.virtual = PinholeCamera(Wv, Hv, fvx, fvy, cxv, cyv)
        mx = (fvx * und[:, 0] + cxv).reshape(H, W).astype(np.float32)
        my = (fvy * und[:, 1] + cyv).reshape(H, W).astype(np.float32)
        self._maps = cv2.convertMaps(mx, my, cv2.CV_16SC2)
        self._maps_exact = (mx, my)
        # Virtual pixels that some output pixel samples (for visible fractions).
        valid = np.zeros((Hv, Wv), np.uint8)
        xi = np.clip(np.round(mx).astype(np.int32), 0, Wv - 1)
        yi = np.clip(np.round(my).astype(np.int32), 0, Hv - 1)
        valid[yi, xi] = 255
        self.valid_v = cv2.morphologyEx(valid, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))

    def distort(self, img_v: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """The real camera's image from the virtual one (bilinear)."""
        if self.identity:
            return img_v
        return cv2.remap(
            img_v, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )

    def distort_labels(self, lab_v: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """A label image carried through the lens (nearest neighbour)."""
        if self.identity:
            return lab_v
        return cv2.remap(
            lab_v,
            self._maps[0],
            self._maps[1],
            cv2.INTER_NEAREST,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )

    # --- objects drawn in a block of the virtual image ------------------------------------

    def real_of_virtual(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Maps (Hv, Wv) float32: the real image's px (x, y) that each virtual px shows
        (built on first use)."""
        if self._inverse is None:
            vc, cam = self.virtual, self.camera
            uu, vv = np.meshgrid(np.arange(vc.width_px, dtype=float), np.arange(vc.height_px))
            rays = np.stack(
                [(uu.ravel() - vc.cx_px) / vc.fx_px, (vv.ravel() - vc.cy_px) / vc.fy_px], axis=1
            )
            px, _ = cam.project(np.concatenate([rays, np.ones((len(rays), 1))], axis=1))
            shape = (vc.height_px, vc.width_px)
            self._inverse = (
                px[:, 0].reshape(shape).astype(np.float32),
                px[:, 1].reshape(shape).astype(np.float32),
            )
        return self._inverse

    def block_region(self, bw: int, bh: int, ox: int, oy: int) -> tuple[int, int, int, int]:
        """The real image's px (x0, y0, x1, y1) that a ``bw``×``bh`` block of the virtual
        image at (``ox``, ``oy``) covers: where :meth:`real_of_virtual` sends its outline
        (the pixel centres one px outside it), 2 px margin. (The lens is one smooth map, so
        the block's image is bounded by its outline's.)"""
        imx, imy = self.real_of_virtual()
        Hv, Wv = imx.shape
        W, H = self.camera.width_px, self.camera.height_px
        xa, xb = max(ox - 1, 0), min(ox + bw, Wv - 1) + 1
        ya, yb = max(oy - 1, 0), min(oy + bh, Hv - 1) + 1
        lo_x = min(imx[ya, xa:xb].min(), imx[yb - 1, xa:xb].min(), imx[ya:yb, xa].min())
        hi_x = max(imx[ya, xa:xb].max(), imx[yb - 1, xa:xb].max(), imx[ya:yb, xb - 1].max())
        lo_y = min(imy[ya, xa:xb].min(), imy[ya:yb, xa].min(), imy[ya:yb, xb - 1].min())
        hi_y = max(imy[yb - 1, xa:xb].max(), imy[ya:yb, xa].max(), imy[ya:yb, xb - 1].max())
        x0 = min(max(math.floor(lo_x) - 2, 0), W)
        y0 = min(max(math.floor(lo_y) - 2, 0), H)
        x1 = min(max(math.ceil(hi_x) + 3, 0), W)
        y1 = min(max(math.ceil(hi_y) + 3, 0), H)
        return x0, y0, x1, y1

    def paste_block(
        self,
        out: NDArray[np.uint8],
        blk: NDArray[np.uint8],
        ox: int,
        oy: int,
        mask_v: NDArray[np.uint8] | None = None,
    ) -> None:
        """Remap a block of the virtual image (origin ``ox``, ``oy`` virtual px) through the
        lens into ``out`` in place; with ``mask_v`` (the block's shape, uint8) only where
        the mask is set."""
        bh, bw = blk.shape[:2]
        x0, y0, x1, y1 = self.block_region(bw, bh, ox, oy)
        if x1 <= x0 or y1 <= y0:
            return
        mx, my = self._maps_exact
        sx = mx[y0:y1, x0:x1] - np.float32(ox)
        sy = my[y0:y1, x0:x1] - np.float32(oy)
        sub = out[y0:y1, x0:x1].copy()
        if mask_v is None:
            cv2.remap(blk, sx, sy, cv2.INTER_LINEAR, dst=sub, borderMode=cv2.BORDER_TRANSPARENT)
            out[y0:y1, x0:x1] = sub
            return
        cv2.remap(blk, sx, sy, cv2.INTER_LINEAR, dst=sub, borderMode=cv2.BORDER_TRANSPARENT)
        m = cv2.remap(mask_v, sx, sy, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        cv2.copyTo(sub, m, out[y0:y1, x0:x1])  # in place: a view of ``out``

    def virtual_block(
        self, real: NDArray[np.uint8], roi: tuple[int, int, int, int]
    ) -> tuple[NDArray[np.uint8], int, int]:
        """The block of the virtual image covering ``roi`` (x0, y0, x1, y1 virtual px,
        clipped to the image) as the real image ``real`` shows it (bilinear), and its
        origin (virtual px)."""
        vc = self.virtual
        x0, y0 = max(roi[0], 0), max(roi[1], 0)
        x1, y1 = min(max(roi[2], x0 + 1), vc.width_px), min(max(roi[3], y0 + 1), vc.height_px)
        imx, imy = self.real_of_virtual()
        blk = cv2.remap(
            real,
            imx[y0:y1, x0:x1],
            imy[y0:y1, x0:x1],
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        return blk, x0, y0

    def small_maps(
        self, S: NDArray[np.float64], scale: int
    ) -> tuple[NDArray[np.int16], NDArray[np.uint16]]:
        """Fixed-point maps from the 1/``scale`` real image to the 1/``scale`` virtual
        image, whose px = ``S`` (3, 3) · full virtual px."""
        cam, vc = self.camera, self.virtual
        W, H = cam.width_px, cam.height_px
        sw, sh = W // scale, H // scale
        ax, ay = W / sw, H / sh
        xs, ys = np.meshgrid(ax * np.arange(sw) + (ax - 1) / 2, ay * np.arange(sh) + (ay - 1) / 2)
        pts = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        und = cv2.undistortPoints(pts, cam.K, cam.dist, None, None, None, crit).reshape(-1, 2)
        u = S[0, 0] * (vc.fx_px * und[:, 0] + vc.cx_px) + S[0, 2]
        v = S[1, 1] * (vc.fy_px * und[:, 1] + vc.cy_px) + S[1, 2]
        return cv2.convertMaps(
            u.reshape(sh, sw).astype(np.float32), v.reshape(sh, sw).astype(np.float32), cv2.CV_16SC2
        )
