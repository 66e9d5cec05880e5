"""Actor bodies: coloured boxes in the actor's frame, and the optional fiducial marker.

The actor frame has x forward, y right, z up, origin on the ground under the actor. A
person is about 0.5 × 0.3 × 1.75 m (trousers, shirt, head: skin or a helmet); a cyclist
adds a bike under a seated rider; a skier adds skis; a car is a body and a cabin.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.sim.config import COLOURS_BGR, ActorConfig

SKIN_BGR = (120, 150, 200)
TYRE_BGR = (25, 25, 25)
GLASS_BGR = (70, 60, 50)
_ARUCO = {
    "4X4_50": cv2.aruco.DICT_4X4_50,
    "5X5_100": cv2.aruco.DICT_5X5_100,
    "APRILTAG_36h11": cv2.aruco.DICT_APRILTAG_36h11,
}


@dataclass(frozen=True)
class Part:
    """A coloured box in the actor frame: centre x offset, half sizes and z range, m."""

    x_half_m: float
    y_half_m: float
    z_lo_m: float
    z_hi_m: float
    bgr: tuple[int, int, int]
    x_off_m: float = 0.0


def shape_of(cfg: ActorConfig) -> str:
    """The body shape of an actor (``auto`` resolved from the motion model)."""
    if cfg.shape != "auto":
        return cfg.shape
    return {"cyclist": "cyclist", "skier": "skier", "car": "car"}.get(cfg.motion, "person")


def body_parts(cfg: ActorConfig) -> tuple[Part, ...]:
    """Boxes making up the actor's body, in drawing-independent order."""
    h, w, d = cfg.height_m, cfg.width_m, cfg.depth_m
    shirt, trousers = COLOURS_BGR[cfg.shirt], COLOURS_BGR[cfg.trousers]
    head = SKIN_BGR if cfg.head == "skin" else COLOURS_BGR[cfg.head]
    shape = shape_of(cfg)
    if shape == "car":
        ln = max(d, 3.0) if cfg.depth_m == 0.3 else d  # a person's default depth means "a car"
        wd = max(w, 1.7) if cfg.width_m == 0.5 else w
        hh = max(h, 1.45) if cfg.height_m == 1.75 else h
        return (
            Part(ln / 2, wd / 2, 0.3, 0.68 * hh, shirt),
            Part(0.27 * ln, 0.45 * wd, 0.68 * hh, hh, GLASS_BGR, -0.05 * ln),
        )
    if shape == "box":
        return (Part(d / 2, w / 2, 0.0, h, shirt),)
    if shape == "cyclist":
        return (
            Part(0.85, 0.06, 0.0, 0.7, TYRE_BGR),  # wheels and frame
            Part(0.12, 0.17, 0.7, 0.48 * h, trousers, -0.05),
            Part(0.2, 0.22, 0.48 * h, 0.82 * h, shirt, 0.05),
            Part(0.1, 0.1, 0.84 * h, h, head, 0.1),
        )
    parts = (
        Part(d * 0.4, w * 0.4, 0.0, 0.47 * h, trousers),
        Part(d * 0.5, w * 0.5, 0.47 * h, 0.84 * h, shirt),
        Part(0.1, 0.1, 0.86 * h, h, head),
    )
    if shape == "skier":
        parts = (Part(0.85, 0.14, 0.0, 0.05, TYRE_BGR),) + parts
    return parts


def marker_bits(cfg: ActorConfig) -> NDArray[np.uint8] | None:
    """The fiducial's cell pattern (1 = white) including its black border, or None."""
    if cfg.marker_id < 0:
        return None
    dic = cv2.aruco.getPredefinedDictionary(_ARUCO[cfg.marker_dict])
    side = dic.markerSize + 2
    img = cv2.aruco.generateImageMarker(dic, cfg.marker_id, side)
    return (img > 127).astype(np.uint8)


def box_corners(parts: tuple[Part, ...]) -> NDArray[np.float64]:
    """Corners of every part in the actor frame (x fwd, y right, z up), shape (P, 8, 3)."""
    sx = np.array([-1, 1, 1, -1, -1, 1, 1, -1], dtype=float)
    sy = np.array([-1, -1, 1, 1, -1, -1, 1, 1], dtype=float)
    lo = np.array([1, 1, 1, 1, 0, 0, 0, 0], dtype=float)
    out = np.empty((len(parts), 8, 3))
    for i, p in enumerate(parts):
        out[i, :, 0] = p.x_off_m + sx * p.x_half_m
        out[i, :, 1] = sy * p.y_half_m
        out[i, :, 2] = lo * p.z_lo_m + (1 - lo) * p.z_hi_m
    return out
