"""Camera calibration files: OpenCV FileStorage YAML and ROS camera_info YAML.

Both are read; the ROS form is written (it is plain YAML every tool reads). A file that is
neither, or that lacks a field, gives a ``ValueError`` naming the file and the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from chasecam.geometry.camera import PinholeCamera


def _dist5(d: Any, where: str) -> np.ndarray:
    arr = np.asarray(d, dtype=float).reshape(-1)
    if arr.size not in (4, 5, 8, 12, 14):
        raise ValueError(f"{where}: distortion must have 4, 5, 8, 12 or 14 values, got {arr.size}")
    if arr.size > 5 and np.any(arr[5:] != 0):
        raise ValueError(f"{where}: only the plumb_bob (k1 k2 p1 p2 k3) model is supported")
    out = np.zeros(5)
    out[: min(5, arr.size)] = arr[:5]
    return out


def _from_K(K: np.ndarray, dist: np.ndarray, w: int, h: int, where: str) -> PinholeCamera:
    K = np.asarray(K, dtype=float).reshape(3, 3)
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ValueError(f"{where}: camera matrix is not a valid intrinsic matrix: {K.tolist()}")
    return PinholeCamera(int(w), int(h), K[0, 0], K[1, 1], K[0, 2], K[1, 2], dist)


def load_ros_yaml(path: str | Path) -> PinholeCamera:
    """Read a ROS camera_info YAML.

    Needs image_width, image_height, camera_matrix and distortion_coefficients.
    """
    where = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{where}: cannot read calibration: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{where}: not a calibration mapping")
    try:
        K = np.array(data["camera_matrix"]["data"], dtype=float)
        dist = _dist5(data["distortion_coefficients"]["data"], where)
        w, h = data["image_width"], data["image_height"]
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{where}: missing calibration field {exc}") from exc
    except ValueError as exc:
        raise ValueError(f"{where}: calibration field is not numeric: {exc}") from exc
    model = data.get("distortion_model", "plumb_bob")
    if model not in ("plumb_bob", "rational_polynomial"):
        raise ValueError(f"{where}: distortion_model {model!r} is not supported (plumb_bob)")
    return _from_K(K, dist, w, h, where)


def load_opencv_yaml(path: str | Path) -> PinholeCamera:
    """Read an OpenCV FileStorage calibration.

    Needs camera_matrix, distortion_coefficients, image_width and image_height.
    """
    where = str(path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise ValueError(f"{where}: OpenCV cannot open it as FileStorage")
        K = fs.getNode("camera_matrix").mat()
        d = fs.getNode("distortion_coefficients").mat()
        if K is None or d is None:
            raise ValueError(f"{where}: needs camera_matrix and distortion_coefficients")
        w = fs.getNode("image_width").real()
        h = fs.getNode("image_height").real()
        if not (w > 0 and h > 0):
            raise ValueError(f"{where}: needs image_width and image_height")
    finally:
        fs.release()
    return _from_K(K, _dist5(d, where), int(w), int(h), where)


def load_camera(path: str | Path) -> PinholeCamera:
    """Read either format, telling them apart by OpenCV's ``%YAML`` directive and tags."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: calibration file does not exist")
    head = p.read_text(errors="replace")[:64]
    # OpenCV FileStorage writes a %YAML directive (%YAML:1.0 in 4.x, %YAML 1.2 in 5.x) and
    # !!opencv-matrix tags; ROS files are plain YAML.
    is_cv = head.lstrip().startswith("%YAML") or "opencv-matrix" in p.read_text(errors="replace")
    return load_opencv_yaml(p) if is_cv else load_ros_yaml(p)


def save_ros_yaml(cam: PinholeCamera, path: str | Path, name: str = "chasecam") -> None:
    """Write ``cam`` as a ROS camera_info YAML."""
    K = cam.K
    P = np.hstack([K, np.zeros((3, 1))])
    data = {
        "image_width": cam.width_px,
        "image_height": cam.height_px,
        "camera_name": name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in K.ravel()]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": [float(x) for x in cam.dist]},
        "rectification_matrix": {
            "rows": 3,
            "cols": 3,
            "data": [float(x) for x in np.eye(3).ravel()],
        },
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(x) for x in P.ravel()]},
    }
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))
