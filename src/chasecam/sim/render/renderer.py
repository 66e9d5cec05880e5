"""OpenCV renderer of the gimbal camera's view, with ground truth for every frame.

Per frame, in the ideal *virtual* camera (see :mod:`.lens`):

1. Ground and sky (:mod:`.ground`): the plane by homographies of the padded texture,
   the height map by ray-marched maps, mip level by depth band, at half resolution.
2. Actors (boxes, back faces culled, Lambert-like shading, an optional fiducial on the
   back) and trees (trunk box, round canopy): every box of every actor and tree in view
   posed, projected, culled and shaded in one compiled pass (:mod:`.scene`, the loops in
   :mod:`.kernels`), then drawn
   far to near (:mod:`.draw`), one ``cv2.fillConvexPoly`` a face, each object also into a
   label image (actor k → k+1; occluders 255 where they can hide an actor drawn before
   them) for the visible fractions.
3. The lens: none for an ideal lens. Otherwise, for a plane, the ground remapped at half
   resolution straight into the real image, and the objects drawn into a full-resolution
   block of the virtual image round them and only that block remapped over it (or, for
   objects spread wide, the whole virtual image and one fixed-point remap); for a height
   map, its rays are cast through the lens straight into the real image's half-resolution
   grid (no virtual ground at all), and the objects' block, its ground taken back from the
   real image, is pasted through the lens where the objects are (their label mask, grown
   by a pixel for the antialiasing). Then exposure gain, motion blur and sensor noise
   (:mod:`.effects`: a bank of pre-drawn noise images chosen by the passed RNG, so one
   seed gives byte-identical frames).

Truth (:mod:`.truth`): the true centre projected with the real lens
(``PinholeCamera.project``, which is OpenCV's model), the box of all body corners
projected and clipped to the image, and the visible fraction = label pixels seen / the
actor's whole silhouette (its label count when drawn, nothing nearer drawn yet).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.msgs.truth import PixelTruth
from chasecam.sim.config import CameraConfig, WorldConfig
from chasecam.sim.render.draw import FaceLists, draw_actor, draw_tree
from chasecam.sim.render.effects import Effects
from chasecam.sim.render.ground import GROUND_SCALE, SKY_BGR, Ground
from chasecam.sim.render.lens import Lens
from chasecam.sim.render.scene import (
    _LIGHT,
    NEAR_M,
    TRUNK_BGR,
    Scene,
    _ActorArrays,
    _box_normals,
)
from chasecam.sim.render.textures import ground_texture
from chasecam.sim.render.truth import silhouette_area, truths
from chasecam.sim.world import Actor, Terrain, Tree

__all__ = ["SKY_BGR", "Renderer", "_LIGHT", "_box_normals"]

BLOCK_MAX_SHARE = 0.5  # objects spread over more of the virtual image: draw it whole
_DILATE = np.ones((3, 3), np.uint8)  # the pasted objects' mask grown by their antialiasing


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
        # A height map seen through a distorted lens is cast straight into the real image.
        self._real_ground = not self.lens.identity and not self.terrain.is_planar
        if self._real_ground:
            self.ground.use_real_camera(camera)
        self.scene = Scene(self.vcam, cfg)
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
        elif self._real_ground:  # the height map straight into the real image
            cam = self.camera
            img = cv2.resize(
                self.ground.draw_small_real(cam_pos_ned_m, R_NC),
                (cam.width_px, cam.height_px),
                interpolation=cv2.INTER_LINEAR,
            )

            def canvas(roi: tuple[int, int, int, int]) -> tuple[NDArray[np.uint8], int, int]:
                drawn["block"] = self.lens.virtual_block(img, roi)
                return drawn["block"]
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
        elif self._real_ground:
            out = img
            if "block" in drawn:  # only the objects' pixels (and 1 px round them) pasted
                blk, ox, oy = drawn["block"]
                bh, bw = blk.shape[:2]
                m = cv2.compare(lab[oy : oy + bh, ox : ox + bw], 0, cv2.CMP_GT)
                m = cv2.dilate(m, _DILATE)
                self.lens.paste_block(out, blk, ox, oy, m)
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

    def _distort_small(
        self,
        small: NDArray[np.uint8],
        row: NDArray[np.float64],
        block: tuple[NDArray[np.uint8], int, int] | None,
    ) -> NDArray[np.uint8]:
        """The real image from the small ground (remapped at half resolution, upsampled),
        with the full-resolution block holding the objects remapped over it."""
        if self._lens_small is None:
            self._lens_small = self.lens.small_maps(self.ground._S, GROUND_SCALE)
        cam = self.camera
        W, H = cam.width_px, cam.height_px
        self.ground.sky_small(small, row)
        m1, m2 = self._lens_small
        out_small = cv2.remap(small, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        out = cv2.resize(out_small, (W, H), interpolation=cv2.INTER_LINEAR)
        if block is not None:
            self.lens.paste_block(out, *block)
        return out

    # --- objects ------------------------------------------------------------------------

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
        ta = self.scene.tree_arrays(trees)
        tv, tc = self.scene.trees_in_view(ta, R_CN, t)
        n_act = len(act_corners)
        n_t = len(tv)
        if not n_act and not n_t:
            return {}, {}
        if n_t:
            C = np.concatenate([act_corners, ta.trunks[tv]])
            heading = np.concatenate([act_heading, np.zeros(n_t)])
            bgr = np.concatenate([cast.bgr, np.broadcast_to(TRUNK_BGR, (n_t, 3))])
            top_hidden = np.concatenate([cast.top_hidden, ta.top_hidden[tv]])
        else:
            C, heading, bgr, top_hidden = act_corners, act_heading, cast.bgr, cast.top_hidden
        pts, q8, visible, colours, ok, depth, lo, hi = self.scene.faces(
            C, heading, bgr, cam_pos, R_CN, t, top_hidden
        )
        can_draw, discs, highs, dboxes = (
            self.scene.canopies(ta, tv, tc, R_CN) if n_t else ([], None, None, None)
        )
        drawable = visible.any(axis=1)
        if not drawable.any() and not any(can_draw):
            return {}, {}
        roi = (0, 0, self.vcam.width_px, self.vcam.height_px)
        if not self.lens.identity:  # what gets drawn spans this virtual window
            spans = [lo[drawable], hi[drawable]]
            if discs is not None:
                show = np.array(can_draw)
                spans += [dboxes[show, :2], dboxes[show, 2:]]
            allp = np.concatenate(spans)
            amin, amax = allp.min(axis=0).tolist(), allp.max(axis=0).tolist()
            roi = (
                math.floor(amin[0]) - 2,
                math.floor(amin[1]) - 2,
                math.ceil(amax[0]) + 3,
                math.ceil(amax[1]) + 3,
            )
        img, ox, oy = canvas(roi)
        off = np.array([16 * ox, 16 * oy], np.int32)
        moved = bool(ox or oy)
        fl = FaceLists(pts - off if moved else pts, visible, colours)
        discs_img, highs_img = discs, highs
        if discs is not None and moved:
            discs_img, highs_img = discs - off, highs - off
        # Draw order: far to near by each actor's centre / each tree's canopy centre.
        dc = centres - cam_pos
        dist = np.concatenate([np.einsum("ij,ij->i", dc, dc), np.einsum("ij,ij->i", tc, tc)])
        n_a = len(actors)
        starts_l = cast.starts.tolist()
        # Each actor's label window (virtual px) and whether it lies in the seen area.
        vc = self.vcam
        Wv, Hv = vc.width_px, vc.height_px
        if n_a:
            first = cast.starts[:-1]
            a_lo = np.floor(np.minimum.reduceat(lo, first, axis=0)).astype(np.int64) - 1
            a_hi = np.ceil(np.maximum.reduceat(hi, first, axis=0)).astype(np.int64) + 2
            inside = (
                np.logical_and.reduceat(ok, first)
                & (a_lo[:, 0] >= 0)
                & (a_lo[:, 1] >= 0)
                & (a_hi[:, 0] <= Wv)
                & (a_hi[:, 1] <= Hv)
            ).tolist()
            a_box = np.concatenate([a_lo, a_hi], axis=1).tolist()
        if n_t:  # each tree's image box, trunk and canopy, virtual px
            t_lo, t_hi = lo[n_act:] - 1, hi[n_act:] + 2
            if discs is not None:
                show = np.array(can_draw)[:, None]
                t_lo = np.where(show, np.minimum(t_lo, dboxes[:, :2]), t_lo)
                t_hi = np.where(show, np.maximum(t_hi, dboxes[:, 2:]), t_hi)
            t_box = np.concatenate([t_lo, t_hi], axis=1).tolist()
        valid = self.lens.valid_v
        sil: dict[int, float] = {}
        windows: dict[int, tuple[int, int, int, int]] = {}
        drawn_windows: list[tuple[int, int, int, int]] = []
        for j in np.argsort(-dist, kind="stable").tolist():
            if j >= n_a:  # a tree: trunk, then canopy
                i = j - n_a
                shown = can_draw[i]
                draw_tree(
                    img,
                    lab,
                    n_act + i,
                    fl,
                    q8,
                    discs_img[i] if shown else None,
                    highs_img[i] if shown else None,
                    discs[i] if shown else None,
                    t_box[i],
                    drawn_windows,
                )
                continue
            k = j
            actor = actors[k]
            idx = list(range(starts_l[k], starts_l[k + 1]))
            if len(idx) > 1:
                idx.sort(key=lambda q: -depth[q])
            marker = None
            if actor.marker is not None:

                def marker(actor=actor) -> None:
                    self.scene.draw_marker(img, actor, actor.marker_part, R_CN, t, off)

            label = min(k + 1, 254)
            mbox = starts_l[k] + actor.marker_part
            polys = draw_actor(img, lab, idx, fl, q8, label, mbox, marker)
            if not polys or k >= 254:
                continue
            x0, y0, x1, y1 = a_box[k]
            drawn_windows.append((x0, y0, x1, y1))
            seen = inside[k] and (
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
