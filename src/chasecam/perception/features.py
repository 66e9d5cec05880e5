"""Feature matching against a template of the subject: ORB (default) or SIFT.

The template is cut from the box the operator drew around the subject (or a detection's
box): its keypoints and descriptors are kept. Each frame's keypoints are matched to them
(k = 2 nearest neighbours, Lowe's ratio test), and a RANSAC homography maps the template
box into the frame. The detection's centre is the template box centre mapped through the
homography, its box the bounding box of the mapped corners, its score the inlier share.

Small subjects. A person seen from a drone is a few dozen pixels tall; ORB's default
31-px patches find nothing on that. The extractor uses 15-px patches and works on the
image magnified by ``upscale`` (2 by default), which is cheap inside the RoI window
(:class:`~chasecam.perception.roi.RoiSearch`) and affordable on a full frame.

Covariance. The mapped centre's error is that of a transform fitted to n inliers with
reprojection residual r: σ² = ``sigma_floor_px``² + r²·4/n (a least-squares mean of n
points), plus (``sigma_extent_frac`` × box side)² per axis for the template sliding along
a subject whose appearance changes (turning, refreshed templates), times
``sigma_scale``².

``refresh_inliers``: when a match has at least that many inliers, the template is
re-cut from the matched box, following the subject's slow change of appearance (turning,
scale). 0 keeps the first template.

SIFT costs ~5× ORB per frame and is meant to run at a reduced rate (every few frames,
with a tracker in between); see ``docs/perception.md``.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import Detection, DetectionSet, Frame


class FeatureDetector:
    """Template matcher with keypoint features.

    Parameters
    ----------
    kind : str
        ``"orb"`` (binary, Hamming distance) or ``"sift"`` (float, L2).
    ratio : float
        Lowe's ratio test threshold (best / second-best distance).
    min_inliers : int
        Fewest RANSAC inliers accepted as a match.
    ransac_px : float
        RANSAC reprojection threshold, full-resolution px.
    upscale : float
        Magnification before extraction (≥ 1).
    refresh_inliers : int
        Re-cut the template after a match with at least this many inliers (0: never).
    n_features : int
        Keypoints extracted per image.
    sigma_floor_px, sigma_scale, sigma_extent_frac : float
        Covariance model (see module docstring).
    upscale_max_px : int
        Images larger than this (px, longer side) are not magnified.
    channel : str
        Image the keypoints are found in: ``grey`` (luminance), ``lab-a`` (CIE Lab's
        red–green axis) or ``lab-ab`` (both colour-opponent axes): a red shirt on grass
        has almost no luminance contrast but a strong red–green one.
    model : str
        ``homography`` (8 DOF, RANSAC) or ``similarity`` (4 DOF: shift, scale, rotation;
        steadier with the few inliers a small subject gives).
    """

    def __init__(
        self,
        kind: str = "orb",
        ratio: float = 0.8,
        min_inliers: int = 6,
        ransac_px: float = 3.0,
        upscale: float = 2.0,
        refresh_inliers: int = 12,
        n_features: int = 500,
        sigma_floor_px: float = 1.0,
        sigma_scale: float = 1.0,
        upscale_max_px: int = 256,
        channel: str = "grey",
        model: str = "homography",
        sigma_extent_frac: float = 0.0,
    ) -> None:
        kind = kind.lower()
        if kind == "orb":
            self._fx = cv2.ORB_create(
                nfeatures=n_features,
                scaleFactor=1.2,
                nlevels=4,
                edgeThreshold=9,
                patchSize=15,
                fastThreshold=8,
            )
            self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
        elif kind == "sift":
            self._fx = cv2.SIFT_create(nfeatures=n_features, contrastThreshold=0.02)
            self._matcher = cv2.BFMatcher(cv2.NORM_L2)
        else:
            raise ValueError(f"FeatureDetector.kind must be 'orb' or 'sift', got {kind!r}")
        if upscale < 1.0:
            raise ValueError(f"FeatureDetector.upscale must be >= 1, got {upscale}")
        self.name = kind
        self.kind = kind
        self.ratio = ratio
        self.min_inliers = min_inliers
        self.ransac_px = ransac_px
        self.upscale = upscale
        self.upscale_max_px = upscale_max_px
        if channel not in ("grey", "lab-a", "lab-ab"):
            raise ValueError(
                f"FeatureDetector.channel must be grey, lab-a or lab-ab, got {channel!r}"
            )
        self.channel = channel
        if model not in ("homography", "similarity"):
            raise ValueError(
                f"FeatureDetector.model must be homography or similarity, got {model!r}"
            )
        self.model = model
        self.refresh_inliers = refresh_inliers
        self.sigma_floor_px = sigma_floor_px
        self.sigma_scale = sigma_scale
        self.sigma_extent_frac = sigma_extent_frac
        self.template_box: NDArray[np.float64] | None = None
        self._tkp: NDArray[np.float32] | None = None  # (N, 2) template keypoints, px
        self._tdesc: NDArray | None = None
        self._first: tuple | None = None  # the operator's template, to fall back on
        self._refreshing = False
        self.misses = 0
        self.revert_after = 5

    @property
    def has_template(self) -> bool:
        """Whether a usable template was captured."""
        return self._tdesc is not None and len(self._tdesc) >= self.min_inliers

    def _extract(
        self, image: NDArray[np.uint8], mask: NDArray[np.uint8] | None = None
    ) -> tuple[NDArray[np.float32], NDArray | None]:
        grey = self._grey(image)
        # Magnify small images (templates, RoI windows) only: a whole frame at 2x costs 4x.
        s = self.upscale if max(grey.shape) <= self.upscale_max_px else 1.0
        if s != 1.0:
            grey = cv2.resize(grey, None, fx=s, fy=s, interpolation=cv2.INTER_LINEAR)
            if mask is not None:
                mask = cv2.resize(
                    mask, (grey.shape[1], grey.shape[0]), interpolation=cv2.INTER_NEAREST
                )
        kps, desc = self._fx.detectAndCompute(grey, mask)
        pts = np.array([k.pt for k in kps], np.float32).reshape(-1, 2)
        return (pts + 0.5) / s - 0.5, desc

    def _grey(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        if self.channel == "grey":
            return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        lab = cv2.cvtColor(image, cv2.COLOR_BGR2LAB)
        if self.channel == "lab-a":
            return lab[:, :, 1].copy()
        # "lab-ab": red-green and blue-yellow opponents summed with contrast stretched
        a = lab[:, :, 1].astype(np.int16) - 128
        b = lab[:, :, 2].astype(np.int16) - 128
        return np.clip(128 + 2 * a - b, 0, 255).astype(np.uint8)

    def set_template(
        self, image: NDArray[np.uint8], box_xywh_px: NDArray[np.float64] | tuple, margin_px: int = 8
    ) -> int:
        """Capture the template inside ``box_xywh_px`` of ``image``; returns keypoints kept.

        Raises
        ------
        ValueError
            If the box is empty or outside the image.
        """
        H, W = image.shape[:2]
        x, y, w, h = (float(v) for v in box_xywh_px)
        if w < 2 or h < 2 or x >= W or y >= H or x + w <= 0 or y + h <= 0:
            raise ValueError(
                f"FeatureDetector.set_template: box {(x, y, w, h)} is empty or "
                f"outside the {W}x{H} image"
            )
        x0, y0 = int(max(0, x - margin_px)), int(max(0, y - margin_px))
        x1, y1 = int(min(W, x + w + margin_px)), int(min(H, y + h + margin_px))
        crop = image[y0:y1, x0:x1]
        mask = np.zeros(crop.shape[:2], np.uint8)
        bx0, by0 = int(max(0, x - x0)), int(max(0, y - y0))
        mask[by0 : int(min(y1, y + h)) - y0, bx0 : int(min(x1, x + w)) - x0] = 255
        pts, desc = self._extract(crop, mask)
        self._tkp = pts + np.array([x0, y0], np.float32)
        self._tdesc = desc
        self.template_box = np.array([x, y, w, h], float)
        if not self._refreshing:
            self._first = (self._tkp, self._tdesc, self.template_box)
        self.misses = 0
        return 0 if desc is None else len(desc)

    def detect(self, frame: Frame) -> DetectionSet:
        """The template's match in ``frame`` (none, or one detection).

        After ``revert_after`` misses in a row the operator's original template comes
        back: a refreshed template that drifted onto the background is discarded.
        """
        ds = self._match(frame)
        if ds.detections:
            self.misses = 0
        else:
            self.misses += 1
            if self.misses >= self.revert_after and self._first is not None:
                self._tkp, self._tdesc, self.template_box = self._first
                self.misses = 0
        return ds

    def _match(self, frame: Frame) -> DetectionSet:
        img = frame.image
        H, W = img.shape[:2]
        empty = DetectionSet(frame.stamp_s, frame.seq, (), W, H)
        if not self.has_template:
            return empty
        pts, desc = self._extract(img)
        if desc is None or len(desc) < 2:
            return empty
        pairs = self._matcher.knnMatch(self._tdesc, desc, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance]
        if len(good) < self.min_inliers:
            return empty
        src = self._tkp[[m.queryIdx for m in good]]
        dst = pts[[m.trainIdx for m in good]]
        if self.model == "similarity":
            A, inl = cv2.estimateAffinePartial2D(
                src, dst, method=cv2.RANSAC, ransacReprojThreshold=self.ransac_px
            )
            Hm = None if A is None else np.vstack([A, [0.0, 0.0, 1.0]])
        else:
            Hm, inl = cv2.findHomography(src, dst, cv2.RANSAC, self.ransac_px)
        if Hm is None or inl is None or int(inl.sum()) < self.min_inliers:
            return empty
        n = int(inl.sum())
        x, y, w, h = self.template_box
        quad = cv2.perspectiveTransform(
            np.array(
                [[[x, y], [x + w, y], [x + w, y + h], [x, y + h], [x + w / 2, y + h / 2]]],
                np.float64,
            ),
            Hm,
        )[0]
        centre = quad[4]
        # The box keeps the template's shape, scaled (a rotated quad's bounding box would
        # grow at every template refresh).
        scale = float(np.sqrt(abs(np.linalg.det(Hm[:2, :2]))))
        bw, bh = w * scale, h * scale
        x0, y0 = centre[0] - bw / 2, centre[1] - bh / 2
        x1, y1 = x0 + bw, y0 + bh
        # Reject degenerate maps: flipped, collapsed or blown-up boxes are not the subject.
        area = bw * bh
        if not (0.25 * w * h <= area <= 4.0 * w * h) or not np.all(np.isfinite(quad)):
            return empty
        if self._first is not None:  # the subject's size changes slowly: not 2x off
            fw, fh = self._first[2][2:]
            if not 0.25 * fw * fh <= area <= 4.0 * fw * fh:
                return empty
        proj = cv2.perspectiveTransform(src[inl.ravel() > 0][None].astype(np.float64), Hm)[0]
        r2 = float(np.mean(np.sum((proj - dst[inl.ravel() > 0]) ** 2, axis=1)) / 2.0)
        fit = self.sigma_floor_px**2 + r2 * 4.0 / n
        var_u = self.sigma_scale**2 * (fit + (self.sigma_extent_frac * bw) ** 2)
        var_v = self.sigma_scale**2 * (fit + (self.sigma_extent_frac * bh) ** 2)
        det = Detection(
            stamp_s=frame.stamp_s,
            frame_seq=frame.seq,
            centre_px=centre,
            cov_px2=np.diag([var_u, var_v]),
            box_xywh_px=np.array([x0, y0, x1 - x0, y1 - y0]),
            score=n / (n + 10.0),
            detector=self.name,
            descriptor=np.zeros(0),
        )
        if self.refresh_inliers and n >= self.refresh_inliers:
            self._refresh(img, det.box_xywh_px)
        return DetectionSet(frame.stamp_s, frame.seq, (det,), W, H)

    def _refresh(self, image: NDArray[np.uint8], box: NDArray[np.float64]) -> None:
        keep = (self._tkp.copy(), self._tdesc, self.template_box.copy())
        self._refreshing = True
        try:
            if self.set_template(image, box) < self.min_inliers:
                self._tkp, self._tdesc, self.template_box = keep
        except ValueError:
            self._tkp, self._tdesc, self.template_box = keep
        finally:
            self._refreshing = False
