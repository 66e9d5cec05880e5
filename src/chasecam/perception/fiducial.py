"""Fiducial markers: ArUco and AprilTag dictionaries through ``cv2.aruco``.

A marker's id is its identity: a detection's descriptor is ``[marker_id, range_m,
range_sigma_m]`` (range −1 when the marker size or the camera is unknown), so a
look-alike wearing another id (or none) is never taken for the subject.

Range. When the marker's side ``marker_size_m`` and the camera intrinsics are given, the
marker's pose is solved from its four corners (``cv2.solvePnP`` with the
``SOLVEPNP_IPPE_SQUARE`` solver) and the distance camera→marker centre is the range; its
σ follows from the corner noise: range ∝ 1/side-in-pixels, so σ_r ≈ r · σ_side / side.

Reference point. ``centre_px`` is the marker's centre; with ``body_offset_m`` (the body
centre in the marker's frame: x right, y down, z into the marker, m) and the marker size,
it is moved by the in-plane part of that offset along the marker's own image axes (from
its corners, so no pose is needed: a small marker's pose flips easily), and the
detection claims the wearer's body centre.

Covariance: the centre of four corners each located to ``corner_sigma_px`` has σ =
corner_sigma/2 on each axis, plus ``sigma_extent_frac`` × side for the offset body
centre (the lever arm's error: the depth part of the offset is ignored).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.msgs import Detection, DetectionSet, Frame

DICTIONARIES = {
    name.removeprefix("DICT_").lower(): getattr(cv2.aruco, name)
    for name in dir(cv2.aruco)
    if name.startswith("DICT_") and name == name.upper()
}


def dictionary(name: str) -> cv2.aruco.Dictionary:
    """The predefined dictionary called ``name`` (e.g. ``4x4_50``, ``apriltag_36h11``).

    Raises
    ------
    ValueError
        Naming the known dictionaries, if ``name`` is not one of them.
    """
    key = name.lower().removeprefix("dict_")
    if key not in DICTIONARIES:
        raise ValueError(
            f"unknown marker dictionary {name!r}; known: {', '.join(sorted(DICTIONARIES))}"
        )
    return cv2.aruco.getPredefinedDictionary(DICTIONARIES[key])


def marker_image(
    dict_name: str, marker_id: int, side_px: int, border_cells: int = 1
) -> NDArray[np.uint8]:
    """A printable marker (grey, uint8) with a white quiet zone of ``border_cells`` cells."""
    d = dictionary(dict_name)
    img = cv2.aruco.generateImageMarker(d, marker_id, side_px)
    cell = side_px // (d.markerSize + 2)
    pad = border_cells * max(1, cell)
    return cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)


class FiducialDetector:
    """Finds ArUco / AprilTag markers.

    Parameters
    ----------
    dict_name : str
        Dictionary, e.g. ``"4x4_50"`` or ``"apriltag_36h11"``.
    ids : sequence of int, optional
        Only these marker ids are reported (None: all).
    marker_size_m : float, optional
        Side of the black square, m; enables range.
    camera : PinholeCamera, optional
        Intrinsics for the pose; needed for range.
    body_offset_m : (3,) array_like, optional
        Body centre in the marker frame, m (needs size and camera).
    corner_sigma_px : float
        σ of one detected corner, px.
    sigma_extent_frac : float
        σ added per px of marker side when a body offset is projected.
    """

    def __init__(
        self,
        dict_name: str = "4x4_50",
        ids: tuple[int, ...] | None = None,
        marker_size_m: float | None = None,
        camera: PinholeCamera | None = None,
        body_offset_m: tuple[float, float, float] | None = None,
        corner_sigma_px: float = 0.6,
        sigma_extent_frac: float = 0.1,
    ) -> None:
        self.name = f"fiducial:{dict_name}"
        self.dict_name = dict_name
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        params.minMarkerPerimeterRate = 0.01  # small markers: a drone's view is wide
        self._detector = cv2.aruco.ArucoDetector(dictionary(dict_name), params)
        self.ids = None if ids is None else {int(i) for i in ids}
        if marker_size_m is not None and not (math.isfinite(marker_size_m) and marker_size_m > 0):
            raise ValueError(f"marker_size_m must be a positive length in m, got {marker_size_m}")
        self.marker_size_m = marker_size_m
        self.camera = camera
        self.body_offset_m = None if body_offset_m is None else np.asarray(body_offset_m, float)
        self.corner_sigma_px = corner_sigma_px
        self.sigma_extent_frac = sigma_extent_frac

    def detect(self, frame: Frame) -> DetectionSet:
        """Every marker (of the allowed ids) in ``frame``."""
        img = frame.image
        H, W = img.shape[:2]
        grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        corners, ids, _ = self._detector.detectMarkers(grey)
        dets = []
        if ids is not None:
            for c, mid in zip(corners, ids.ravel(), strict=True):
                if self.ids is not None and int(mid) not in self.ids:
                    continue
                dets.append(self._detection(frame, c.reshape(4, 2).astype(float), int(mid)))
        dets.sort(key=lambda d: -d.score)
        return DetectionSet(frame.stamp_s, frame.seq, tuple(dets), W, H)

    def _detection(self, frame: Frame, c: NDArray[np.float64], mid: int) -> Detection:
        side = float(np.mean(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)))
        centre = c.mean(axis=0)
        s = self.corner_sigma_px / 2.0
        var = s * s
        rng, rng_sigma = -1.0, -1.0
        cam, size = self.camera, self.marker_size_m
        if cam is not None and size is not None and side > 2:
            h = size / 2
            obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], float)
            # The aruco corner order is TL, TR, BR, BL with y up in IPPE_SQUARE's model.
            ok, rvec, tvec = cv2.solvePnP(obj, c, cam.K, cam.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
            if ok:
                rng = float(np.linalg.norm(tvec))
                rng_sigma = rng * (self.corner_sigma_px * math.sqrt(0.5)) / side
        if self.body_offset_m is not None and size is not None:
            # Pose-free offset in the marker's own image axes (a small marker's pose can
            # flip, its corners cannot): right = TL→TR, down = TL→BL, in px per marker side.
            right = ((c[1] - c[0]) + (c[2] - c[3])) / 2
            down = ((c[3] - c[0]) + (c[2] - c[1])) / 2
            off = self.body_offset_m / size
            centre = centre + off[0] * right + off[1] * down
            var += (self.sigma_extent_frac * side) ** 2
        x0, y0 = c.min(axis=0)
        x1, y1 = c.max(axis=0)
        return Detection(
            stamp_s=frame.stamp_s,
            frame_seq=frame.seq,
            centre_px=centre,
            cov_px2=np.diag([var, var]),
            box_xywh_px=np.array([x0, y0, x1 - x0, y1 - y0]),
            score=float(min(1.0, side / 20.0)),
            detector=self.name,
            descriptor=np.array([float(mid), rng, rng_sigma]),
        )
