"""The objects of a frame: actors' and trees' boxes posed, projected, culled and shaded in
one vectorised pass, canopy discs and fiducial markers as polygons.

Used by :class:`chasecam.sim.render.renderer.Renderer`, which draws the result far to near.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.sim.config import CameraConfig
from chasecam.sim.render import kernels
from chasecam.sim.render.kernels import BASE_NORMALS, FACES
from chasecam.sim.world import Actor, Tree

NEAR_M = 0.05
MIN_FACE_PX2 = 0.25  # faces whose projection covers less are not drawn
TRUNK_BGR = (40, 60, 90)
CANOPY_BGR = (40, 110, 45)
HIGHLIGHT_BGR = (60, 150, 70)
OCCLUDER_LABEL = 255
_LIGHT = np.array([0.4, 0.3, -0.866])
_BACK = 5  # the back face's index in kernels.FACES (the fiducial is printed on it)


def _box_normals(heading_rad: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """Outward normals (NED) of the six faces of boxes turned by ``heading_rad``.

    Shape (6, 3) for a number, (N, 6, 3) for N headings.
    """
    h = np.asarray(heading_rad, dtype=float)
    ch, sh = np.cos(h), np.sin(h)
    z, o = np.zeros_like(h), np.ones_like(h)
    out = np.stack(
        [
            np.stack([z, z, o], -1),
            np.stack([z, z, -o], -1),
            np.stack([sh, -ch, z], -1),  # left: −right
            np.stack([ch, sh, z], -1),  # forward
            np.stack([-sh, ch, z], -1),  # right
            np.stack([-ch, -sh, z], -1),  # back
        ],
        axis=-2,
    )
    return out


# Canopy discs are drawn as regular polygons whose sides sag < 0.3 px from the circle:
# unit circles of 8, 16, 32 and 64 vertices (padded to 64 rows).
_RING_SIZES = np.array([8, 16, 32, 64], np.int64)
_RING_ARRAY = np.zeros((len(_RING_SIZES), 64, 2))
for _i, _n in enumerate(_RING_SIZES.tolist()):
    _a = 2 * np.pi * np.arange(_n) / _n
    _RING_ARRAY[_i, :_n] = np.stack([np.cos(_a), np.sin(_a)], 1)


def _covered_top(parts, i: int) -> bool:
    """Whether the top face of box ``i`` lies inside the bottom face of another box of the
    same body that stands on it (so it is never seen: the box above hides it)."""
    p = parts[i]
    for q in parts:
        if (
            q is not p
            and abs(q.z_lo_m - p.z_hi_m) < 1e-9
            and abs(q.x_off_m - p.x_off_m) + p.x_half_m <= q.x_half_m
            and p.y_half_m <= q.y_half_m
        ):
            return True
    return False


class _TreeArrays:
    """The static trees of a world as arrays (built once per list of trees)."""

    def __init__(self, trees: list[Tree]) -> None:
        self.key = (id(trees), len(trees), id(trees[0])) if trees else (0, 0, 0)
        self.canopy = np.array([tr.canopy_centre_ned_m for tr in trees]).reshape(-1, 3)
        self.radius = np.array([tr.canopy_radius_m for tr in trees], dtype=float)
        self.height = np.array([tr.height_m for tr in trees], dtype=float)
        self.trunks = np.array([tr.trunk_corners_ned() for tr in trees]).reshape(-1, 8, 3)
        # Whether the trunk's top face lies inside the canopy sphere (always hidden by it).
        gap = self.trunks[:, 4:] - self.canopy[:, None, :]
        self.top_hidden = np.all(np.sum(gap**2, axis=2) < self.radius[:, None] ** 2, axis=1)


class _ActorArrays:
    """The static body data of a list of actors, concatenated (built once per cast)."""

    def __init__(self, actors: list[Actor]) -> None:
        self.key = tuple(map(id, actors))
        self.n_parts = [len(a.parts) for a in actors]
        self.starts = np.concatenate([[0], np.cumsum(self.n_parts)]).astype(np.int64)
        self.owner = np.repeat(np.arange(len(actors)), self.n_parts)
        self.body = np.concatenate([a.corners_body for a in actors] + [np.zeros((0, 8, 3))])
        self.bgr = np.array([p.bgr for a in actors for p in a.parts], float).reshape(-1, 3)
        self.half_top = np.array([float(a.corners_body[:, :, 2].max()) / 2 for a in actors])
        self.top_hidden = np.array(
            [_covered_top(a.parts, i) for a in actors for i in range(len(a.parts))], bool
        )

    def pose(
        self, actors: list[Actor]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Box corners (P, 8, 3), their headings (P,) and actor centres (N, 3), NED m.

        The same numbers as ``Actor.corners_ned`` and ``Actor.centre_ned_m``.
        """
        st = np.array([(a.pos_ne_m[0], a.pos_ne_m[1], a.heading_rad, a.ground_m) for a in actors])
        st = st.reshape(-1, 4)
        centres = np.stack([st[:, 0], st[:, 1], -(st[:, 3] + self.half_top)], axis=1)
        per = st[self.owner]
        ch, sh = np.cos(per[:, 2])[:, None], np.sin(per[:, 2])[:, None]
        cb = self.body
        out = np.empty_like(cb)
        out[..., 0] = per[:, 0:1] + ch * cb[..., 0] - sh * cb[..., 1]
        out[..., 1] = per[:, 1:2] + sh * cb[..., 0] + ch * cb[..., 1]
        out[..., 2] = -(per[:, 3:4] + cb[..., 2])
        return out, per[:, 2], centres


class Scene:
    """Projection of the objects into the virtual camera.

    Parameters
    ----------
    vcam : PinholeCamera
        The ideal virtual camera the objects are drawn in.
    cfg : CameraConfig
        ``raster_edge_px`` (the shrink of drawn shapes).
    """

    def __init__(self, vcam: PinholeCamera, cfg: CameraConfig) -> None:
        self.vcam = vcam
        self.cfg = cfg
        self._trees: _TreeArrays | None = None
        self._marker_grids: dict = {}
        vc = vcam
        self._cam = np.array(
            [
                vc.fx_px,
                vc.fy_px,
                vc.cx_px,
                vc.cy_px,
                vc.width_px,
                vc.height_px,
                cfg.raster_edge_px,
                NEAR_M,
                MIN_FACE_PX2,
            ],
            dtype=np.float64,
        )

    def tree_arrays(self, trees: list[Tree]) -> _TreeArrays:
        key = (id(trees), len(trees), id(trees[0])) if trees else (0, 0, 0)
        if self._trees is None or self._trees.key != key:
            self._trees = _TreeArrays(trees)
        return self._trees

    def trees_in_view(
        self, ta: _TreeArrays, R_CN: NDArray[np.float64], t: NDArray[np.float64]
    ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Indices of the trees that may show in the virtual image, and their canopy centres
        in the camera frame (N, 3) m."""
        if not len(ta.radius):
            return np.zeros(0, np.int64), np.zeros((0, 3))
        c = ta.canopy @ R_CN.T + t
        idx = kernels.compiled().trees_in_view(c, ta.height, self._cam)
        return idx, c[idx]

    def canopies(
        self,
        ta: _TreeArrays,
        idx: NDArray[np.int64],
        c: NDArray[np.float64],
        R_CN: NDArray[np.float64],
    ) -> tuple[list, NDArray[np.int32] | None, NDArray[np.int32] | None]:
        """Canopy discs of the trees in view, the outlines of their spheres, as polygons.

        Returns whether each is drawn (list; a canopy the camera is inside is not), the
        discs and highlights as polygons (virtual px ×16, int32, (N, n, 2)), and the discs'
        boxes (x0, y0, x1, y1) virtual px (N, 4).
        """
        lit = R_CN @ (-_LIGHT)
        draw, disc, high, box = kernels.compiled().canopy_discs(
            c, ta.radius[idx], self._cam, NEAR_M, lit, _RING_ARRAY, _RING_SIZES
        )
        if not disc.shape[1]:
            return draw.tolist(), None, None, None
        return draw.tolist(), disc, high, box

    def faces(
        self,
        corners: NDArray[np.float64],
        heading: NDArray[np.float64],
        bgr: NDArray[np.float64],
        cam_pos: NDArray[np.float64],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
        top_hidden: NDArray[np.bool_] | None = None,
    ):
        """Project boxes (P, 8, 3) turned by ``heading`` (P,) rad, coloured ``bgr`` (P, 3);
        ``top_hidden`` (P,) marks boxes whose top face is never seen (not drawn).

        Returns face polygons in virtual px ×16 (P, 6, 4, 2), the corners ×16 (P, 8, 2),
        which faces to draw (P, 6) bool (none when the box is off the image), shaded
        colours (P, 6, 3) int32 BGR, whether each box is wholly in front of the camera
        (P,) bool, each box's squared distance (list of P), and each box's projected
        extent lo, hi (P, 2) virtual px (before the shrink).

        OpenCV's antialiased polygon fill covers every pixel an edge touches (about
        0.75 px beyond the true edge), so each box's projection is shrunk by
        ``raster_edge_px`` about its middle: the drawn area matches the geometric one (and
        the truth box). Faces seen almost edge on (< ``MIN_FACE_PX2``) are not drawn. The
        loop is :func:`chasecam.sim.render.kernels.project_boxes`.
        """
        if top_hidden is None:
            top_hidden = np.zeros(len(corners), bool)
        pts, q8, visible, colours, ok, depth, lo, hi = kernels.compiled().project_boxes(
            np.ascontiguousarray(corners, dtype=np.float64),
            np.ascontiguousarray(heading, dtype=np.float64),
            np.ascontiguousarray(bgr, dtype=np.float64),
            np.asarray(cam_pos, dtype=np.float64),
            np.ascontiguousarray(R_CN, dtype=np.float64),
            np.asarray(t, dtype=np.float64),
            np.ascontiguousarray(top_hidden, dtype=np.bool_),
            self._cam,
            _LIGHT,
            FACES,
            BASE_NORMALS,
        )
        return pts, q8, visible, colours, ok, depth.tolist(), lo, hi

    def draw_marker(
        self,
        img: NDArray[np.uint8],
        actor: Actor,
        p: int,
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
        off: NDArray[np.int32],
    ) -> None:
        """The fiducial on the back face of part ``p``, cell by cell (white quiet zone);
        ``img``'s origin is at virtual px ``off`` / 16."""
        key = (id(actor), p)
        grid = self._marker_grids.get(key)
        if grid is None:
            grid = self._marker_grids[key] = _marker_grid(actor, p)
        grid_b, n, black = grid
        ch, sh = math.cos(actor.heading_rad), math.sin(actor.heading_rad)
        R = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, -1.0]])  # body → NED
        o = np.array([actor.pos_ne_m[0], actor.pos_ne_m[1], -actor.ground_m])
        pc = grid_b @ (R_CN @ R).T + (R_CN @ o + t)
        z = pc[:, 2]
        if z.min() <= NEAR_M:
            return
        vc = self.vcam
        q = np.empty((len(pc), 2), np.int32)
        q[:, 0] = np.round(16 * (vc.fx_px * pc[:, 0] / z + vc.cx_px)) - off[0]
        q[:, 1] = np.round(16 * (vc.fy_px * pc[:, 1] / z + vc.cy_px)) - off[1]
        m = n + 1
        corners = q[[0, m - 1, m * m - 1, m * (m - 1)]]
        cv2.fillConvexPoly(img, corners, (235, 235, 235), cv2.LINE_AA, 4)
        if len(black):
            # Black cells as one call: cells only touch, so none is filled twice.
            cv2.fillPoly(img, list(q[black]), (20, 20, 20), cv2.LINE_AA, 4)


def _marker_grid(actor: Actor, p: int) -> tuple[NDArray[np.float64], int, NDArray[np.int64]]:
    """The marker's cell corners in the body frame (x fwd, y right, z up), m, (n+1)², the
    cells across n (with the quiet zone) and the corner indices of its black cells (K, 4)."""
    bits = actor.marker
    assert bits is not None
    part = actor.parts[p]
    n = bits.shape[0]
    side = actor.cfg.marker_size_m
    zc = 0.5 * (part.z_lo_m + part.z_hi_m)
    x = part.x_off_m - part.x_half_m - 0.005
    cell = side / n
    # One white cell of quiet zone all round; seen from behind, the marker's left is the
    # body's left (−y).
    ys = np.linspace(-side / 2 - cell, side / 2 + cell, n + 3)
    zs = np.linspace(zc + side / 2 + cell, zc - side / 2 - cell, n + 3)
    yy, zz = np.meshgrid(ys, zs)
    grid_b = np.stack([np.full(yy.shape, x), yy, zz], axis=-1).reshape(-1, 3)
    n += 2
    m = n + 1
    black = [
        [i * m + j, i * m + j + 1, (i + 1) * m + j + 1, (i + 1) * m + j]
        for i in range(1, n - 1)
        for j in range(1, n - 1)
        if not bits[i - 1, j - 1]
    ]
    return grid_b, n, np.array(black, np.int64).reshape(-1, 4)
