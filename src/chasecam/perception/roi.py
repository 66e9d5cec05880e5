"""Region-of-interest search: look around the predicted position first, the whole frame after.

:class:`RoiSearch` wraps any stateless :class:`~chasecam.perception.base.Detector`. It
keeps a constant-velocity prediction of the subject's pixel position from its own last
two hits (or takes one from outside through :meth:`RoiSearch.predict`, e.g. from the
tracker). Each frame it runs the wrapped detector on a crop around the prediction; only
when that finds nothing does it search the whole frame. Detections are returned in
full-frame pixels, nearest to the prediction first (the first detection is the wrapper's
claim of the subject), so a look-alike elsewhere in the frame does not take over while
the subject is in its window.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import Detection, DetectionSet, Frame
from chasecam.perception.base import Detector


def shift_detection(d: Detection, dx_px: float, dy_px: float, name: str) -> Detection:
    """``d`` moved by (dx, dy) px (from crop to full-frame pixels) and renamed."""
    off = np.array([dx_px, dy_px])
    box = d.box_xywh_px.copy()
    box[:2] += off
    return dataclasses.replace(d, centre_px=d.centre_px + off, box_xywh_px=box, detector=name)


class RoiSearch:
    """Search a window around the predicted position, then the whole frame.

    Parameters
    ----------
    detector : Detector
        Stateless detector to run on the crop and on the full frame.
    min_half_px : int
        Smallest half-size of the window, px.
    box_factor : float
        Window half-size is at least this many times the last detection's larger side.
    lost_after : int
        Frames without a hit after which the prediction is dropped (full-frame search).
    full_every : int
        Also search the whole frame every this many frames (0: only when the window fails),
        so that a subject re-appearing elsewhere is found; the window's hits still lead.
    """

    def __init__(
        self,
        detector: Detector,
        min_half_px: int = 48,
        box_factor: float = 1.5,
        lost_after: int = 15,
        full_every: int = 0,
    ) -> None:
        self.detector = detector
        self.name = f"{detector.name}+roi"
        self.min_half_px = min_half_px
        self.box_factor = box_factor
        self.lost_after = lost_after
        self.full_every = full_every
        self.centre_px: NDArray[np.float64] | None = None
        self.vel_px: NDArray[np.float64] = np.zeros(2)
        self.half_px = float(min_half_px)
        self.misses = 0
        self.last_seq: int | None = None
        self.roi_hits = 0
        self.full_searches = 0
        self._n = 0

    def predict(self, centre_px: NDArray[np.float64], half_size_px: float) -> None:
        """Set the next search window from outside (e.g. a track's predicted position)."""
        self.centre_px = np.asarray(centre_px, float).copy()
        self.vel_px = np.zeros(2)
        self.half_px = max(float(self.min_half_px), float(half_size_px))
        self.misses = 0

    def reset(self) -> None:
        """Forget the prediction: the next frame is searched whole."""
        self.centre_px = None
        self.vel_px = np.zeros(2)
        self.misses = 0

    def window(self, width_px: int, height_px: int) -> tuple[int, int, int, int] | None:
        """The crop (x0, y0, x1, y1) for the next frame, or None for a full-frame search."""
        if self.centre_px is None:
            return None
        c = self.centre_px + self.vel_px
        h = self.half_px * (1.0 + 0.5 * self.misses)
        x0, y0 = int(max(0, c[0] - h)), int(max(0, c[1] - h))
        x1, y1 = int(min(width_px, c[0] + h)), int(min(height_px, c[1] + h))
        if x1 - x0 < 8 or y1 - y0 < 8:
            return None
        return x0, y0, x1, y1

    def detect(self, frame: Frame) -> DetectionSet:
        """Detections in ``frame``, nearest to the prediction first."""
        H, W = frame.image.shape[:2]
        self._n += 1
        win = self.window(W, H)
        dets: list[Detection] = []
        if win is not None:
            x0, y0, x1, y1 = win
            crop = Frame(frame.stamp_s, frame.image[y0:y1, x0:x1], frame.seq, frame.camera_id)
            found = self.detector.detect(crop).detections
            dets = [shift_detection(d, x0, y0, self.name) for d in found]
            if dets:
                self.roi_hits += 1
        if not dets or (self.full_every and self._n % self.full_every == 0):
            self.full_searches += 1
            full = [
                dataclasses.replace(d, detector=self.name)
                for d in self.detector.detect(frame).detections
            ]
            if dets:  # keep the window's hits first, add the others found elsewhere
                dets = dets + [
                    d
                    for d in full
                    if not any(np.allclose(d.centre_px, e.centre_px, atol=2.0) for e in dets)
                ]
            else:
                dets = full
        if self.centre_px is not None and dets:
            ref = self.centre_px + self.vel_px
            dets.sort(key=lambda d: float(np.sum((d.centre_px - ref) ** 2)))
        self._update(dets, frame.seq)
        return DetectionSet(frame.stamp_s, frame.seq, tuple(dets), W, H)

    def _update(self, dets: list[Detection], seq: int) -> None:
        if not dets:
            self.misses += 1
            if self.misses > self.lost_after:
                self.reset()
            return
        best = dets[0]
        if self.centre_px is not None and self.last_seq is not None and seq > self.last_seq:
            v = (best.centre_px - self.centre_px) / (seq - self.last_seq)
            self.vel_px = 0.5 * self.vel_px + 0.5 * v
        self.centre_px = best.centre_px.copy()
        self.half_px = max(
            float(self.min_half_px), self.box_factor * float(max(best.box_xywh_px[2:]))
        )
        self.misses = 0
        self.last_seq = seq
