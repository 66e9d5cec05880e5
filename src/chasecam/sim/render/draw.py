"""Drawing the projected objects of a frame far to near (used by the renderer).

Each object, an actor or a tree, is drawn whole before the next nearer one: an actor box
by box (far to near), face by face, with the fiducial marker right after the back face it
is printed on; a tree as its trunk's faces, canopy disc and highlight. Labels go into the
label image in the same order (actor k → k + 1, each box as its outline, the convex hull
of its corners). Labels exist to count each actor's visible pixels, so an occluder is
labelled only where it can hide an actor: when its image box meets the window of an actor
drawn before it (farther away). Polygons are cv2 fixed point (px ×16, ``shift`` 4).
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.sim.render.scene import _BACK, CANOPY_BGR, HIGHLIGHT_BGR, OCCLUDER_LABEL

_AA, _L8 = cv2.LINE_AA, cv2.LINE_8
_fill, _hull = cv2.fillConvexPoly, cv2.convexHull

Box = tuple[int, int, int, int]


class FaceLists:
    """The faces to draw of all boxes of a frame as flat lists, box by box, face by face.

    Parameters
    ----------
    pts : ndarray, shape (B, 6, 4, 2), int32
        Face polygons (px ×16) in the image drawn into.
    visible : ndarray, shape (B, 6), bool
        Which faces are drawn.
    colours : ndarray, shape (B, 6, 3), int
        Their shaded BGR.
    """

    def __init__(self, pts: NDArray[np.int32], visible: NDArray[np.bool_], colours) -> None:
        b, f = np.nonzero(visible)
        self.polys = list(pts[b, f])
        self.back = (f == _BACK).tolist()
        self.colours = colours[b, f].tolist()
        self.start = np.concatenate([[0], np.cumsum(np.count_nonzero(visible, axis=1))]).tolist()


def _meets(box: Box, windows: list[Box]) -> bool:
    x0, y0, x1, y1 = box
    for a0, b0, a1, b1 in windows:
        if x0 < a1 and a0 < x1 and y0 < b1 and b0 < y1:
            return True
    return False


def draw_tree(
    img: NDArray[np.uint8],
    lab: NDArray[np.uint8],
    p: int,
    fl: FaceLists,
    q8: NDArray[np.int32],
    disc_img: NDArray[np.int32] | None,
    high_img: NDArray[np.int32] | None,
    disc: NDArray[np.int32] | None,
    box: Box,
    windows: list[Box],
) -> None:
    """Draw the tree whose trunk is box ``p`` (corners ``q8[p]``) and its canopy (``disc``
    in the label image, ``disc_img``/``high_img`` in ``img``; None: not drawn); labelled
    only if its ``box`` meets one of the ``windows`` of the actors drawn so far."""
    s0, s1 = fl.start[p], fl.start[p + 1]
    for q in range(s0, s1):
        _fill(img, fl.polys[q], fl.colours[q], _AA, 4)
    labelled = bool(windows) and _meets(box, windows)
    if labelled and s1 > s0:
        _fill(lab, _hull(q8[p]), OCCLUDER_LABEL, _L8, 4)
    if disc_img is not None:
        _fill(img, disc_img, CANOPY_BGR, _AA, 4)
        _fill(img, high_img, HIGHLIGHT_BGR, _AA, 4)
        if labelled:
            _fill(lab, disc, OCCLUDER_LABEL, _L8, 4)


def draw_actor(
    img: NDArray[np.uint8],
    lab: NDArray[np.uint8],
    boxes: list[int],
    fl: FaceLists,
    q8: NDArray[np.int32],
    label: int,
    marker_box: int,
    draw_marker: Callable[[], None] | None,
) -> list[NDArray[np.int32]]:
    """Draw one actor's ``boxes`` (far to near) and their labels; ``draw_marker()`` is
    called after the back face of box ``marker_box``. Returns the label outlines (n, 2)."""
    polys = []
    start, fpolys, fcols = fl.start, fl.polys, fl.colours
    for p in boxes:
        s0, s1 = start[p], start[p + 1]
        if s0 == s1:
            continue
        for q in range(s0, s1):
            _fill(img, fpolys[q], fcols[q], _AA, 4)
            if p == marker_box and fl.back[q] and draw_marker is not None:
                draw_marker()
        h = _hull(q8[p])
        _fill(lab, h, label, _L8, 4)
        polys.append(h.reshape(-1, 2))
    return polys
