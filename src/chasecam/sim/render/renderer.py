"""OpenCV renderer of the gimbal camera's view, with ground truth for every frame.

Per frame, in the ideal *virtual* camera (see :mod:`.lens`):

1. Ground and sky (:mod:`.ground`): the plane by homographies of the pre-tiled texture,
   the height map by ray-marched maps, mip level by depth band, at half resolution.
2. Actors (boxes, back faces culled, Lambert-like shading, an optional fiducial on the
   back) and trees (trunk box, round canopy): every box of every actor and tree in view
   projected, culled and shaded in one vectorised pass, then drawn far to near by a tight
   loop of ``cv2.fillConvexPoly`` calls; each is drawn at once into a label image
   (actor k → k+1, occluders 255) for the visible fractions.
3. The lens: one fixed-point remap to the real, distorted image; then exposure gain,
   motion blur and sensor noise (from a bank of pre-drawn noise images chosen by the
   passed RNG, so one seed gives byte-identical frames).

Truth (:mod:`.truth`): the true centre projected with the real lens
(``PinholeCamera.project``, which is OpenCV's model), the box of all body corners
projected and clipped to the image, and the visible fraction = label pixels seen / the
actor's whole silhouette drawn alone.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.msgs.truth import PixelTruth
from chasecam.sim.config import CameraConfig, WorldConfig
from chasecam.sim.render.effects import Effects
from chasecam.sim.render.ground import GROUND_SCALE, SKY_BGR, Ground
from chasecam.sim.render.lens import Lens
from chasecam.sim.render.textures import ground_texture
from chasecam.sim.render.truth import silhouette_area, truths
from chasecam.sim.world import Actor, Terrain, Tree

__all__ = ["SKY_BGR", "Renderer"]

NEAR_M = 0.05
MIN_FACE_PX2 = 0.25  # faces whose projection covers less are not drawn
BLOCK_MAX_SHARE = 0.5  # objects spread over more of the virtual image: draw it whole
TRUNK_BGR = (40, 60, 90)
CANOPY_BGR = (40, 110, 45)
HIGHLIGHT_BGR = (60, 150, 70)
OCCLUDER_LABEL = 255
# Faces of a box by corner index (corners: 0–3 bottom, 4–7 top; see bodies.box_corners).
_FACES = np.array(
    [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
)
_BACK = 5
_LIGHT = np.array([0.4, 0.3, -0.866])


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


_BASE_NORMALS = _box_normals(0.0)  # (6, 3): a box facing north
_FACE_BITS = 1 << np.arange(6)
_FACE_SETS = [[f for f in range(6) if c >> f & 1] for c in range(64)]  # bit set → faces


# Canopy discs are drawn as regular polygons whose sides sag < 0.3 px from the circle.
_RINGS = {
    n: np.stack([np.cos(2 * np.pi * np.arange(n) / n), np.sin(2 * np.pi * np.arange(n) / n)], 1)
    for n in (8, 16, 32, 64)
}


def _ring_size(rad_px: float) -> int:
    """Vertices of the polygon drawn for a disc of radius ``rad_px``: sag r(1 − cos(π/n)) ≤ 0.3."""
    for n in (8, 16, 32):
        if rad_px * (1 - math.cos(math.pi / n)) <= 0.3:
            return n
    return 64


class _TreeArrays:
    """The static trees of a world as arrays (built once per list of trees)."""

    def __init__(self, trees: list[Tree]) -> None:
        self.key = (id(trees), len(trees), id(trees[0]) if trees else 0)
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


class Renderer:
    """Renders frames of a world from a camera pose.

    Parameters
    ----------
    camera : PinholeCamera
        The real camera: intrinsics and distortion (rendered).
    rng : numpy.random.Generator
        Source of the ground texture, sensor noise and exposure changes.
    cfg : CameraConfig or float, optional
        Noise, exposure, blur settings; a number is just the noise σ (grey levels).
    world_cfg : WorldConfig, optional
        Terrain, ground material and road; default flat grass.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        rng: np.random.Generator,
        cfg: CameraConfig | float | None = None,
        world_cfg: WorldConfig | None = None,
    ) -> None:
        self.camera = camera
        if cfg is None or isinstance(cfg, int | float):  # a bare number: the noise σ
            sigma = 3.0 if cfg is None else float(cfg)
            cfg = CameraConfig(
                width_px=camera.width_px, height_px=camera.height_px, noise_sigma=sigma
            )
        self.cfg = cfg
        self.world_cfg = world_cfg or WorldConfig()
        self.rng = rng
        self.lens = Lens(camera)
        self.vcam = self.lens.virtual
        self.terrain = Terrain(self.world_cfg)
        road_pts = None
        if self.world_cfg.road.kind != "none":
            from chasecam.sim.world import Road

            road_pts = Road(self.world_cfg.road).pts_ne_m
        self.texture = ground_texture(self.world_cfg.ground, self.world_cfg.road, road_pts, rng)
        self.effects = Effects(camera, cfg, rng)
        self.ground = Ground(self.texture, self.terrain, self.vcam)
        self._trees: _TreeArrays | None = None
        self._cast: _ActorArrays | None = None
        self._lens_small: tuple[NDArray[np.int16], NDArray[np.uint16]] | None = None
        self.last_labels: NDArray[np.uint8] | None = None

    # --- the frame ----------------------------------------------------------------------

    def render(
        self,
        cam_pos_ned_m: NDArray[np.float64],
        R_NC: NDArray[np.float64],
        actors: list[Actor],
        trees: list[Tree] | None = None,
        t_s: float = 0.0,
    ) -> tuple[NDArray[np.uint8], tuple[PixelTruth, ...]]:
        """Render one frame and its per-actor ground truth.

        Parameters
        ----------
        cam_pos_ned_m : ndarray, shape (3,)
            Camera centre in NED, m.
        R_NC : ndarray, shape (3, 3)
            Camera→NED rotation.
        actors : list of Actor
            Actors to draw (truth is returned for each, in this order).
        trees : list of Tree, optional
            Occluders.
        t_s : float
            Time of the frame, s (drives exposure changes).
        """
        vc = self.vcam
        R_CN = R_NC.T
        t = -R_CN @ cam_pos_ned_m
        lab = np.zeros((vc.height_px, vc.width_px), np.uint8)
        key = tuple(map(id, actors))
        if self._cast is None or self._cast.key != key:
            self._cast = _ActorArrays(actors)
        cast = self._cast
        act_corners, heading, centres = cast.pose(actors)
        drawn: dict = {}
        if self.lens.identity:
            img = self.ground.draw(cam_pos_ned_m, R_NC)

            def canvas(roi: tuple[int, int, int, int]) -> tuple[NDArray[np.uint8], int, int]:
                return img, 0, 0
        else:
            small, row = self.ground.draw_small(cam_pos_ned_m, R_NC)

            def canvas(roi: tuple[int, int, int, int]) -> tuple[NDArray[np.uint8], int, int]:
                """Where to draw the objects: a block of the virtual image round them, or
                the whole virtual image when they spread wide or reach its edge."""
                x0, y0, x1, y1 = roi
                Wv, Hv = vc.width_px, vc.height_px
                m = 6
                if (
                    x0 < m
                    or y0 < m
                    or x1 > Wv - m
                    or y1 > Hv - m
                    or (x1 - x0) * (y1 - y0) > BLOCK_MAX_SHARE * Wv * Hv
                ):
                    drawn["full"] = self.ground.upsample(small, row)
                    return drawn["full"], 0, 0
                blk, ox, oy = self.ground.block(small, row, roi)
                drawn["block"] = (blk, ox, oy)
                return blk, ox, oy

        sil, windows = self._objects(
            canvas,
            lab,
            cam_pos_ned_m,
            R_CN,
            t,
            actors,
            cast,
            act_corners,
            heading,
            centres,
            trees or [],
        )
        if self.lens.identity:
            out = img
        elif "full" in drawn:
            out = self.lens.distort(drawn["full"])
        else:
            out = self._distort_small(small, row, drawn.get("block"))
        self.last_labels = lab
        out = self.effects.apply(out, R_NC, t_s)
        # Each drawn actor's label pixels left after all drawing, where the real image sees.
        valid = self.lens.valid_v
        seen: dict[int, float] = {}
        for k, (x0, y0, x1, y1) in windows.items():
            hit = lab[y0:y1, x0:x1] == k + 1
            if valid is not None:
                hit &= valid[y0:y1, x0:x1] > 0
            seen[k] = float(np.count_nonzero(hit))
        return out, truths(
            self.camera, actors, cast.starts, act_corners, centres, R_CN, t, seen, sil, NEAR_M
        )

    # --- the lens -----------------------------------------------------------------------

    def _small_lens_maps(self) -> tuple[NDArray[np.int16], NDArray[np.uint16]]:
        """Fixed-point maps from the half-resolution real image to the small virtual ground."""
        cam, vc = self.camera, self.vcam
        W, H = cam.width_px, cam.height_px
        sw, sh = W // GROUND_SCALE, H // GROUND_SCALE
        ax, ay = W / sw, H / sh
        xs, ys = np.meshgrid(ax * np.arange(sw) + (ax - 1) / 2, ay * np.arange(sh) + (ay - 1) / 2)
        pts = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        und = cv2.undistortPoints(pts, cam.K, cam.dist, None, None, None, crit).reshape(-1, 2)
        S = self.ground._S
        u = S[0, 0] * (vc.fx_px * und[:, 0] + vc.cx_px) + S[0, 2]
        v = S[1, 1] * (vc.fy_px * und[:, 1] + vc.cy_px) + S[1, 2]
        return cv2.convertMaps(
            u.reshape(sh, sw).astype(np.float32), v.reshape(sh, sw).astype(np.float32), cv2.CV_16SC2
        )

    def _distort_small(
        self,
        small: NDArray[np.uint8],
        row: NDArray[np.float64],
        block: tuple[NDArray[np.uint8], int, int] | None,
    ) -> NDArray[np.uint8]:
        """The real image from the small ground (remapped at half resolution, upsampled),
        with the full-resolution block holding the objects remapped over it."""
        if self._lens_small is None:
            self._lens_small = self._small_lens_maps()
        cam, vc = self.camera, self.vcam
        W, H = cam.width_px, cam.height_px
        self.ground.sky_small(small, row)
        m1, m2 = self._lens_small
        out_small = cv2.remap(small, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        out = cv2.resize(out_small, (W, H), interpolation=cv2.INTER_LINEAR)
        if block is None:
            return out
        blk, ox, oy = block
        bh, bw = blk.shape[:2]
        # The block's outline through the real lens bounds the output pixels it covers.
        n = 16
        e = np.linspace(0.0, 1.0, n)
        us = np.concatenate([e * bw, np.full(n, bw), e[::-1] * bw, np.zeros(n)]) + ox - 0.5
        vs = np.concatenate([np.zeros(n), e * bh, np.full(n, bh), e[::-1] * bh]) + oy - 0.5
        rays = np.stack([(us - vc.cx_px) / vc.fx_px, (vs - vc.cy_px) / vc.fy_px, np.ones(4 * n)], 1)
        px, _ = cam.project(rays)
        x0, y0 = np.clip(np.floor(px.min(axis=0)).astype(int) - 2, 0, [W, H])
        x1, y1 = np.clip(np.ceil(px.max(axis=0)).astype(int) + 3, 0, [W, H])
        if x1 <= x0 or y1 <= y0:
            return out
        mx, my = self.lens._maps_exact
        sub = np.ascontiguousarray(out[y0:y1, x0:x1])
        cv2.remap(
            blk,
            mx[y0:y1, x0:x1] - np.float32(ox),
            my[y0:y1, x0:x1] - np.float32(oy),
            cv2.INTER_LINEAR,
            dst=sub,
            borderMode=cv2.BORDER_TRANSPARENT,
        )
        out[y0:y1, x0:x1] = sub
        return out

    # --- objects ------------------------------------------------------------------------

    def _tree_arrays(self, trees: list[Tree]) -> _TreeArrays:
        key = (id(trees), len(trees), id(trees[0]) if trees else 0)
        if self._trees is None or self._trees.key != key:
            self._trees = _TreeArrays(trees)
        return self._trees

    def _trees_in_view(
        self, ta: _TreeArrays, R_CN: NDArray[np.float64], t: NDArray[np.float64]
    ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Indices of the trees that may show in the virtual image, and their canopy centres
        in the camera frame (N, 3) m."""
        if not len(ta.radius):
            return np.zeros(0, np.int64), np.zeros((0, 3))
        c = ta.canopy @ R_CN.T + t
        r = ta.height
        vc = self.vcam
        z = np.maximum(c[:, 2], 1e-3)
        u = vc.fx_px * c[:, 0] / z + vc.cx_px
        v = vc.fy_px * c[:, 1] / z + vc.cy_px
        rad = vc.fx_px * r / z
        keep = (
            (c[:, 2] > -r)
            & (u + rad > 0)
            & (u - rad < vc.width_px)
            & (v + rad > 0)
            & (v - rad < vc.height_px)
        )
        keep |= np.einsum("ij,ij->i", c, c) < 4 * r * r  # near trees: let the drawing clip
        idx = np.flatnonzero(keep)
        return idx, c[idx]

    def _canopies(
        self,
        ta: _TreeArrays,
        idx: NDArray[np.int64],
        c: NDArray[np.float64],
        R_CN: NDArray[np.float64],
    ) -> tuple[list, NDArray[np.int32] | None, NDArray[np.int32] | None]:
        """Canopy discs of the trees in view, the outlines of their spheres, as polygons.

        Returns whether each is drawn (list; a canopy the camera is inside is not), and
        the discs and highlights as polygons (virtual px ×16, int32, (N, n, 2)).
        """
        vc = self.vcam
        r = ta.radius[idx]
        z = c[:, 2]
        draw = z > r + NEAR_M
        zs = np.where(draw, z, 1.0)
        u = vc.fx_px * c[:, 0] / zs + vc.cx_px
        v = vc.fy_px * c[:, 1] / zs + vc.cy_px
        rad = np.maximum(
            0.5, vc.fx_px * r / np.sqrt(np.maximum(zs**2 - r * r, 1e-9)) - self.cfg.raster_edge_px
        )
        if not draw.any():
            return draw.tolist(), None, None
        ring = _RINGS[_ring_size(float(rad[draw].max()))]  # fine enough for the largest disc
        lit = R_CN @ (-_LIGHT)
        rs = rad[:, None, None]
        cen = np.stack([u, v], axis=1)[:, None, :]
        disc = np.round(16 * (cen + rs * ring)).astype(np.int32)
        high = np.round(16 * (cen + rs * (0.3 * lit[None, None, :2] + 0.55 * ring))).astype(
            np.int32
        )
        return draw.tolist(), disc, high

    def _objects(
        self,
        canvas,
        lab: NDArray[np.uint8],
        cam_pos: NDArray[np.float64],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
        actors: list[Actor],
        cast: _ActorArrays,
        act_corners: NDArray[np.float64],
        act_heading: NDArray[np.float64],
        centres: NDArray[np.float64],
        trees: list[Tree],
    ) -> tuple[dict[int, float], dict[int, tuple[int, int, int, int]]]:
        """Draw actors and trees far to near into ``lab`` and into the image that
        ``canvas((x0, y0, x1, y1))`` gives for the virtual px the drawing spans (the image,
        and its origin in virtual px).

        Returns each drawn actor's whole silhouette (virtual px²): its label count just
        after it is drawn (nothing nearer is drawn yet), or, for an actor that leaves the
        image (or the part of it the real lens sees), its polygons drawn alone; and the
        window (x0, y0, x1, y1) of the virtual image that holds its label pixels.
        """
        ta = self._tree_arrays(trees)
        tv, tc = self._trees_in_view(ta, R_CN, t)
        n_act = len(act_corners)
        if not n_act and not len(tv):
            return {}, {}
        if len(tv):
            C = np.concatenate([act_corners, ta.trunks[tv]])
            heading = np.concatenate([act_heading, np.zeros(len(tv))])
            bgr = np.concatenate([cast.bgr, np.broadcast_to(TRUNK_BGR, (len(tv), 3))])
        else:
            C, heading, bgr = act_corners, act_heading, cast.bgr
        pts, q8, vis_faces, colours, ok, depth, lo, hi = self._faces(
            C, heading, bgr, cam_pos, R_CN, t
        )
        top_hidden = ta.top_hidden[tv].tolist()
        can_draw, discs, highs = self._canopies(ta, tv, tc, R_CN) if len(tv) else ([], None, None)
        # What gets drawn spans this virtual window: ask for the image to draw it in.
        drawable = np.array([bool(f) for f in vis_faces])
        spans = [np.concatenate([lo[drawable], hi[drawable]])] if drawable.any() else []
        if discs is not None:
            spans.append(discs[np.array(can_draw)].reshape(-1, 2) / 16.0)
        if not spans:
            return {}, {}
        allp = np.concatenate(spans)
        roi = (
            int(math.floor(allp[:, 0].min())) - 2,
            int(math.floor(allp[:, 1].min())) - 2,
            int(math.ceil(allp[:, 0].max())) + 3,
            int(math.ceil(allp[:, 1].max())) + 3,
        )
        img, ox, oy = canvas(roi)
        off = np.array([16 * ox, 16 * oy], np.int32)
        pts_img = pts - off if ox or oy else pts
        discs_img, highs_img = discs, highs
        if discs is not None and (ox or oy):
            discs_img, highs_img = discs - off, highs - off
        # Draw order: far to near by each actor's centre / each tree's canopy centre.
        dist = np.concatenate(
            [
                np.einsum("ij,ij->i", centres - cam_pos, centres - cam_pos),
                np.einsum("ij,ij->i", tc, tc),
            ]
        )
        n_a = len(actors)
        starts = cast.starts
        # Each actor's label window (virtual px) and whether it lies in the seen area.
        vc = self.vcam
        Wv, Hv = vc.width_px, vc.height_px
        all_ok = np.ones(n_a, bool)
        if n_a:
            a_lo = np.floor(np.minimum.reduceat(lo, starts[:-1], axis=0)).astype(np.int64) - 1
            a_hi = np.ceil(np.maximum.reduceat(hi, starts[:-1], axis=0)).astype(np.int64) + 2
            all_ok = np.logical_and.reduceat(np.array(ok), starts[:-1])
        inside = (
            all_ok & (a_lo[:, 0] >= 0) & (a_lo[:, 1] >= 0) & (a_hi[:, 0] <= Wv) & (a_hi[:, 1] <= Hv)
            if n_a
            else all_ok
        )
        valid = self.lens.valid_v
        starts_l = starts.tolist()
        sil: dict[int, float] = {}
        windows: dict[int, tuple[int, int, int, int]] = {}
        fill, hull = cv2.fillConvexPoly, cv2.convexHull
        AA, L8 = cv2.LINE_AA, cv2.LINE_8
        for j in np.argsort(-dist, kind="stable").tolist():
            if j >= n_a:  # a tree: trunk, then canopy
                p = n_act + j - n_a
                faces = vis_faces[p]
                if faces:
                    if top_hidden[j - n_a]:  # the top lies inside the canopy: never seen
                        faces = [f for f in faces if f != 1]
                    pp, cc = pts_img[p], colours[p]
                    for f in faces:
                        fill(img, pp[f], cc[f], AA, 4)
                    fill(lab, hull(q8[p]), OCCLUDER_LABEL, L8, 4)
                i = j - n_a
                if can_draw[i]:
                    fill(img, discs_img[i], CANOPY_BGR, AA, 4)
                    fill(img, highs_img[i], HIGHLIGHT_BGR, AA, 4)
                    fill(lab, discs[i], OCCLUDER_LABEL, L8, 4)
                continue
            k = j
            actor = actors[k]
            label = min(k + 1, 254)
            back_p = starts_l[k] + actor.marker_part if actor.marker is not None else -1
            idx = list(range(starts_l[k], starts_l[k + 1]))
            if len(idx) > 1:
                idx.sort(key=lambda q: -depth[q])
            polys = []
            for p in idx:
                faces = vis_faces[p]
                if not faces:
                    continue
                pp, cc = pts_img[p], colours[p]
                for f in faces:
                    fill(img, pp[f], cc[f], AA, 4)
                    if f == _BACK and p == back_p:
                        self._draw_marker(img, actor, actor.marker_part, R_CN, t, off)
                outline = hull(q8[p])  # the union of a box's visible faces
                fill(lab, outline, label, L8, 4)
                polys.append(outline.reshape(-1, 2))
            if not polys or k >= 254:
                continue
            x0, y0 = a_lo[k].tolist()
            x1, y1 = a_hi[k].tolist()
            seen = bool(inside[k]) and (
                valid is None
                or bool(
                    valid[y0, x0]
                    and valid[y0, x1 - 1]
                    and valid[y1 - 1, x0]
                    and valid[y1 - 1, x1 - 1]
                )
            )
            if seen:
                sil[k] = float(np.count_nonzero(lab[y0:y1, x0:x1] == label))
                windows[k] = (x0, y0, x1, y1)
            else:
                sil[k] = silhouette_area(polys)
                windows[k] = (max(x0, 0), max(y0, 0), min(x1, Wv), min(y1, Hv))
        return sil, windows

    def _faces(
        self,
        corners: NDArray[np.float64],
        heading: NDArray[np.float64],
        bgr: NDArray[np.float64],
        cam_pos: NDArray[np.float64],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
    ):
        """Project boxes (P, 8, 3) turned by ``heading`` (P,) rad, coloured ``bgr`` (P, 3).

        Returns face polygons in virtual px ×16 (P, 6, 4, 2), the corners ×16 (P, 8, 2),
        each box's visible faces
        (lists; empty when the box is off the image), shaded colours as nested lists
        [P][6] of BGR, whether each box is wholly in front of the camera (list of P),
        each box's squared distance (list of P), and each box's projected extent lo, hi
        (P, 2) virtual px.
        """
        vc = self.vcam
        pc = corners @ R_CN.T + t
        z = pc[..., 2]
        ok = np.all(z > NEAR_M, axis=1)
        zs = np.maximum(z, NEAR_M)
        uv = np.empty(pc.shape[:2] + (2,))
        uv[..., 0] = vc.fx_px * pc[..., 0] / zs + vc.cx_px
        uv[..., 1] = vc.fy_px * pc[..., 1] / zs + vc.cy_px
        # OpenCV's polygon fill covers every pixel an edge touches (antialiased, about
        # 0.75 px beyond the true edge): shrink each box's projection by raster_edge_px about
        # its middle so the drawn area matches the geometric one (and the truth box).
        lo, hi = uv.min(axis=1), uv.max(axis=1)
        mid = 0.5 * (lo + hi)
        edge = self.cfg.raster_edge_px
        scale = np.maximum(0.0, 1.0 - 2 * edge / np.maximum(hi - lo, 1e-6))
        uv = mid[:, None] + (uv - mid[:, None]) * scale[:, None]
        q8 = np.round(uv * 16).astype(np.int32)
        pts = np.ascontiguousarray(q8[:, _FACES])
        # Outward normals: the box's canonical normals turned by its heading.
        ch, sh = np.cos(heading)[:, None], np.sin(heading)[:, None]
        bx, by, bz = _BASE_NORMALS.T
        nx, ny = ch * bx - sh * by, sh * bx + ch * by
        fcen = corners[:, _FACES].mean(axis=2) - cam_pos
        visible = nx * fcen[..., 0] + ny * fcen[..., 1] + bz * fcen[..., 2] < 0
        on_image = (
            (hi[:, 0] > -1)
            & (lo[:, 0] < vc.width_px + 1)
            & (hi[:, 1] > -1)
            & (lo[:, 1] < vc.height_px + 1)
        )
        visible &= (ok & on_image)[:, None]
        # Faces seen almost edge on cover less than MIN_FACE_PX2 (sub-pixel slivers): skip.
        x, y = pts[..., 0].astype(np.float64), pts[..., 1].astype(np.float64)
        area16 = 0.5 * np.abs(
            (x[..., 0] - x[..., 2]) * (y[..., 1] - y[..., 3])
            - (x[..., 1] - x[..., 3]) * (y[..., 0] - y[..., 2])
        )
        visible &= area16 >= MIN_FACE_PX2 * 256.0
        vis_faces = [_FACE_SETS[c] for c in (visible @ _FACE_BITS).tolist()]
        shade = 0.55 + 0.45 * np.maximum(0.0, -(nx * _LIGHT[0] + ny * _LIGHT[1] + bz * _LIGHT[2]))
        colours = np.minimum(255, bgr[:, None, :] * shade[..., None]).astype(np.int32).tolist()
        depth = np.sum((corners.mean(axis=1) - cam_pos) ** 2, axis=1).tolist()
        return pts, q8, vis_faces, colours, ok.tolist(), depth, lo, hi

    def _draw_marker(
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
        ch, sh = math.cos(actor.heading_rad), math.sin(actor.heading_rad)
        ned = np.stack(
            [
                actor.pos_ne_m[0] + ch * grid_b[:, 0] - sh * grid_b[:, 1],
                actor.pos_ne_m[1] + sh * grid_b[:, 0] + ch * grid_b[:, 1],
                -(actor.ground_m + grid_b[:, 2]),
            ],
            axis=1,
        )
        n += 2
        pc = ned @ R_CN.T + t
        if np.any(pc[:, 2] <= NEAR_M):
            return
        vc = self.vcam
        px = np.stack(
            [vc.fx_px * pc[:, 0] / pc[:, 2] + vc.cx_px, vc.fy_px * pc[:, 1] / pc[:, 2] + vc.cy_px],
            axis=1,
        ).reshape(n + 1, n + 1, 2)
        q = np.round(px * 16).astype(np.int32) - off
        cv2.fillConvexPoly(
            img,
            np.ascontiguousarray(q[[0, 0, -1, -1], [0, -1, -1, 0]]),
            (235, 235, 235),
            cv2.LINE_AA,
            4,
        )
        black = [
            np.array([q[i, j], q[i, j + 1], q[i + 1, j + 1], q[i + 1, j]])
            for i in range(1, n - 1)
            for j in range(1, n - 1)
            if not bits[i - 1, j - 1]
        ]
        for quad in black:
            cv2.fillConvexPoly(img, quad, (20, 20, 20), cv2.LINE_AA, 4)
