"""Split a colour blob that holds two or more people into one part per person.

Two people in the same colour who overlap in the image are one connected component of
the colour mask. The camera looks down at the scene (≈ 35°), so such a merge has one of
two shapes, and each has a cue in the mask's own shape:

- **side by side** (about the same range): the blob is wider than one shirt. One
  shirt's width is about twice the largest inscribed radius of the mask (its distance
  transform's maximum, which the union of two overlapping shirts does not raise much);
  a blob ≥ ``min_width_ratio`` of that is cut into columns: boxes one shirt wide placed
  greedily where they cover the most mask columns, each kept if it covers at least
  ``min_new_cover`` of the first one's pixels, columns going to the nearest box.
- **one behind the other** (the further one higher in the image): the blob is taller
  than one shirt and, where the nearer person's shirt begins, the nearer person's head
  (not in the colour) cuts a notch into the further shirt — rows with a gap inside them
  *below* solid rows. A single shirt's head notch is only at its top. Each interior
  notch starts a new part.

Only the mask is used (no range, no truth), so the parts are what the image supports;
the caller gives each part its own centroid and covariance (see
:class:`chasecam.perception.colour.ColourBlobDetector`).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

BoolArray = NDArray[np.bool_]


def shirt_width_px(sub: BoolArray) -> float:
    """Width of one shirt in this blob, px: twice the mask's largest inscribed radius."""
    pad = np.pad(sub.astype(np.uint8), 1)
    dt = cv2.distanceTransform(pad, cv2.DIST_L2, 3)
    return 2.0 * float(dt.max())


def column_parts(
    sub: BoolArray,
    width_px: float,
    min_width_ratio: float = 1.6,
    min_new_cover: float = 0.35,
    min_shirt_px: float = 6.0,
    min_fill: float = 0.5,
) -> list[BoolArray]:
    """Cut a blob into side-by-side parts one shirt wide (``[sub]`` if it is one).

    Parameters
    ----------
    sub : ndarray of bool, shape (h, w)
        The component's mask in its bounding box.
    width_px : float
        One shirt's width, px (:func:`shirt_width_px`).
    min_shirt_px, min_fill : float
        Never cut a blob whose shirt width is below ``min_shirt_px`` or which fills less
        than ``min_fill`` of its bounding box: thin, ragged shapes (a shirt seen through
        leaves, or broken up by compression) are one person, not several.
    """
    h, w = sub.shape
    ws = int(round(width_px))
    if width_px < min_shirt_px or w < min_width_ratio * width_px:
        return [sub]
    if np.count_nonzero(sub) < min_fill * h * w:
        return [sub]
    col = sub.sum(axis=0).astype(float)
    left = col.copy()
    centres: list[float] = []
    first = 0.0
    for _ in range(max(1, int(w // ws) + 1)):
        cover = np.convolve(left, np.ones(ws), "valid")  # cover[x0] = columns x0 .. x0+ws-1
        x0 = int(np.argmax(cover))
        got = float(cover[x0])
        if not centres:
            first = got
        elif got < min_new_cover * first:
            break
        centres.append(x0 + 0.5 * (ws - 1))
        left[x0 : x0 + ws] = 0.0
    if len(centres) < 2:
        return [sub]
    c = np.array(sorted(centres))
    owner = np.argmin(np.abs(np.arange(w)[:, None] - c[None, :]), axis=1)
    parts = []
    for k in range(len(c)):
        part = sub & (owner == k)[None, :]
        if part.any():
            parts.append(part)
    return parts if len(parts) > 1 else [sub]


def notch_rows(
    sub: BoolArray,
    min_gap_frac: float = 0.15,
    min_solid_above: int = 2,
    min_solid_below: int = 3,
    min_aspect: float = 1.2,
) -> list[int]:
    """Rows (in ``sub``) where a further shirt's interior head notch starts a new part.

    A row is *gapped* if the mask has a hole inside it at least ``min_gap_frac`` of the
    blob's width (≥ 2 px) wide; *solid* if it is not gapped and at least 60 % as full as
    the blob's fuller rows. A run of ≥ 2 gapped rows with ≥ ``min_solid_above`` solid rows
    above and ≥ ``min_solid_below`` below is a notch; a blob less than ``min_aspect``
    times as tall as wide is never cut (one shirt is about 1.4 here).
    """
    h, w = sub.shape
    if h < 8 or h < min_aspect * w:
        return []
    cnt = sub.sum(axis=1)
    has = cnt > 0
    if not has.any():
        return []
    first = np.argmax(sub, axis=1)
    last = w - 1 - np.argmax(sub[:, ::-1], axis=1)
    holes = np.where(has, last - first + 1 - cnt, 0)
    gap = has & (holes >= max(2, int(np.ceil(min_gap_frac * w))))
    solid = (cnt >= 0.6 * np.percentile(cnt[has], 75)) & ~gap
    solid_above = np.concatenate([[0], np.cumsum(solid)])  # solid rows in [0, r)
    tops: list[int] = []
    r = 0
    while r < h - 1:
        if (
            gap[r]
            and gap[r + 1]
            and solid_above[r] - solid_above[tops[-1] if tops else 0] >= (min_solid_above)
        ):
            e = r
            while e < h and gap[e]:
                e += 1
            if int(solid[e:].sum()) >= min_solid_below:
                tops.append(r)
            r = e
        else:
            r += 1
    return tops


def split_blob(sub: BoolArray) -> list[tuple[BoolArray, float]]:
    """The parts of one component's mask, one per person it seems to hold (≥ 1).

    Returns (part mask, shirt height px) pairs. The height is 0 for a part seen whole,
    and for a part cut off by a nearer person's notch below it (the further person,
    whose lower shirt is hidden) the height of the shirt below it: its shirt's centre is
    then half that height below the part's top, not the visible part's centroid.
    """
    out: list[tuple[BoolArray, float]] = []
    for part in column_parts(sub, shirt_width_px(sub)):
        rows = np.flatnonzero(part.any(axis=1))
        cols = np.flatnonzero(part.any(axis=0))
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        tops = notch_rows(part[r0:r1, c0:c1])
        if not tops:
            out.append((part, 0.0))
            continue
        edges = [r0, *(r0 + t for t in tops), r1]
        pieces = []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            piece = np.zeros_like(part)
            piece[lo:hi] = part[lo:hi]
            pieces.append((piece, hi - lo))
        for k, (piece, _) in enumerate(pieces):
            below = float(pieces[k + 1][1]) if k + 1 < len(pieces) else 0.0
            if piece.any():
                out.append((piece, below))
    return out
