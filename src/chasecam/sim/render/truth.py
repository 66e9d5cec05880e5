"""Per-frame ground truth of the rendered actors: centre, box, visible fraction.

The visible fraction is the actor's label pixels that the real image sees over its whole
silhouette: its label count just after it was drawn (far to near, so nothing nearer hides
it yet), or, for an actor that leaves the image, its polygons drawn alone in a small
buffer (:func:`silhouette_area`).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.msgs.truth import PixelTruth
from chasecam.sim.render import kernels
from chasecam.sim.world import Actor

SIL_PX2 = 16384.0  # silhouettes larger than this many px² are counted at a lower resolution


def silhouette_area(polys: list[NDArray[np.int32]]) -> float:
    """Area of the union of fixed-point (×16) polygons, drawn alone in a small buffer, px²."""
    if not polys:
        return 0.0
    allp = np.concatenate(polys)
    x0, y0 = allp.min(axis=0) // 16 - 1
    x1, y1 = allp.max(axis=0) // 16 + 2
    w, h = int(x1 - x0), int(y1 - y0)
    f = max(1.0, math.sqrt(w * h / SIL_PX2))  # large silhouettes are counted scaled down
    buf = np.zeros((int(h / f) + 2, int(w / f) + 2), np.uint8)
    off = np.array([x0, y0]) * 16
    for p in polys:
        q = np.round((p - off) / f).astype(np.int32)
        cv2.fillConvexPoly(buf, q, 1, cv2.LINE_8, 4)
    return float(cv2.countNonZero(buf)) * f * f


def truths(
    camera: PinholeCamera,
    actors: list[Actor],
    starts: NDArray[np.int64],
    act_corners: NDArray[np.float64],
    centres_ned_m: NDArray[np.float64],
    R_CN: NDArray[np.float64],
    t: NDArray[np.float64],
    seen: dict[int, float],
    sil: dict[int, float],
    near_m: float,
) -> tuple[PixelTruth, ...]:
    """Per-actor truth: centre and box through the real lens, visible fraction.

    Parameters
    ----------
    camera : PinholeCamera
        The real camera.
    actors : list of Actor
        In the order truth is returned.
    starts : ndarray, shape (N + 1,)
        Actor k owns boxes ``starts[k]:starts[k + 1]``.
    act_corners : ndarray, shape (P, 8, 3)
        All actors' box corners, NED m (``Actor.corners_ned``).
    centres_ned_m : ndarray, shape (N, 3)
        Each actor's centre, NED m (``Actor.centre_ned_m``).
    R_CN, t : ndarray
        NED→camera rotation (3, 3) and translation (3,) m.
    seen : dict
        Actor index → its label pixels seen by the real image (drawn actors only).
    sil : dict
        Actor index → whole-silhouette area, virtual px² (drawn actors only).
    near_m : float
        Corners nearer than this (camera depth, m) leave the box empty.
    """
    if not actors:
        return ()
    W, H = camera.width_px, camera.height_px
    lens = np.array([camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px, *camera.dist.tolist()])
    cpx, front, lo, hi, all_front = kernels.compiled().truth_geometry(
        np.ascontiguousarray(centres_ned_m, dtype=np.float64),
        np.ascontiguousarray(act_corners, dtype=np.float64),
        np.asarray(starts, dtype=np.int64),
        np.ascontiguousarray(R_CN, dtype=np.float64),
        np.asarray(t, dtype=np.float64),
        lens,
        near_m,
    )
    inimg = front & camera.in_image(cpx)
    wh = np.array([W, H], float)
    lo = np.minimum(np.maximum(lo, 0.0), wh)
    hi = np.minimum(np.maximum(hi, 0.0), wh)
    size = hi - lo
    has_box = all_front & (size[:, 0] > 0) & (size[:, 1] > 0)
    box_all = np.where(has_box[:, None], np.concatenate([lo, size], axis=1), 0.0)
    out = []
    for k, a in enumerate(actors):
        box = box_all[k]
        vis = 0.0
        s = sil.get(k, 0.0)
        if s > 0 and has_box[k] and k < 254:
            vis = min(1.0, seen.get(k, 0.0) / s)
        centre = cpx[k] if front[k] else np.array([math.nan, math.nan])
        out.append(
            PixelTruth(
                a.actor_id,
                a.cfg.is_subject,
                centre,
                bool(front[k]),
                bool(inimg[k]),
                box,
                vis,
                a.kind,
            )
        )
    return tuple(out)
