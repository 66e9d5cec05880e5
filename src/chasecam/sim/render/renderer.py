"""OpenCV renderer of the gimbal camera's view, with ground truth for every frame.

Per frame, in the ideal *virtual* camera (see :mod:`.lens`):

1. Ground and sky (:mod:`.ground`): the plane by homographies of the padded texture,
   the height map by ray-marched maps, mip level by depth band, at half resolution.
2. Actors (boxes, back faces culled, Lambert-like shading, an optional fiducial on the
   back) and trees (trunk box, round canopy): every box of every actor and tree in view
   posed, projected, culled and shaded in one vectorised pass (:mod:`.scene`), then drawn
   far to near by a tight loop of ``cv2.fillConvexPoly`` calls; each is drawn at once
   into a label image (actor k → k+1, occluders 255) for the visible fractions.
3. The lens: none for an ideal lens; otherwise the ground remapped at half resolution
   straight into the real image, and the objects drawn into a full-resolution block of the
   virtual image round them and only that block remapped over it (or, for objects spread
   wide, the whole virtual image and one fixed-point remap). Then exposure gain, motion
   blur and sensor noise (:mod:`.effects`: a bank of pre-drawn noise images chosen by the
   passed RNG, so one seed gives byte-identical frames).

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
from chasecam.sim.render.effects import Effects
from chasecam.sim.render.ground import GROUND_SCALE, SKY_BGR, Ground
from chasecam.sim.render.lens import Lens
from chasecam.sim.render.scene import (
    _BACK,
    _LIGHT,
    CANOPY_BGR,
    HIGHLIGHT_BGR,
    NEAR_M,
    OCCLUDER_LABEL,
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
        if not n_act and not len(tv):
            return {}, {}
        if len(tv):
            C = np.concatenate([act_corners, ta.trunks[tv]])
            heading = np.concatenate([act_heading, np.zeros(len(tv))])
            bgr = np.concatenate([cast.bgr, np.broadcast_to(TRUNK_BGR, (len(tv), 3))])
        else:
            C, heading, bgr = act_corners, act_heading, cast.bgr
        pts, q8, vis_faces, colours, ok, depth, lo, hi = self.scene.faces(
            C, heading, bgr, cam_pos, R_CN, t
        )
        top_hidden = ta.top_hidden[tv].tolist()
        can_draw, discs, highs = (
            self.scene.canopies(ta, tv, tc, R_CN) if len(tv) else ([], None, None)
        )
        # What gets drawn spans this virtual window: ask for the image to draw it in.
        drawable = np.array([bool(f) for f in vis_faces])
        spans = [np.concatenate([lo[drawable], hi[drawable]])] if drawable.any() else []
        if discs is not None:
            spans.append(np.concatenate([d for d in discs if d is not None]) / 16.0)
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
            discs_img = [None if d is None else d - off for d in discs]
            highs_img = [None if h is None else h - off for h in highs]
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
                        self.scene.draw_marker(img, actor, actor.marker_part, R_CN, t, off)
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
