"""Chessboard camera calibration with ``cv2.calibrateCamera``."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from chasecam.geometry.camera import PinholeCamera

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True)
class CalibrationResult:
    """The calibrated camera and how well it explains the images.

    ``rms_px`` is OpenCV's overall RMS reprojection error; ``per_image_px`` the RMS of each
    used image; ``used``/``rejected`` list image names (rejected: no board found).
    """

    camera: PinholeCamera
    rms_px: float
    per_image_px: tuple[float, ...]
    used: tuple[str, ...]
    rejected: tuple[str, ...]


def board_points(cols: int, rows: int, square_m: float) -> np.ndarray:
    """Inner-corner coordinates of a cols×rows chessboard on z = 0, m, shape (cols·rows, 3)."""
    g = np.zeros((rows * cols, 3), np.float32)
    g[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_m
    return g


def calibrate(
    images: Iterable[tuple[str, np.ndarray]],
    cols: int,
    rows: int,
    square_m: float,
    progress: Callable[[str], None] | None = None,
) -> CalibrationResult:
    """Calibrate from (name, BGR or grey image) pairs showing a cols×rows inner-corner board.

    Raises
    ------
    ValueError
        Fewer than 3 images with a detectable board, or images of different sizes.
    """
    obj = board_points(cols, rows, square_m)
    objpoints, imgpoints, used, rejected = [], [], [], []
    size: tuple[int, int] | None = None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    for name, img in images:
        grey = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        if size is None:
            size = (grey.shape[1], grey.shape[0])
        elif size != (grey.shape[1], grey.shape[0]):
            raise ValueError(
                f"{name}: image size {grey.shape[1]}x{grey.shape[0]} differs from "
                f"{size[0]}x{size[1]}"
            )
        found, corners = cv2.findChessboardCorners(grey, (cols, rows))
        if progress:
            progress(name)
        if not found:
            rejected.append(name)
            continue
        corners = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), crit)
        objpoints.append(obj)
        imgpoints.append(corners)
        used.append(name)
    if len(used) < 3 or size is None:
        raise ValueError(
            f"only {len(used)} images show a {cols}x{rows} chessboard; need at "
            f"least 3 (check --board: it counts inner corners)"
        )
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(objpoints, imgpoints, size, None, None)
    per = []
    for o, ip, r, t in zip(objpoints, imgpoints, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        per.append(float(np.sqrt(np.mean(np.sum((proj - ip) ** 2, axis=2)))))
    cam = PinholeCamera(
        size[0],
        size[1],
        K[0, 0],
        K[1, 1],
        K[0, 2],
        K[1, 2],
        np.asarray(dist, float).reshape(-1)[:5],
    )
    return CalibrationResult(cam, float(rms), tuple(per), tuple(used), tuple(rejected))


def read_images(folder: str | Path) -> list[tuple[str, np.ndarray]]:
    """All images in ``folder`` (sorted by name); a ValueError if there are none."""
    d = Path(folder)
    if not d.is_dir():
        raise ValueError(f"{d}: not a folder of images")
    out = []
    for p in sorted(d.iterdir()):
        if p.suffix.lower() in IMAGE_SUFFIXES:
            img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise ValueError(f"{p}: not a readable image")
            out.append((p.name, img))
    if not out:
        raise ValueError(f"{d}: no images ({', '.join(IMAGE_SUFFIXES)})")
    return out
