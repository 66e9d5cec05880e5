"""Detectors by name, as ``chasecam detect --detector NAME`` and the benchmark know them.

Every configuration here is one row of the tables in ``docs/perception.md``. Detectors
that need the operator's box (features, trackers, a learnt colour) are seeded through
:func:`seed_detector`; the others ignore the box.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.perception.base import Detector
from chasecam.perception.colour import RED, ColourBlobDetector
from chasecam.perception.features import FeatureDetector
from chasecam.perception.fiducial import FiducialDetector
from chasecam.perception.roi import RoiSearch
from chasecam.perception.trackers import OpenCvTracker, ReseededTracker

# Offset model of a person's body centre below the shirt blob's centroid: 0.55 × the blob
# width, σ below (least squares on walk seeds 1 and 7, 20–45 s, 1502 frames, exact-edge
# rendering raster_edge_px 0.75: full resolution 0.54, half 0.58; residual 1.3 px rms).
BODY_OFFSET_WIDTH_FRAC = 0.55
# Shirt box → person box (left, top, right, bottom fractions of the shirt box).
SHIRT_TO_PERSON = (0.0, 0.28, 0.0, 0.78)
# Marker worn on the shirt: body centre in the marker frame (x right, y down, z in), m.
MARKER_BODY_OFFSET_M = (0.0, 0.27, 0.15)

DETECTORS: dict[str, str] = {
    "colour": "HSV red blobs, full resolution; centre = body-centre offset model",
    "colour-half": "HSV red blobs at half resolution",
    "colour-roi": "HSV red blobs, RoI search around the prediction first",
    "colour-learnt": "HSV range learnt from the operator's box, RoI search",
    "aruco": "ArUco 4x4_50 markers (subject's id only), marker pose → range",
    "aruco-roi": "ArUco 4x4_50 with RoI search",
    "apriltag": "AprilTag 36h11 markers",
    "orb": "ORB template from the operator's box, ratio test + RANSAC similarity",
    "orb-roi": "ORB template matching with RoI search",
    "sift": "SIFT template matching (reduced rate: ~5x ORB's cost)",
    "mosse": "MOSSE correlation tracker seeded once by the operator's box",
    "kcf": "KCF tracker seeded once by the operator's box",
    "csrt": "CSRT tracker seeded once (reduced rate: ~10 ms a frame)",
    "mosse+colour": "MOSSE re-seeded by colour-roi every 15 frames and when lost",
    "kcf+colour": "KCF re-seeded by colour-roi every 15 frames and when lost",
    "csrt+colour": "CSRT re-seeded by colour-roi every 15 frames and when lost",
}


def body_colour(scale: float = 1.0) -> ColourBlobDetector:
    """Red blobs whose centre claims the wearer's body centre (the offset model)."""
    if scale < 1.0:  # the coarse grid quantises the blob's size and so the offset
        return ColourBlobDetector(
            RED,
            scale=scale,
            body_offset_width_frac=BODY_OFFSET_WIDTH_FRAC,
            sigma_floor_px=0.3,
            sigma_extent_frac=0.094,
            sigma_v_extent_frac=0.164,
        )
    return ColourBlobDetector(
        RED,
        scale=scale,
        body_offset_width_frac=BODY_OFFSET_WIDTH_FRAC,
        sigma_floor_px=0.3,
        sigma_extent_frac=0.098,
        sigma_v_extent_frac=0.086,
    )


# Tracker σ = 0.3 px + this × the box's shorter side (calibrated on walk seed 7, 40 s:
# seeded once, the trackers drift by a few px over the run).
TRACKER_SIGMA_FRAC = {"mosse": 0.1, "kcf": 0.08, "csrt": 0.08}
RESEEDED_SIGMA_FRAC = 0.045


def tracker(kind: str, reseeded: bool = False) -> OpenCvTracker:
    """An OpenCV tracker with the window and σ model that suit a small subject."""
    frac = RESEEDED_SIGMA_FRAC if reseeded else TRACKER_SIGMA_FRAC[kind]
    if kind == "mosse":  # MOSSE needs context round a small subject to keep a sharp peak
        return OpenCvTracker(kind, 0.3, frac, pad=2.5, min_window_px=40.0)
    return OpenCvTracker(kind, 0.3, frac)


def features(kind: str) -> FeatureDetector:
    """Template matching tuned for a small, flat-shaded subject: keypoints in the colour-
    opponent image (a red shirt on grass has little luminance contrast), a 4-DOF
    similarity model (a few inliers suffice), loose ratio test, frequent template refresh.
    """
    return FeatureDetector(
        kind,
        ratio=0.9,
        min_inliers=4,
        refresh_inliers=6,
        channel="lab-ab",
        model="similarity",
        sigma_extent_frac=0.2,
    )


def make_detector(
    name: str,
    *,
    hfov_deg: float = 70.0,
    width_px: int = 640,
    height_px: int = 480,
    marker_ids: list[int] | None = None,
    marker_size_m: float | None = 0.36,
) -> Detector:
    """A new detector called ``name`` (see :data:`DETECTORS`).

    Parameters
    ----------
    name : str
        Registry name.
    hfov_deg, width_px, height_px : float, int
        Camera model for marker range.
    marker_ids : list of int, optional
        The subject's marker ids (default [7]).
    marker_size_m : float, optional
        Marker side, m (None: no range).

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones.
    """
    cam = PinholeCamera.from_hfov(width_px, height_px, hfov_deg)
    ids = tuple(marker_ids) if marker_ids else (7,)
    if name == "colour":
        return body_colour()
    if name == "colour-half":
        return body_colour(scale=0.5)
    if name == "colour-roi":
        return RoiSearch(body_colour(), full_every=0)
    if name == "colour-learnt":
        c = body_colour()
        c.learn_from_box = True
        # The offset measured once at seeding changes as the subject turns: 0.1 h of σ.
        c.body_offset_sigma_frac = 0.1
        return RoiSearch(c)
    if name in ("aruco", "aruco-roi", "apriltag"):
        dic = "apriltag_36h11" if name == "apriltag" else "4x4_50"
        fid = FiducialDetector(
            dic,
            ids=ids,
            marker_size_m=marker_size_m,
            camera=cam,
            body_offset_m=MARKER_BODY_OFFSET_M,
            sigma_extent_frac=0.25,
        )
        return RoiSearch(fid, min_half_px=40, box_factor=3.0) if name == "aruco-roi" else fid
    if name in ("orb", "sift"):
        return features(name)
    if name == "orb-roi":
        return RoiSearch(features("orb"), min_half_px=40, box_factor=1.5)
    if name in ("mosse", "kcf", "csrt"):
        return tracker(name)
    if name.endswith("+colour") and name.split("+")[0] in ("mosse", "kcf", "csrt"):
        return ReseededTracker(
            tracker(name.split("+")[0], True),
            RoiSearch(body_colour()),
            reseed_every=15,
            box_grow=SHIRT_TO_PERSON,
        )
    raise ValueError(f"unknown detector {name!r}; known: {', '.join(sorted(DETECTORS))}")


def seed_detector(
    det: Detector, image: NDArray[np.uint8], box_xywh_px: NDArray[np.float64]
) -> bool:
    """Give ``det`` the operator's box around the subject in ``image``; True if it took it.

    Features capture their template, trackers start, a learnt colour learns its range,
    RoI searches start their window there. Detectors that need no box return True.
    """
    box = np.asarray(box_xywh_px, float)
    if isinstance(det, RoiSearch):
        ok = seed_detector(det.detector, image, box)
        det.predict(box[:2] + box[2:] / 2, max(box[2:]))
        return ok
    if isinstance(det, FeatureDetector):
        return det.set_template(image, box) >= det.min_inliers
    if isinstance(det, OpenCvTracker | ColourBlobDetector):
        return det.seed(image, box)
    if isinstance(det, ReseededTracker):
        seed_detector(det.seeder, image, box)
        return det.tracker.seed(image, box)
    return True
