"""OpenCV renderer of the gimbal camera's view, with ground truth for every frame.

Ground: a tileable grass texture mapped onto the plane z = 0 by one homography
(``cv2.warpPerspective`` with wrap-around borders, so the field never ends). Sky: the
image region whose rays do not point down, filled as a clipped polygon. Actors: boxes
drawn far to near with back faces culled and Lambert-like shading. Sensor noise comes
from a bank of pre-drawn noise images chosen by the passed RNG, so the same seed gives
byte-identical frames.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import PinholeCamera
from chasecam.msgs.truth import PixelTruth
from chasecam.sim.world import Walker

TEXTURE_PX = 512
TEXTURE_M_PER_PX = 0.2
GROUND_SCALE = 2  # the ground is warped at 1/GROUND_SCALE resolution, then upsampled
SKY_BGR = (235, 205, 170)
_FACES = ((0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))
_LIGHT = np.array([0.4, 0.3, -0.866])


def grass_texture(rng: np.random.Generator, size: int = TEXTURE_PX) -> NDArray[np.uint8]:
    """A tileable grass texture (BGR), made by filtering noise periodically in Fourier space."""
    noise = rng.standard_normal((size, size))
    f = np.fft.fftfreq(size)
    rad = np.sqrt(f[:, None] ** 2 + f[None, :] ** 2)
    fine = np.real(np.fft.ifft2(np.fft.fft2(noise) * np.exp(-((rad / 0.08) ** 2))))
    coarse = np.real(np.fft.ifft2(np.fft.fft2(noise) * np.exp(-((rad / 0.008) ** 2))))
    fine /= fine.std() + 1e-12
    coarse /= coarse.std() + 1e-12
    g = 110 + 14 * fine + 18 * coarse
    tex = np.stack([0.45 * g, g, 0.55 * g], axis=2)
    return np.clip(tex, 0, 255).astype(np.uint8)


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


class Renderer:
    """Renders frames of a world from a camera pose.

    Parameters
    ----------
    camera : PinholeCamera
        Intrinsics (distortion is not rendered in this version).
    rng : numpy.random.Generator
        Source of the ground texture and sensor noise.
    noise_sigma : float
        Sensor noise standard deviation, grey levels.
    """

    def __init__(self, camera: PinholeCamera, rng: np.random.Generator, noise_sigma: float) -> None:
        self.camera = camera
        self.rng = rng
        self.texture = grass_texture(rng)
        shape = (camera.height_px, camera.width_px, 3)
        # Signed noise as a (positive, negative) pair of uint8 images: two saturating adds.
        self._noise = []
        for _ in range(6 if noise_sigma > 0 else 0):
            n = np.clip(np.round(rng.normal(0.0, noise_sigma, shape)), -127, 127)
            self._noise.append(
                (np.maximum(n, 0).astype(np.uint8), np.maximum(-n, 0).astype(np.uint8))
            )
        self._small = (
            max(1, camera.width_px // GROUND_SCALE),
            max(1, camera.height_px // GROUND_SCALE),
        )
        s = TEXTURE_M_PER_PX
        # Texture pixel (u, v) -> ground (n, e): n = -v·s, e = u·s (north up in the texture).
        self._T = np.array([[0.0, -s, 0.0], [s, 0.0, 0.0], [0.0, 0.0, 1.0]])

    def render(
        self, cam_pos_ned_m: NDArray[np.float64], R_NC: NDArray[np.float64], actors: list[Walker]
    ) -> tuple[NDArray[np.uint8], tuple[PixelTruth, ...]]:
        """Render one frame and its per-actor ground truth.

        Parameters
        ----------
        cam_pos_ned_m : ndarray, shape (3,)
            Camera centre in NED, m (above the ground: z < 0).
        R_NC : ndarray, shape (3, 3)
            Camera→NED rotation.
        actors : list of Walker
            Actors to draw.
        """
        cam = self.camera
        W, H = cam.width_px, cam.height_px
        R_CN = R_NC.T
        t = -R_CN @ cam_pos_ned_m
        K = cam.K
        Hg = K @ np.column_stack([R_CN[:, 0], R_CN[:, 1], t]) @ self._T
        sw, sh = self._small
        S = np.diag([sw / W, sh / H, 1.0])
        if abs(np.linalg.det(Hg)) > 1e-12:
            small = cv2.warpPerspective(
                self.texture, S @ Hg, (sw, sh), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP
            )
            img = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
        else:
            img = np.empty((H, W, 3), np.uint8)
            img[:] = SKY_BGR
        # Sky: pixels whose ray has a non-positive down component.
        row = R_NC[2, :] @ np.linalg.inv(K)
        a, b, c = float(row[0]), float(row[1]), float(row[2]) + 1e-3
        sky = _clip_halfplane([(0, 0), (W, 0), (W, H), (0, H)], a, b, c)
        if len(sky) >= 3:
            cv2.fillPoly(img, [np.round(np.array(sky)).astype(np.int32)], SKY_BGR)
        truths = []
        order = sorted(
            actors, key=lambda w: -float(np.sum((w.truth().centre_ned_m - cam_pos_ned_m) ** 2))
        )
        for actor in order:
            self._draw_actor(img, actor, cam_pos_ned_m, R_CN, t)
        for actor in actors:
            truths.append(self._truth(actor, R_CN, t))
        if self._noise:
            pos, neg = self._noise[int(self.rng.integers(len(self._noise)))]
            img = cv2.subtract(cv2.add(img, pos), neg)
        return img, tuple(truths)

    def _draw_actor(
        self,
        img: NDArray[np.uint8],
        actor: Walker,
        cam_pos: NDArray[np.float64],
        R_CN: NDArray[np.float64],
        t: NDArray[np.float64],
    ) -> None:
        faces = np.array(_FACES)
        for part in actor.parts:
            corners = actor.corners_ned(part)
            pc = corners @ R_CN.T + t
            if np.any(pc[:, 2] < 0.05):
                continue  # behind or touching the camera plane: skip the part
            px, _ = self.camera.project(pc)
            fc = corners[faces]  # (6, 4, 3)
            fcen = fc.mean(axis=1)
            normal = np.cross(fc[:, 1] - fc[:, 0], fc[:, 2] - fc[:, 0])
            outward = np.sign(np.einsum("ij,ij->i", normal, fcen - corners.mean(axis=0)))
            normal *= outward[:, None]
            visible = np.einsum("ij,ij->i", normal, cam_pos - fcen) > 0
            nn = normal / (np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12)
            shade = 0.55 + 0.45 * np.maximum(0.0, -nn @ _LIGHT)
            pts = np.round(px[faces] * 16).astype(np.int32)
            for k in np.flatnonzero(visible):
                colour = tuple(int(min(255, ch * shade[k])) for ch in part.bgr)
                cv2.fillConvexPoly(img, pts[k], colour, lineType=cv2.LINE_AA, shift=4)

    def _truth(
        self, actor: Walker, R_CN: NDArray[np.float64], t: NDArray[np.float64]
    ) -> PixelTruth:
        cam = self.camera
        tr = actor.truth()
        pc = R_CN @ tr.centre_ned_m + t
        px, front = cam.project(pc[None, :])
        centre = px[0] if front[0] else np.array([math.nan, math.nan])
        in_img = bool(front[0] and cam.in_image(px)[0])
        corners = np.concatenate([actor.corners_ned(p) for p in actor.parts])
        cc = corners @ R_CN.T + t
        box = np.zeros(4)
        if np.all(cc[:, 2] > 0.05):
            cpx, _ = cam.project(cc)
            x0, y0 = np.clip(cpx.min(axis=0), 0, [cam.width_px, cam.height_px])
            x1, y1 = np.clip(cpx.max(axis=0), 0, [cam.width_px, cam.height_px])
            if x1 > x0 and y1 > y0:
                box = np.array([x0, y0, x1 - x0, y1 - y0])
        return PixelTruth(actor.actor_id, actor.cfg.is_subject, centre, bool(front[0]), in_img, box)
