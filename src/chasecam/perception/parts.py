"""A person's appearance by body part: colour histograms of head, shirt and trousers.

One hue histogram of the shirt says only "red shirt": two riders in the same jersey are
one person to it. This descriptor adds the parts a person is told apart by, found from
the shirt's box (what the colour detector sees) by the body's proportions:

- **head** (hair, helmet, cap): the band just above the shirt's box, ``HEAD_H`` of its
  height, the middle ``HEAD_W`` of its width (a head is ~0.2 m wide on 0.5 m shoulders);
- **shirt**: the blob's own pixels (its mask);
- **trousers** (shorts, legs; a rider's legs and bike): the band just below the box,
  ``LEGS_H`` of its height, the middle ``LEGS_W`` of its width.

From a drone at 30–45° depression the head's visible height (its side and top) is about
0.45 of the shirt's and the trousers' about 0.95 (body proportions of ``sim/world/bodies``,
and of people). Each part is a histogram of ``BINS`` = 8 hue bins for coloured pixels
(S ≥ ``MIN_S``, V ≥ ``MIN_V``) and 3 brightness bins for the rest (dark, grey, bright:
black, grey and white clothes have no hue), normalised to unit sum; a part with no
pixels (cut by the image's edge) is all zeros: no evidence. The layout, parts × bins, is
fixed (``DESC_DIM``): tracks store it as one row, and ``tracking.appearance`` compares
rows part by part.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

PARTS = ("head", "shirt", "trousers")
HUE_BINS = 8
GREY_BINS = 3
BINS = HUE_BINS + GREY_BINS
DESC_DIM = len(PARTS) * BINS
HEAD_H, HEAD_W = 0.45, 0.4  # head band: height and width, fractions of the shirt's box
LEGS_H, LEGS_W = 0.95, 0.6  # trousers band
MIN_S, MIN_V = 60, 50  # a pixel less saturated or darker than this has no hue
DARK_V, BRIGHT_V = 70, 170  # the grey bins' edges on V


def _bins(hsv: NDArray[np.uint8]) -> NDArray[np.intp]:
    """Bin index (0..BINS-1) of each pixel of ``hsv`` (K, 3)."""
    h, s, v = hsv[:, 0].astype(np.intp), hsv[:, 1], hsv[:, 2]
    hue = (h * HUE_BINS) // 180
    grey = HUE_BINS + (v >= DARK_V).astype(np.intp) + (v >= BRIGHT_V).astype(np.intp)
    return np.where((s >= MIN_S) & (v >= MIN_V), hue, grey)


def histogram(hsv: NDArray[np.uint8]) -> NDArray[np.float64]:
    """Unit-sum (BINS,) histogram of the pixels ``hsv`` (K, 3); zeros if K = 0."""
    if not len(hsv):
        return np.zeros(BINS)
    c = np.bincount(_bins(hsv), minlength=BINS).astype(np.float64)
    return c / c.sum()


def part_descriptor(
    image_bgr: NDArray[np.uint8],
    box_xywh: tuple[int, int, int, int],
    shirt_mask: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """The (DESC_DIM,) descriptor of the person whose shirt fills ``box_xywh`` of ``image_bgr``.

    Parameters
    ----------
    image_bgr : ndarray, shape (H, W, 3), uint8
        The frame (or the detector's working image: the box is in its pixels).
    box_xywh : (x, y, w, h), int
        The shirt's box, px.
    shirt_mask : ndarray, shape (h, w), bool, optional
        The shirt's pixels inside the box (default: all of it).
    """
    H, W = image_bgr.shape[:2]
    x, y, w, h = (int(v) for v in box_xywh)
    top = max(0, y - max(1, round(HEAD_H * h)))
    bot = min(H, y + h + max(1, round(LEGS_H * h)))
    x0, x1 = max(0, x), min(W, x + w)
    out = np.zeros(DESC_DIM)
    if x1 <= x0 or bot <= top:
        return out
    hsv = cv2.cvtColor(image_bgr[top:bot, x0:x1], cv2.COLOR_BGR2HSV)
    cx = x + 0.5 * w - x0  # the box's centre column in the crop

    def band(r0: int, r1: int, frac: float) -> NDArray[np.uint8]:
        half = max(0.5, 0.5 * frac * w)
        c0, c1 = max(0, int(round(cx - half))), min(x1 - x0, int(round(cx + half)))
        r0, r1 = max(0, r0 - top), max(0, r1 - top)
        return hsv[r0:r1, c0:c1].reshape(-1, 3)

    out[:BINS] = histogram(band(y - round(HEAD_H * h), y, HEAD_W))
    shirt = hsv[max(0, y - top) : max(0, y - top) + h, max(0, x - x0) : max(0, x - x0) + w]
    if shirt_mask is not None:
        m = shirt_mask[: shirt.shape[0], : shirt.shape[1]]
        shirt = shirt[: m.shape[0], : m.shape[1]][m]
    out[BINS : 2 * BINS] = histogram(shirt.reshape(-1, 3))
    out[2 * BINS :] = histogram(band(y + h, y + h + round(LEGS_H * h), LEGS_W))
    return out
