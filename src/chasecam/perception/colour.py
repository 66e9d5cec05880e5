"""HSV colour-blob detector, the thesis's method (§4.3.2.3), with hue wrap-around.

Pixels inside the HSV range are grouped into connected components; each component
larger than ``min_area_px`` is a detection. The pixel covariance of the centre is that of
a centroid of a partly segmented blob: a floor for quantisation and noise plus a share
of the blob's extent (a partial segmentation shifts the centroid by a fraction of it).
The descriptor is the blob's normalised hue histogram (8 bins), for re-identification.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from chasecam.msgs import Detection, DetectionSet, Frame


@dataclass(frozen=True)
class HsvRange:
    """An OpenCV HSV range (H in 0–179). ``h_lo > h_hi`` wraps through red (e.g. 170→10)."""

    h_lo: int
    h_hi: int
    s_lo: int = 100
    s_hi: int = 255
    v_lo: int = 60
    v_hi: int = 255


RED = HsvRange(170, 10, 120, 255, 70, 255)


class ColourBlobDetector:
    """Detects blobs of one colour.

    Parameters
    ----------
    hsv : HsvRange
        Colour to find.
    min_area_px : int
        Smallest component kept, px².
    max_detections : int
        At most this many (largest first), so a frame full of colour costs bounded work.
    sigma_floor_px : float
        Pixel σ floor of the centre, px.
    sigma_extent_frac : float
        Additional σ as a fraction of the blob's width/height.
    """

    name = "colour"

    def __init__(
        self,
        hsv: HsvRange = RED,
        min_area_px: int = 6,
        max_detections: int = 32,
        sigma_floor_px: float = 0.7,
        sigma_extent_frac: float = 0.08,
    ) -> None:
        self.hsv = hsv
        self.min_area_px = min_area_px
        self.max_detections = max_detections
        self.sigma_floor_px = sigma_floor_px
        self.sigma_extent_frac = sigma_extent_frac
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))

    def mask(self, image: np.ndarray) -> np.ndarray:
        """Binary mask (uint8 0/255) of pixels in the colour range."""
        hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
        r = self.hsv
        if r.h_lo <= r.h_hi:
            m = cv2.inRange(hsv, (r.h_lo, r.s_lo, r.v_lo), (r.h_hi, r.s_hi, r.v_hi))
        else:
            m = cv2.inRange(hsv, (r.h_lo, r.s_lo, r.v_lo), (179, r.s_hi, r.v_hi))
            m |= cv2.inRange(hsv, (0, r.s_lo, r.v_lo), (r.h_hi, r.s_hi, r.v_hi))
        return m

    def detect(self, frame: Frame) -> DetectionSet:
        """Detections of the colour in ``frame``."""
        img = frame.image
        m = self.mask(img)
        # Label only the bounding rectangle of all in-range pixels (usually small).
        bx, by, bw, bh = cv2.boundingRect(m)
        if bw == 0 or bh == 0:
            H, W = img.shape[:2]
            return DetectionSet(frame.stamp_s, frame.seq, (), W, H)
        n, _, stats, cents = cv2.connectedComponentsWithStats(
            m[by : by + bh, bx : bx + bw], connectivity=8
        )
        stats = stats.copy()
        stats[:, 0] += bx
        stats[:, 1] += by
        cents = cents + np.array([bx, by], float)
        order = np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1 if n > 1 else []
        dets = []
        for i in order[: self.max_detections]:
            x, y, w, h, area = (int(v) for v in stats[i])
            if area < self.min_area_px:
                break
            sx = self.sigma_floor_px + self.sigma_extent_frac * w
            sy = self.sigma_floor_px + self.sigma_extent_frac * h
            roi = cv2.cvtColor(img[y : y + h, x : x + w], cv2.COLOR_BGR2HSV)
            hist = cv2.calcHist([roi], [0], m[y : y + h, x : x + w], [8], [0, 180]).ravel()
            hist = hist / max(1.0, float(hist.sum()))
            dets.append(
                Detection(
                    stamp_s=frame.stamp_s,
                    frame_seq=frame.seq,
                    centre_px=cents[i],
                    cov_px2=np.diag([sx * sx, sy * sy]),
                    box_xywh_px=np.array([x, y, w, h], float),
                    score=min(1.0, area / 200.0),
                    detector=self.name,
                    descriptor=hist,
                )
            )
        H, W = img.shape[:2]
        return DetectionSet(frame.stamp_s, frame.seq, tuple(dets), W, H)
