"""HSV colour-blob detector, the thesis's method (§4.3.2.3), with hue wrap-around.

Pixels inside the HSV range are grouped into connected components; each component
larger than ``min_area_px`` is a detection. The descriptor is the person's appearance by
body part (head, shirt, trousers: :mod:`chasecam.perception.parts`), for association and
re-identification.

Reference point. By default a detection's ``centre_px`` is the centroid of the coloured
blob (the shirt, for a person: the localiser's ``target_height_m`` is the shirt's
height). With ``body_offset_frac`` > 0 it is the centroid moved down by that fraction of
the blob's height: the offset model of a person whose body centre lies below the shirt's
centre (0.5 h versus 0.655 h for the simulator's people), so the detection claims the
body centre, the point the simulator's truth ``centre_px`` gives.

Covariance. σ of the centre along each image axis is ``sigma_floor_px`` (quantisation,
noise) plus ``sigma_extent_frac`` of the blob's extent on that axis (a partly segmented
blob shifts its centroid by a fraction of its size) and, on the vertical axis, the offset
model's spread ``body_offset_sigma_frac`` × the blob height. The constants are calibrated
on rendered walk video (see ``docs/perception.md``): normalised squared error ≈ 2.

Speed. ``scale`` < 1 thresholds a resized image (0.5 = half resolution: a quarter of the
pixels); results are mapped back to full-resolution pixels and the covariance gains the
quantisation of the coarser grid. For the region-of-interest mode see
:class:`chasecam.perception.roi.RoiSearch`, which works with any detector.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import Detection, DetectionSet, Frame
from chasecam.perception.blobsplit import shirt_width_px, split_blob
from chasecam.perception.parts import part_descriptor

SPLIT_MIN_PX = 8  # a blob smaller than this on both axes is never split, px (working image)


@dataclass(frozen=True)
class HsvRange:
    """An OpenCV HSV range (H in 0–179). ``h_lo > h_hi`` wraps through red (e.g. 170→10)."""

    h_lo: int
    h_hi: int
    s_lo: int = 100
    s_hi: int = 255
    v_lo: int = 60
    v_hi: int = 255

    def __post_init__(self) -> None:
        for name, top in (
            ("h_lo", 179),
            ("h_hi", 179),
            ("s_lo", 255),
            ("s_hi", 255),
            ("v_lo", 255),
            ("v_hi", 255),
        ):
            v = getattr(self, name)
            if not 0 <= v <= top:
                raise ValueError(f"HsvRange.{name}: {v} is outside 0..{top}")
        if self.s_lo > self.s_hi or self.v_lo > self.v_hi:
            raise ValueError(f"HsvRange: empty S or V range in {self}")


RED = HsvRange(170, 10, 120, 255, 70, 255)


def learn_hsv(
    image: NDArray[np.uint8],
    box_xywh_px: NDArray[np.float64] | tuple,
    min_saturation: int = 70,
    hue_margin: int = 4,
) -> HsvRange:
    """Learn a colour range from the box an operator drew around the subject.

    The hue histogram of the box's saturated pixels is compared with that of a ring of
    context around the box: a hue is weighted by the share of its pixels that lie inside
    the box (per unit area), so the grass or sky that a loose box also holds does not win.
    The best-weighted hue on the hue circle (a red straddling 179→0 is one colour) is the
    centre; the range is that hue ± (the spread holding 80 % of the box's pixels near it
    + ``hue_margin``), with S and V floors below the 5th percentile of those pixels.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
        BGR frame.
    box_xywh_px : array_like, shape (4,)
        Operator's box: left, top, width, height, px.
    min_saturation : int
        Pixels less saturated than this (grey, white, skin) are not the colour, 0–255.
    hue_margin : int
        Extra hue half-width, OpenCV hue units (0–179).

    Raises
    ------
    ValueError
        If the box is empty, outside the image, or holds no saturated colour.
    """
    H, W = image.shape[:2]
    x, y, w, h = (int(round(float(v))) for v in box_xywh_px)
    x0, y0, x1, y1 = max(0, x), max(0, y), min(W, x + w), min(H, y + h)
    if x1 - x0 < 2 or y1 - y0 < 2:
        raise ValueError(
            f"learn_hsv: box {tuple(box_xywh_px)} is empty or outside the "
            f"{W}x{H} image; draw a box around the subject"
        )
    hsv_all = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    inside = hsv_all[y0:y1, x0:x1].reshape(-1, 3).astype(int)
    sat = inside[inside[:, 1] >= min_saturation]
    if len(sat) < 4:
        raise ValueError(
            "learn_hsv: the box holds no saturated colour to learn; draw it "
            "around a coloured part of the subject (shirt, jacket)"
        )
    pad_x, pad_y = max(4, x1 - x0), max(4, y1 - y0)
    ring = np.ones((H, W), bool)
    ring[y0:y1, x0:x1] = False
    ring_win = np.zeros((H, W), bool)
    ring_win[max(0, y0 - pad_y) : min(H, y1 + pad_y), max(0, x0 - pad_x) : min(W, x1 + pad_x)] = (
        True
    )
    ctx = hsv_all[ring & ring_win].astype(int)
    ctx = ctx[ctx[:, 1] >= min_saturation]
    k = np.exp(-0.5 * (np.arange(-6, 7) / 3.0) ** 2)

    def smooth(hist: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.convolve(np.concatenate([hist[-6:], hist, hist[:6]]), k, "valid")

    h_in = smooth(np.bincount(sat[:, 0], minlength=180).astype(float))
    area_in = float((x1 - x0) * (y1 - y0))
    area_ctx = max(1.0, float(np.count_nonzero(ring & ring_win)))
    h_ctx = smooth(np.bincount(ctx[:, 0], minlength=180).astype(float)) if len(ctx) else 0.0
    share = h_in / (h_in + h_ctx * (area_in / area_ctx) + 1e-9)
    mode = int(np.argmax(h_in * share**2))
    d = (sat[:, 0] - mode + 90) % 180 - 90  # signed hue distance to the mode
    near = np.abs(d) <= 20
    spread = int(np.ceil(np.percentile(np.abs(d[near]), 80))) if near.any() else 5
    half = min(45, spread + hue_margin)
    lo, hi = (mode - half) % 180, (mode + half) % 180
    s_lo = int(max(min_saturation, np.percentile(sat[near, 1], 5) * 0.8))
    v_lo = int(max(20, np.percentile(sat[near, 2], 5) * 0.7))
    return HsvRange(lo, hi, min(s_lo, 254), 255, min(v_lo, 254), 255)


class ColourBlobDetector:
    """Detects blobs of one colour.

    Parameters
    ----------
    hsv : HsvRange
        Colour to find.
    min_area_px : int
        Smallest component kept, full-resolution px².
    max_detections : int
        At most this many (largest first), so a frame full of colour costs bounded work.
    sigma_floor_px : float
        Pixel σ floor of the centre, px.
    sigma_extent_frac : float
        Additional σ as a fraction of the blob's width/height.
    scale : float
        Resolution at which the mask is computed (1 full, 0.5 half), in (0, 1].
    body_offset_frac : float
        Centre reported this fraction of the blob height below the centroid (0: the blob
        centroid itself; see the module docstring).
    body_offset_sigma_frac : float
        σ of that offset as a fraction of the blob height (added on the vertical axis).
    body_offset_width_frac : float
        Further downward offset as a fraction of the blob's *width* (the width scales with
        range but not with the view's foreshortening, so it predicts the offset better).
    sigma_v_extent_frac : float, optional
        The vertical axis's share of the blob height (default: ``sigma_extent_frac``).
    learn_from_box : bool
        Whether :meth:`seed` (the operator's box) replaces ``hsv`` by a learnt range.
    split_merged : bool
        Whether a blob holding several people (look-alikes overlapping in the image) is
        split into one detection per person (:mod:`chasecam.perception.blobsplit`).
    split_sigma_frac : float
        Extra σ of a split part's centre on each axis, as a fraction of one shirt's width.
    """

    name = "colour"

    def __init__(
        self,
        hsv: HsvRange = RED,
        min_area_px: int = 6,
        max_detections: int = 32,
        sigma_floor_px: float = 0.7,
        sigma_extent_frac: float = 0.08,
        scale: float = 1.0,
        body_offset_frac: float = 0.0,
        body_offset_sigma_frac: float = 0.0,
        learn_from_box: bool = False,
        sigma_v_extent_frac: float | None = None,
        body_offset_width_frac: float = 0.0,
        split_merged: bool = True,
        split_sigma_frac: float = 0.15,
    ) -> None:
        if not 0.05 <= scale <= 1.0:
            raise ValueError(f"ColourBlobDetector.scale must be in [0.05, 1], got {scale}")
        self.hsv = hsv
        self.min_area_px = min_area_px
        self.max_detections = max_detections
        self.sigma_floor_px = sigma_floor_px
        self.sigma_extent_frac = sigma_extent_frac
        self.scale = scale
        self.body_offset_frac = body_offset_frac
        self.body_offset_sigma_frac = body_offset_sigma_frac
        self.learn_from_box = learn_from_box
        self.body_offset_width_frac = body_offset_width_frac
        self.split_merged = split_merged
        self.split_sigma_frac = split_sigma_frac
        self.sigma_v_extent_frac = (
            sigma_extent_frac if sigma_v_extent_frac is None else sigma_v_extent_frac
        )

    def seed(self, image: NDArray[np.uint8], box_xywh_px: NDArray[np.float64]) -> bool:
        """Learn the colour from the operator's box if ``learn_from_box``; True if usable."""
        if not self.learn_from_box:
            return True
        self.hsv = learn_hsv(image, box_xywh_px)
        # The learnt colour may be any part of the subject (shirt, trousers): the offset
        # from its blob to the centre of the operator's box is measured here, once.
        b = np.asarray(box_xywh_px, float)
        keep, self.body_offset_frac = self.body_offset_frac, 0.0
        self.body_offset_width_frac = 0.0
        dets = self.detect(Frame(0.0, image, 0)).detections
        inside = [
            d
            for d in dets
            if b[0] <= d.centre_px[0] <= b[0] + b[2] and b[1] <= d.centre_px[1] <= b[1] + b[3]
        ]
        if not inside:
            self.body_offset_frac = keep
            return False
        d = inside[0]
        self.body_offset_frac = float((b[1] + b[3] / 2 - d.centre_px[1]) / d.box_xywh_px[3])
        return True

    @classmethod
    def from_box(
        cls, image: NDArray[np.uint8], box_xywh_px: NDArray[np.float64] | tuple, **kwargs: float
    ) -> ColourBlobDetector:
        """A detector for the colour inside the operator's box (see :func:`learn_hsv`)."""
        return cls(learn_hsv(image, box_xywh_px), **kwargs)  # type: ignore[arg-type]

    def mask(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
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
        H, W = img.shape[:2]
        s = self.scale
        work = img
        if s < 1.0:
            work = cv2.resize(
                img, (max(1, round(W * s)), max(1, round(H * s))), interpolation=cv2.INTER_AREA
            )
        m = self.mask(work)
        # Label only the bounding rectangle of all in-range pixels (usually small).
        bx, by, bw, bh = cv2.boundingRect(m)
        if bw == 0 or bh == 0:
            return DetectionSet(frame.stamp_s, frame.seq, (), W, H)
        n, lab, stats, cents = cv2.connectedComponentsWithStats(
            m[by : by + bh, bx : bx + bw], connectivity=8
        )
        order = np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1 if n > 1 else []
        min_area = self.min_area_px * s * s
        mh, mw = m.shape
        blobs: list[tuple[int, int, int, int, int, float, float, float, float, NDArray | None]] = []
        for i in order[: self.max_detections]:
            x, y, w, h, area = (int(v) for v in stats[i])
            if area < min_area:
                break
            inside = bx + x > 0 and by + y > 0 and bx + x + w < mw and by + y + h < mh
            parts = (  # a blob cut by the image's edge has no shape to read
                split_blob(lab[y : y + h, x : x + w] == i)
                if self.split_merged and inside and max(w, h) >= SPLIT_MIN_PX
                else ()
            )
            if len(parts) < 2:
                blobs.append((x, y, w, h, area, cents[i][0], cents[i][1], 0.0, 0.0, None))
                continue
            ws = shirt_width_px(lab[y : y + h, x : x + w] == i)
            for part, full_h in parts:
                ys, xs = np.nonzero(part)
                if len(ys) < min_area:
                    continue
                x0, y0, y1 = int(xs.min()), int(ys.min()), int(ys.max())
                cy = float(ys.mean())
                hidden = 0.0
                if full_h > y1 - y0 + 1:  # lower shirt hidden: centre from the top
                    hidden = full_h - (y1 - y0 + 1)
                    cy = y0 + 0.5 * (full_h - 1)
                blobs.append(
                    (
                        x + x0,
                        y + y0,
                        int(xs.max()) - x0 + 1,
                        y1 - y0 + 1,
                        len(ys),
                        x + float(xs.mean()),
                        y + cy,
                        ws,
                        hidden,
                        part[y0:, x0:],
                    )
                )
        dets = [self._detection(frame, work, m, bx, by, b) for b in blobs[: self.max_detections]]
        return DetectionSet(frame.stamp_s, frame.seq, tuple(dets), W, H)

    def _detection(
        self,
        frame: Frame,
        work: NDArray[np.uint8],
        m: NDArray[np.uint8],
        bx: int,
        by: int,
        blob: tuple[int, int, int, int, int, float, float, float, float, NDArray | None],
    ) -> Detection:
        """One detection from a blob (or a part of a split blob) of the working image.

        ``blob`` is (x, y, w, h, area, centre x, centre y, shirt width, hidden height,
        part mask) in the labelled rectangle's pixels; a part (mask not None) gains the
        split's σ ``split_sigma_frac`` × the shirt width on both axes (where the cut
        lies), and a part whose lower shirt is hidden by a nearer person (its centre
        placed from its top, see :func:`~chasecam.perception.blobsplit.split_blob`) a
        vertical σ of a quarter of the hidden height.
        """
        s = self.scale
        inv = 1.0 / s
        # INTER_AREA averages source pixels [i/s, (i+1)/s): pixel i's centre is at
        # (i + 0.5)/s − 0.5 in full-resolution pixels.
        quant = (inv * inv - 1.0) / 12.0 if s < 1.0 else 0.0
        half = 0.5 * inv - 0.5
        x, y, w, h, area, cx, cy, ws, hidden, part = blob
        cu = (cx + bx) * inv + half
        cv_ = (cy + by) * inv + half
        box = np.array([(x + bx) * inv, (y + by) * inv, w * inv, h * inv])
        wf, hf = box[2], box[3]
        sx = self.sigma_floor_px + self.sigma_extent_frac * wf
        sy = self.sigma_floor_px + self.sigma_v_extent_frac * hf
        var_split = (self.split_sigma_frac * ws * inv) ** 2 if part is not None else 0.0
        var_v = sy * sy + (self.body_offset_sigma_frac * hf) ** 2 + quant + var_split
        var_v += (0.25 * hidden * inv) ** 2
        cv_ += self.body_offset_frac * hf + self.body_offset_width_frac * wf
        sel = m[y + by : y + by + h, x + bx : x + bx + w] > 0
        if part is not None:
            sel &= part[:h, :w]
        desc = part_descriptor(work, (x + bx, y + by, w, h), sel)
        return Detection(
            stamp_s=frame.stamp_s,
            frame_seq=frame.seq,
            centre_px=np.array([cu, cv_]),
            cov_px2=np.diag([sx * sx + quant + var_split, var_v]),
            box_xywh_px=box,
            score=min(1.0, area * inv * inv / 200.0),
            detector=self.name,
            descriptor=desc,
        )
