"""OpenCV renderer of the gimbal camera's view, with ground truth for every frame.

Per frame, in the ideal *virtual* camera (see :mod:`.lens`):

1. Ground: a plane (flat, ski slope) by one homography of the tileable texture
   (``cv2.warpPerspective`` with wrap-around borders, at half resolution); a height map
   (hills) by marching rays on a coarse grid to the terrain and remapping the texture.
2. Sky: the region whose rays miss the ground plane, a clipped polygon.
3. Actors (boxes, back faces culled, Lambert-like shading, an optional fiducial on the
   back) and trees (trunk box, round canopy), far to near; each is drawn at once into a
   label image (actor k → k+1, occluders 255) for the visible fractions.
4. The lens: one remap to the real, distorted image; then exposure gain, motion blur and
   sensor noise (from a bank of pre-drawn noise images chosen by the passed RNG, so one
   seed gives byte-identical frames).

Truth: the true centre projected with the real lens (``PinholeCamera.project``, which is
OpenCV's model), the box of all body corners projected and clipped to the image, and the
visible fraction = label pixels seen / the actor's whole silhouette drawn alone.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.msgs.truth import PixelTruth
from chasecam.sim.config import CameraConfig, WorldConfig
from chasecam.sim.render.lens import Lens
from chasecam.sim.render.textures import TEXTURE_M_PER_PX, ground_texture
from chasecam.sim.world import Actor, Terrain, Tree

GROUND_SCALE = 2  # the planar ground is warped at 1/GROUND_SCALE resolution, then upsampled
HILL_GRID_PX = 24  # rays marched to the height map every this many pixels
NEAR_M = 0.05
SKY_BGR = (235, 205, 170)
TRUNK_BGR = (40, 60, 90)
CANOPY_BGR = (40, 110, 45)
OCCLUDER_LABEL = 255
# Faces of a box by corner index (corners: 0–3 bottom, 4–7 top; see bodies.box_corners).
_FACES = np.array(
    [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
)
_BACK = 5
_LIGHT = np.array([0.4, 0.3, -0.866])


def _clip_halfplane(poly: list[tuple[float, float]], a: float, b: float, c: float) -> list:
    """Sutherland–Hodgman: keep the part of ``poly`` where a·u + b·v + c ≤ 0."""
    out: list[tuple[float, float]] = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        fp, fq = a * p[0] + b * p[1] + c, a * q[0] + b * q[1] + c
        if fp <= 0:
            out.append(p)
        if (fp <= 0) != (fq <= 0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _box_normals(heading_rad: float) -> NDArray[np.float64]:
    """Outward normals (NED) of the six faces of a box turned by ``heading_rad``, (6, 3)."""
    ch, sh = math.cos(heading_rad), math.sin(heading_rad)
    fwd, right = [ch, sh, 0.0], [-sh, ch, 0.0]
    return np.array(
        [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [-right[0], -right[1], 0.0],
            fwd,
            right,
            [-fwd[0], -fwd[1], 0.0],
        ]
    )


_TRUNK_NORMALS = _box_normals(0.0)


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
        shape = (camera.height_px, camera.width_px, 3)
        sigma = self.cfg.noise_sigma
        # Signed noise as a (positive, negative) pair of uint8 images: two saturating adds.
        self._noise = []
        for _ in range(6 if sigma > 0 else 0):
            n = np.clip(np.round(rng.normal(0.0, sigma, shape)), -127, 127)
            self._noise.append(
                (np.maximum(n, 0).astype(np.uint8), np.maximum(-n, 0).astype(np.uint8))
            )
        Wv, Hv = self.vcam.width_px, self.vcam.height_px
        self._small = (max(1, Wv // GROUND_SCALE), max(1, Hv // GROUND_SCALE))
        self._G = self.terrain.plane_G(TEXTURE_M_PER_PX)
        gu = np.arange(0, Wv + HILL_GRID_PX, HILL_GRID_PX, dtype=float)
        gv = np.arange(0, Hv + HILL_GRID_PX, HILL_GRID_PX, dtype=float)
        uu, vv = np.meshgrid(gu, gv)
        self._grid_shape = uu.shape
        self._grid_rays_C = np.stack(
            [
                (uu.ravel() - self.vcam.cx_px) / self.vcam.fx_px,
                (vv.ravel() - self.vcam.cy_px) / self.vcam.fy_px,
                np.ones(uu.size),
            ],
            axis=1,
        )
        self._gain = 1.0
        self._gain_target = 1.0
        self._next_exposure_s = 0.0
        self._prev_R_NC: NDArray[np.float64] | None = None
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
        Wv, Hv = vc.width_px, vc.height_px
        R_CN = R_NC.T
        t = -R_CN @ cam_pos_ned_m
        img = self._ground(cam_pos_ned_m, R_NC, R_CN, t)
        lab = np.zeros((Hv, Wv), np.uint8)
        in_view = self._trees_in_view(trees or [], R_CN, t)
        # All boxes of all actors and tree trunks, projected in one batch.
        corners, normals, bgr = [], [], []
        parts_of: dict[int, NDArray[np.int64]] = {}
        n = 0
        for k, a in enumerate(actors):
            corners.append(a.corners_ned())
            normals.append(np.repeat(_box_normals(a.heading_rad)[None], len(a.parts), axis=0))
            bgr.extend(p.bgr for p in a.parts)
            parts_of[k] = np.arange(n, n + len(a.parts))
            n += len(a.parts)
        if in_view:
            corners.append(np.array([tr.trunk_corners_ned() for tr in in_view]))
            normals.append(np.repeat(_TRUNK_NORMALS[None], len(in_view), axis=0))
            bgr.extend([TRUNK_BGR] * len(in_view))
            for j in range(len(in_view)):
                parts_of[-1 - j] = np.array([n + j])
        items: list[tuple[float, int]] = [
            (float(np.sum((a.centre_ned_m() - cam_pos_ned_m) ** 2)), k)
            for k, a in enumerate(actors)
        ]
        items += [
            (float(np.sum((tr.canopy_centre_ned_m - cam_pos_ned_m) ** 2)), -1 - j)
            for j, tr in enumerate(in_view)
        ]
        items.sort(key=lambda it: -it[0])
        drawn: dict[int, list[NDArray[np.int32]]] = {}
        boxes: list[tuple[int, NDArray[np.float64]]] = []  # (item, virtual box) in draw order
        if corners:
            C = np.concatenate(corners)
            pts, visible, colours, ok, depth = self._faces(
                C, np.concatenate(normals), np.array(bgr, float), cam_pos_ned_m, R_CN, t
            )
            for _, k in items:
                idx = parts_of[k]
                if len(idx) > 1:
                    idx = idx[np.argsort(-depth[idx], kind="stable")]
                label = min(k + 1, 254) if k >= 0 else OCCLUDER_LABEL
                polys = self._draw_boxes(
                    img,
                    lab,
                    idx,
                    pts,
                    visible,
                    colours,
                    ok,
                    label,
                    actors[k] if k >= 0 else None,
                    R_CN,
                    t,
                )
                if k < 0:
                    circle = self._draw_canopy(img, lab, in_view[-1 - k], R_CN, t)
                    if circle is not None:
                        polys.append(circle)
                if k >= 0:
                    drawn[k] = polys
                if polys:
                    allp = np.concatenate(polys) / 16.0
                    boxes.append((k, np.concatenate([allp.min(axis=0), allp.max(axis=0)])))
        out = self.lens.distort(img)
        self.last_labels = lab
        out = self._effects(out, R_NC, t_s)
        hist = cv2.calcHist([lab], [0], self.lens.valid_v, [256], [0, 256]).ravel()
        silhouettes = self._silhouettes(drawn, boxes, hist)
        truths = self._truths(actors, R_CN, t, hist, silhouettes)
        return out, truths

    def _silhouettes(
        self,
        drawn: dict[int, list[NDArray[np.int32]]],
        boxes: list[tuple[int, NDArray[np.float64]]],
        hist: NDArray[np.float32],
    ) -> dict[int, float]:
        """Whole-silhouette areas (virtual px²) of the drawn actors.

        An actor that no later-drawn (nearer) item overlaps and that lies inside the seen
        area is wholly visible: its label count is its silhouette. Only the others are
        drawn again alone.
        """
        vc = self.vcam
        out: dict[int, float] = {}
        for i, (k, b) in enumerate(boxes):
            if k < 0:
                continue
            inside = b[0] >= 0 and b[1] >= 0 and b[2] < vc.width_px - 1 and b[3] < vc.height_px - 1
            if inside and self.lens.valid_v is not None:
                v = self.lens.valid_v
                inside = bool(
                    v[int(b[1]), int(b[0])]
                    and v[int(b[1]), int(b[2])]
                    and v[int(b[3]), int(b[0])]
                    and v[int(b[3]), int(b[2])]
                )
            hidden = any(
                nb[0] < b[2] and nb[2] > b[0] and nb[1] < b[3] and nb[3] > b[1]
                for _, nb in boxes[i + 1 :]
            )
            if inside and not hidden and k < 254:
                out[k] = float(hist[k + 1])
            else:
                out[k] = self._silhouette_area(drawn[k])
        return out

    def _ground(
        self,
        cam_pos: NDArray[np.float64],
        R_NC: NDArray[np.float64],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
    ) -> NDArray[np.uint8]:
        vc = self.vcam
        Wv, Hv = vc.width_px, vc.height_px
        K = vc.K
        if self.terrain.is_planar:
            P = K @ np.column_stack([R_CN, t])
            Hg = P @ self._G
            sw, sh = self._small
            S = np.diag([sw / Wv, sh / Hv, 1.0])
            if abs(np.linalg.det(Hg)) > 1e-12:
                small = cv2.warpPerspective(
                    self.texture,
                    S @ Hg,
                    (sw, sh),
                    flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_WRAP,
                )
                img = cv2.resize(small, (Wv, Hv), interpolation=cv2.INTER_LINEAR)
            else:
                img = np.empty((Hv, Wv, 3), np.uint8)
                img[:] = SKY_BGR
            n_down = self.terrain.plane_normal_down()
        else:
            img = self._heightfield(cam_pos, R_NC)
            n_down = np.array([0.0, 0.0, 1.0])
        row = n_down @ R_NC @ np.linalg.inv(K)
        a, b, c = float(row[0]), float(row[1]), float(row[2]) + 1e-3
        sky = _clip_halfplane([(0, 0), (Wv, 0), (Wv, Hv), (0, Hv)], a, b, c)
        if len(sky) >= 3:
            cv2.fillPoly(img, [np.round(np.array(sky)).astype(np.int32)], SKY_BGR)
        return img

    def _heightfield(
        self, cam_pos: NDArray[np.float64], R_NC: NDArray[np.float64]
    ) -> NDArray[np.uint8]:
        """Texture the height map: march grid rays to the first ground crossing, bisect."""
        d = self._grid_rays_C @ R_NC.T
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        ts = np.geomspace(1.0, 1500.0, 28)
        P = cam_pos[None, None, :] + ts[None, :, None] * d[:, None, :]
        below = P[..., 2] > -self.terrain.height_m(P[..., 0], P[..., 1])
        hit = below.any(axis=1)
        first = np.where(hit, np.argmax(below, axis=1), len(ts) - 1)
        hi = ts[first]
        lo = np.where(first > 0, ts[np.maximum(first - 1, 0)], 0.0)
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            pm = cam_pos[None, :] + mid[:, None] * d
            under = pm[:, 2] > -self.terrain.height_m(pm[:, 0], pm[:, 1])
            hi = np.where(under, mid, hi)
            lo = np.where(under, lo, mid)
        g = cam_pos[None, :] + hi[:, None] * d
        s = TEXTURE_M_PER_PX
        gh, gw = self._grid_shape
        mu = (g[:, 1] / s).reshape(gh, gw).astype(np.float32)
        mv = (-g[:, 0] / s).reshape(gh, gw).astype(np.float32)
        vc = self.vcam
        # Grid node j sits at pixel j·HILL_GRID_PX; resize maps node centres to pixels.
        W_full, H_full = (gw - 1) * HILL_GRID_PX, (gh - 1) * HILL_GRID_PX
        mu = cv2.resize(mu, (W_full + 1, H_full + 1), interpolation=cv2.INTER_LINEAR)
        mv = cv2.resize(mv, (W_full + 1, H_full + 1), interpolation=cv2.INTER_LINEAR)
        mu, mv = mu[: vc.height_px, : vc.width_px], mv[: vc.height_px, : vc.width_px]
        return cv2.remap(
            self.texture,
            np.ascontiguousarray(mu),
            np.ascontiguousarray(mv),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_WRAP,
        )

    # --- objects ------------------------------------------------------------------------

    def _faces(
        self,
        corners: NDArray[np.float64],
        normals: NDArray[np.float64],
        bgr: NDArray[np.float64],
        cam_pos: NDArray[np.float64],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
    ):
        """Project boxes (P, 8, 3) with outward face normals (P, 6, 3) and colours (P, 3).

        Returns face polygons in virtual px ×16 (P, 6, 4, 2), face visibility (P, 6),
        shaded colours as nested lists [P][6] of BGR, whether each box is wholly in front
        of the camera (P,), and each box's squared distance (P,).
        """
        vc = self.vcam
        pc = corners @ R_CN.T + t
        z = pc[..., 2]
        ok = np.all(z > NEAR_M, axis=1)
        zs = np.maximum(z, NEAR_M)
        uv = np.stack(
            [vc.fx_px * pc[..., 0] / zs + vc.cx_px, vc.fy_px * pc[..., 1] / zs + vc.cy_px], axis=-1
        )
        # OpenCV's polygon fill covers every pixel an edge touches (antialiased, about
        # 0.75 px beyond the true edge): shrink each box's projection by raster_edge_px about
        # its middle so the drawn area matches the geometric one (and the truth box).
        lo, hi = uv.min(axis=1, keepdims=True), uv.max(axis=1, keepdims=True)
        mid = 0.5 * (lo + hi)
        edge = self.cfg.raster_edge_px
        scale = np.maximum(0.0, 1.0 - 2 * edge / np.maximum(hi - lo, 1e-6))
        uv = mid + (uv - mid) * scale
        pts = np.ascontiguousarray(np.round(uv * 16).astype(np.int32)[:, _FACES])
        fcen = corners[:, _FACES].mean(axis=2)
        visible = np.einsum("pfi,pfi->pf", normals, cam_pos - fcen) > 0
        shade = 0.55 + 0.45 * np.maximum(0.0, -normals @ _LIGHT)
        colours = np.minimum(255, bgr[:, None, :] * shade[..., None]).astype(np.int32).tolist()
        depth = np.sum((corners.mean(axis=1) - cam_pos) ** 2, axis=1)
        return pts, visible, colours, ok, depth

    def _draw_boxes(
        self,
        img: NDArray[np.uint8],
        lab: NDArray[np.uint8],
        idx: NDArray[np.int64],
        pts: NDArray[np.int32],
        visible: NDArray[np.bool_],
        colours: list,
        ok: NDArray[np.bool_],
        label: int,
        actor: Actor | None = None,
        R_CN: NDArray[np.float64] | None = None,
        t: NDArray[np.float64] | None = None,
    ) -> list[NDArray[np.int32]]:
        """Draw boxes ``idx`` (far to near); returns the drawn face polygons (px ×16)."""
        drawn = []
        base = int(idx.min()) if len(idx) else 0
        for p in idx:
            if not ok[p]:
                continue
            for k in np.flatnonzero(visible[p]):
                cv2.fillConvexPoly(img, pts[p, k], colours[p][k], cv2.LINE_AA, 4)
                cv2.fillConvexPoly(lab, pts[p, k], label, cv2.LINE_8, 4)
                drawn.append(pts[p, k])
                if (
                    k == _BACK
                    and actor is not None
                    and actor.marker is not None
                    and p - base == actor.marker_part
                    and R_CN is not None
                    and t is not None
                ):
                    self._draw_marker(img, actor, actor.marker_part, R_CN, t)
        return drawn

    def _draw_marker(
        self,
        img: NDArray[np.uint8],
        actor: Actor,
        p: int,
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
    ) -> None:
        """The fiducial on the back face of part ``p``, cell by cell (white quiet zone)."""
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
        q = np.round(px * 16).astype(np.int32)
        cv2.fillConvexPoly(
            img,
            np.ascontiguousarray(q[[0, 0, -1, -1], [0, -1, -1, 0]]),
            (235, 235, 235),
            cv2.LINE_AA,
            4,
        )
        for i in range(1, n - 1):
            for j in range(1, n - 1):
                if not bits[i - 1, j - 1]:
                    quad = np.array([q[i, j], q[i, j + 1], q[i + 1, j + 1], q[i + 1, j]])
                    cv2.fillConvexPoly(img, quad, (20, 20, 20), cv2.LINE_AA, 4)

    @staticmethod
    def _silhouette_area(polys: list[NDArray[np.int32]]) -> float:
        """Area of the union of fixed-point (×16) polygons, drawn alone in a small buffer."""
        if not polys:
            return 0.0
        allp = np.concatenate(polys)
        x0, y0 = allp.min(axis=0) // 16 - 1
        x1, y1 = allp.max(axis=0) // 16 + 2
        w, h = int(x1 - x0), int(y1 - y0)
        f = max(1.0, math.sqrt(w * h / 65536.0))  # large silhouettes are counted scaled down
        buf = np.zeros((int(h / f) + 2, int(w / f) + 2), np.uint8)
        off = np.array([x0, y0]) * 16
        for p in polys:
            q = np.round((p - off) / f).astype(np.int32)
            cv2.fillConvexPoly(buf, q, 1, cv2.LINE_8, 4)
        return float(cv2.countNonZero(buf)) * f * f

    def _trees_in_view(
        self, trees: list[Tree], R_CN: NDArray[np.float64], t: NDArray[np.float64]
    ) -> list[Tree]:
        if not trees:
            return []
        c = np.array([tr.canopy_centre_ned_m for tr in trees]) @ R_CN.T + t
        r = np.array([tr.height_m for tr in trees])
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
        keep |= np.linalg.norm(c, axis=1) < 2 * r  # near trees: let the drawing clip them
        return [tr for tr, k in zip(trees, keep, strict=True) if k]

    def _draw_canopy(
        self,
        img: NDArray[np.uint8],
        lab: NDArray[np.uint8],
        tree: Tree,
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
    ) -> NDArray[np.int32] | None:
        """The round canopy: a shaded disc (the sphere's outline) with a highlight.

        Returns the disc's bounding square (px ×16, 4×2) or None if not drawn.
        """
        c = R_CN @ tree.canopy_centre_ned_m + t
        r = tree.canopy_radius_m
        if c[2] <= r + NEAR_M:
            return None
        vc = self.vcam
        u, v = vc.fx_px * c[0] / c[2] + vc.cx_px, vc.fy_px * c[1] / c[2] + vc.cy_px
        rad = max(0.5, vc.fx_px * r / math.sqrt(c[2] ** 2 - r * r) - self.cfg.raster_edge_px)
        centre = (int(round(u * 16)), int(round(v * 16)))
        cv2.circle(img, centre, int(round(rad * 16)), CANOPY_BGR, -1, cv2.LINE_AA, 4)
        lit = R_CN @ (-_LIGHT)
        hl = (int(round((u + 0.3 * rad * lit[0]) * 16)), int(round((v + 0.3 * rad * lit[1]) * 16)))
        cv2.circle(img, hl, int(round(0.55 * rad * 16)), (60, 150, 70), -1, cv2.LINE_AA, 4)
        cv2.circle(lab, centre, int(round(rad * 16)), OCCLUDER_LABEL, -1, cv2.LINE_8, 4)
        r16 = int(round(rad * 16))
        cx, cy = centre
        return np.array(
            [
                [cx - r16, cy - r16],
                [cx + r16, cy - r16],
                [cx + r16, cy + r16],
                [cx - r16, cy + r16],
            ],
            np.int32,
        )

    # --- camera effects and truth -------------------------------------------------------

    def _effects(
        self, img: NDArray[np.uint8], R_NC: NDArray[np.float64], t_s: float
    ) -> NDArray[np.uint8]:
        c = self.cfg
        if c.exposure_change > 0:
            if t_s >= self._next_exposure_s:
                self._next_exposure_s = t_s + float(self.rng.exponential(c.exposure_interval_s))
                self._gain_target = 1.0 + c.exposure_change * float(self.rng.uniform(-1, 1))
            self._gain += (self._gain_target - self._gain) * min(1.0, 1.0 / (0.5 * c.fps))
            img = cv2.convertScaleAbs(img, alpha=self._gain)
        if c.motion_blur and self._prev_R_NC is not None:
            cam = self.camera
            ray = R_NC.T @ self._prev_R_NC @ np.array([0.0, 0.0, 1.0])
            if ray[2] > 0.1:
                du = cam.fx_px * ray[0] / ray[2]
                dv = cam.fy_px * ray[1] / ray[2]
                frac = c.exposure_s * c.fps
                length = math.hypot(du, dv) * frac
                if length > 0.7:
                    n = min(31, int(math.ceil(length)) | 1)
                    kern = np.zeros((n, n), np.float32)
                    m = n // 2
                    ang = math.atan2(dv, du)
                    cv2.line(
                        kern,
                        (int(round(m - m * math.cos(ang))), int(round(m - m * math.sin(ang)))),
                        (int(round(m + m * math.cos(ang))), int(round(m + m * math.sin(ang)))),
                        1.0,
                        1,
                    )
                    img = cv2.filter2D(img, -1, kern / kern.sum())
        self._prev_R_NC = R_NC.copy()
        if self._noise:
            pos, neg = self._noise[int(self.rng.integers(len(self._noise)))]
            img = cv2.subtract(cv2.add(img, pos), neg)
        return img

    def _truths(
        self,
        actors: list[Actor],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
        hist: NDArray[np.float32],
        silhouettes: dict[int, float],
    ) -> tuple[PixelTruth, ...]:
        """Per-actor truth: centre and box through the real lens, visible fraction."""
        if not actors:
            return ()
        cam = self.camera
        W, H = cam.width_px, cam.height_px
        centres = np.array([a.centre_ned_m() for a in actors]) @ R_CN.T + t
        cpx, front = cam.project(centres)
        inimg = front & cam.in_image(cpx)
        corners = [a.corners_ned().reshape(-1, 3) for a in actors]
        counts = [len(c) for c in corners]
        cc = np.concatenate(corners) @ R_CN.T + t
        kpx, _ = cam.project(cc)
        out = []
        start = 0
        for k, a in enumerate(actors):
            sl = slice(start, start + counts[k])
            start += counts[k]
            box = np.zeros(4)
            if np.all(cc[sl, 2] > NEAR_M):
                x0, y0 = np.clip(kpx[sl].min(axis=0), 0, [W, H])
                x1, y1 = np.clip(kpx[sl].max(axis=0), 0, [W, H])
                if x1 > x0 and y1 > y0:
                    box = np.array([x0, y0, x1 - x0, y1 - y0])
            vis = 0.0
            sil = silhouettes.get(k, 0.0)
            if sil > 0 and box[2] > 0 and k < 254:
                vis = min(1.0, float(hist[k + 1]) / sil)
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
