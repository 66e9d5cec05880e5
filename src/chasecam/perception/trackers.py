"""OpenCV single-object trackers (MOSSE, KCF, CSRT) as detectors, and their re-seeding.

OpenCV 5 (opencv-contrib) exposes KCF and CSRT as ``cv2.TrackerKCF_create`` /
``cv2.TrackerCSRT_create`` (box as integers) and MOSSE only in the legacy module,
``cv2.legacy.TrackerMOSSE_create`` (box as floats); :func:`make_tracker` hides that.

A tracker is seeded with a box (the operator's, or a detection's) and then reports one
detection a frame until it says it lost the subject. Its reference point is the box
centre; σ on each axis is ``sigma_floor_px`` plus ``sigma_extent_frac`` of the box's
shorter side (a correlation tracker drifts by a fraction of its window).

:class:`ReseededTracker` runs a tracker between the detections of another detector: the
other detector (colour, fiducial, features; typically in RoI mode) runs every
``reseed_every`` frames and whenever the tracker fails, and its first detection re-seeds
the tracker (box grown by ``box_grow`` to cover the whole subject, e.g. from the shirt
to the person).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import Detection, DetectionSet, Frame
from chasecam.perception.base import Detector

KINDS = ("mosse", "kcf", "csrt")


# KCF's own loss test (peak response below 0.5) fires whenever a small subject turns; at
# 0.3 it keeps the runner through its turns (walk and run, seed 1), still failing on loss.
KCF_DETECT_THRESH = 0.3


def make_tracker(kind: str) -> Any:
    """A new OpenCV tracker of ``kind`` (``mosse``, ``kcf`` or ``csrt``).

    Raises
    ------
    ValueError
        For an unknown kind, or one this OpenCV build lacks (it needs opencv-contrib).
    """
    k = kind.lower()
    legacy = getattr(cv2, "legacy", None)
    makers = {
        "mosse": [getattr(legacy, "TrackerMOSSE_create", None)],
        "kcf": [
            getattr(cv2, "TrackerKCF_create", None),
            getattr(legacy, "TrackerKCF_create", None),
        ],
        "csrt": [
            getattr(cv2, "TrackerCSRT_create", None),
            getattr(legacy, "TrackerCSRT_create", None),
        ],
    }
    if k not in makers:
        raise ValueError(f"unknown tracker {kind!r}; known: {', '.join(KINDS)}")
    for make in makers[k]:
        if make is not None:
            if k == "kcf" and hasattr(cv2, "TrackerKCF_Params") and make is cv2.TrackerKCF_create:
                params = cv2.TrackerKCF_Params()
                params.detect_thresh = KCF_DETECT_THRESH
                return make(params)
            return make()
    raise ValueError(
        f"this OpenCV build has no {k.upper()} tracker; install opencv-contrib-python-headless"
    )


class OpenCvTracker:
    """One OpenCV tracker used as a detector.

    Parameters
    ----------
    kind : str
        ``mosse``, ``kcf`` or ``csrt``.
    sigma_floor_px, sigma_extent_frac : float
        Pixel σ model of the box centre (see module docstring).
    pad : float
        The tracker's window is the seed box scaled by this about its centre (context
        helps a correlation filter on a small subject); reported boxes are scaled back.
    min_window_px : float
        Smallest window side, px.
    """

    def __init__(
        self,
        kind: str = "kcf",
        sigma_floor_px: float = 1.0,
        sigma_extent_frac: float = 0.1,
        pad: float = 1.0,
        min_window_px: float = 0.0,
    ) -> None:
        self.kind = kind.lower()
        make_tracker(self.kind)  # fail now, not at the first seed
        self.name = self.kind
        self.sigma_floor_px = sigma_floor_px
        self.sigma_extent_frac = sigma_extent_frac
        self.pad = pad
        self.min_window_px = min_window_px
        self._size = np.zeros(2)
        self._trk: Any = None
        self.box: NDArray[np.float64] | None = None
        self.failures = 0

    @property
    def active(self) -> bool:
        """Whether the tracker holds the subject."""
        return self._trk is not None

    def seed(self, image: NDArray[np.uint8], box_xywh_px: NDArray[np.float64] | tuple) -> bool:
        """(Re)start tracking the box in ``image``; False if the box is unusable."""
        H, W = image.shape[:2]
        x, y, w, h = (float(v) for v in box_xywh_px)
        self._size = np.array([w, h])
        cx, cy = x + w / 2, y + h / 2
        w = max(w * self.pad, self.min_window_px)
        h = max(h * self.pad, self.min_window_px)
        x, y = cx - w / 2, cy - h / 2
        x0, y0 = max(0.0, x), max(0.0, y)
        x1, y1 = min(float(W), x + w), min(float(H), y + h)
        if x1 - x0 < 4 or y1 - y0 < 4:
            self._trk = None
            return False
        trk = make_tracker(self.kind)
        if self.kind == "mosse":
            trk.init(image, (x0, y0, x1 - x0, y1 - y0))
        else:
            trk.init(image, (int(x0), int(y0), int(round(x1 - x0)), int(round(y1 - y0))))
        self._trk = trk
        self.box = np.array([cx - self._size[0] / 2, cy - self._size[1] / 2, *self._size])
        return True

    def drop(self) -> None:
        """Stop tracking."""
        self._trk = None

    def detect(self, frame: Frame) -> DetectionSet:
        """The tracked box in ``frame``, or nothing if not seeded or lost."""
        H, W = frame.image.shape[:2]
        if self._trk is None:
            return DetectionSet(frame.stamp_s, frame.seq, (), W, H)
        ok, box = self._trk.update(frame.image)
        b = np.array(box, float)
        if not ok or b[2] < 2 or b[3] < 2 or not np.all(np.isfinite(b)):
            self.failures += 1
            self._trk = None
            return DetectionSet(frame.stamp_s, frame.seq, (), W, H)
        c = b[:2] + b[2:] / 2
        b = np.concatenate([c - self._size / 2, self._size])
        self.box = b
        sx = sy = self.sigma_floor_px + self.sigma_extent_frac * min(b[2], b[3])
        det = Detection(
            stamp_s=frame.stamp_s,
            frame_seq=frame.seq,
            centre_px=np.array([b[0] + b[2] / 2, b[1] + b[3] / 2]),
            cov_px2=np.diag([sx * sx, sy * sy]),
            box_xywh_px=b,
            score=0.5,
            detector=self.name,
            descriptor=np.zeros(0),
        )
        return DetectionSet(frame.stamp_s, frame.seq, (det,), W, H)


def grow_box(
    box: NDArray[np.float64], grow: tuple[float, float, float, float]
) -> NDArray[np.float64]:
    """``box`` extended by fractions of its size: (left, top, right, bottom)."""
    x, y, w, h = box
    gl, gt, gr, gb = grow
    return np.array([x - gl * w, y - gt * h, w * (1 + gl + gr), h * (1 + gt + gb)])


class ReseededTracker:
    """A tracker re-seeded by another detector.

    Parameters
    ----------
    tracker : OpenCvTracker
        Runs every frame.
    seeder : Detector
        Runs every ``reseed_every`` frames and when the tracker is lost.
    reseed_every : int
        Frames between re-seeds while tracking (0: only when lost).
    box_grow : (4,) tuple of float
        Seeder box → tracker box growth (left, top, right, bottom fractions).
    """

    def __init__(
        self,
        tracker: OpenCvTracker,
        seeder: Detector,
        reseed_every: int = 15,
        box_grow: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    ) -> None:
        self.tracker = tracker
        self.seeder = seeder
        self.name = f"{tracker.name}<{seeder.name}"
        self.reseed_every = reseed_every
        self.box_grow = box_grow
        self.reseeds = 0
        self._since = 0

    def detect(self, frame: Frame) -> DetectionSet:
        """The tracker's box, re-seeded from the seeder when due or lost."""
        out = self.tracker.detect(frame) if self.tracker.active else None
        self._since += 1
        due = self.reseed_every and self._since >= self.reseed_every
        if out is None or not out.detections or due:
            seeds = self.seeder.detect(frame).detections
            if seeds:
                box = grow_box(seeds[0].box_xywh_px, self.box_grow)
                if self.tracker.seed(frame.image, box):
                    self.reseeds += 1
                    self._since = 0
                    if out is None or not out.detections:
                        b = self.tracker.box
                        assert b is not None
                        out = self._as_tracker_detection(frame, seeds[0], b)
        H, W = frame.image.shape[:2]
        if out is None:
            return DetectionSet(frame.stamp_s, frame.seq, (), W, H)
        dets = tuple(
            Detection(
                d.stamp_s,
                d.frame_seq,
                d.centre_px,
                d.cov_px2,
                d.box_xywh_px,
                d.score,
                self.name,
                d.descriptor,
            )
            for d in out.detections
        )
        return DetectionSet(frame.stamp_s, frame.seq, dets, W, H)

    def _as_tracker_detection(
        self, frame: Frame, seed: Detection, b: NDArray[np.float64]
    ) -> DetectionSet:
        t = self.tracker
        sx = sy = t.sigma_floor_px + t.sigma_extent_frac * min(b[2], b[3])
        det = Detection(
            frame.stamp_s,
            frame.seq,
            np.array([b[0] + b[2] / 2, b[1] + b[3] / 2]),
            np.diag([sx * sx, sy * sy]),
            b,
            seed.score,
            self.name,
            seed.descriptor,
        )
        H, W = frame.image.shape[:2]
        return DetectionSet(frame.stamp_s, frame.seq, (det,), W, H)
