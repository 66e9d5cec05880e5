"""Each detector on small synthetic images whose answer is known exactly."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from chasecam.geometry import PinholeCamera
from chasecam.msgs import Frame
from chasecam.perception.colour import ColourBlobDetector, HsvRange, learn_hsv
from chasecam.perception.features import FeatureDetector
from chasecam.perception.fiducial import FiducialDetector, dictionary, marker_image
from chasecam.perception.roi import RoiSearch
from chasecam.perception.trackers import OpenCvTracker, ReseededTracker, make_tracker

GRASS = (50, 110, 60)


def _field(rng: np.random.Generator, w: int = 320, h: int = 240) -> np.ndarray:
    img = np.empty((h, w, 3), np.uint8)
    img[:] = GRASS
    noise = rng.normal(0, 3, img.shape)
    return np.clip(img + noise, 0, 255).astype(np.uint8)


def test_a_red_that_wraps_through_hue_zero_is_found_on_both_sides() -> None:
    img = _field(np.random.default_rng(0))
    img[50:60, 50:60] = (60, 20, 200)  # hue ~ 176 (red, below 180)
    img[150:160, 200:210] = (20, 60, 200)  # hue ~ 6 (red, above 0)
    ds = ColourBlobDetector(HsvRange(170, 10, 100, 255, 60, 255)).detect(Frame(0.0, img, 1))
    centres = sorted(tuple(d.centre_px) for d in ds.detections)
    assert np.allclose(centres, [(54.5, 54.5), (204.5, 154.5)], atol=0.01)


def test_the_colour_learnt_from_a_loose_box_is_the_shirt_not_the_grass() -> None:
    img = _field(np.random.default_rng(1))
    img[100:130, 100:120] = (200, 60, 30)  # a blue shirt, hue ~ 112
    r = learn_hsv(img, (92, 92, 36, 46))  # the box also holds grass all round
    assert r.h_lo < 112 < r.h_hi
    assert not (r.h_lo <= 63 <= r.h_hi)  # grass hue excluded
    with pytest.raises(ValueError, match="empty or outside"):
        learn_hsv(img, (400, 10, 20, 20))


def test_half_resolution_finds_the_same_blob_within_a_pixel() -> None:
    img = _field(np.random.default_rng(2))
    img[80:110, 140:156] = (40, 30, 200)
    full = ColourBlobDetector().detect(Frame(0.0, img, 1)).detections[0]
    half = ColourBlobDetector(scale=0.5).detect(Frame(0.0, img, 1)).detections[0]
    assert np.linalg.norm(full.centre_px - half.centre_px) < 1.0
    assert np.allclose(full.centre_px, [147.5, 94.5], atol=0.1)
    assert half.cov_px2[0, 0] > full.cov_px2[0, 0]  # the coarser grid is less certain


def test_roi_search_keeps_to_the_subject_when_a_bigger_look_alike_appears() -> None:
    img = _field(np.random.default_rng(3))
    img[100:120, 60:70] = (40, 30, 200)  # subject
    img[20:80, 250:290] = (40, 30, 200)  # larger look-alike far away
    plain = ColourBlobDetector()
    assert plain.detect(Frame(0.0, img, 1)).detections[0].centre_px[0] > 200
    roi = RoiSearch(ColourBlobDetector(), min_half_px=30)
    roi.predict(np.array([65.0, 110.0]), 20.0)
    ds = roi.detect(Frame(0.0, img, 1))
    assert np.allclose(ds.detections[0].centre_px, [64.5, 109.5], atol=0.1)
    assert roi.full_searches == 0 and roi.roi_hits == 1
    blank = _field(np.random.default_rng(4))  # subject gone: the whole frame is searched
    assert roi.detect(Frame(0.1, blank, 2)).detections == ()
    assert roi.full_searches == 1


def _marker_scene(
    dict_name: str, marker_id: int, dist_m: float, size_m: float
) -> tuple[np.ndarray, PinholeCamera, np.ndarray]:
    cam = PinholeCamera.from_hfov(640, 480, 70.0)
    img = np.full((480, 640, 3), 120, np.uint8)
    mk = marker_image(dict_name, marker_id, 120)
    cells = dictionary(dict_name).markerSize + 2
    side_px = cam.fx_px * size_m / dist_m * (cells + 2) / cells  # with the white border
    c = np.array([300.0, 260.0])
    dst = np.array([c + [-1, -1], c + [1, -1], c + [1, 1], c + [-1, 1]]) * 1.0
    dst = c + (dst - c) * side_px / 2
    S = mk.shape[0]
    Hm = cv2.getPerspectiveTransform(
        np.float32([[0, 0], [S, 0], [S, S], [0, S]]), dst.astype(np.float32)
    )
    warped = cv2.warpPerspective(mk, Hm, (640, 480), borderValue=120)
    img[:] = warped[:, :, None]
    return img, cam, c


@pytest.mark.parametrize("dict_name", ["4x4_50", "apriltag_36h11"])
def test_a_marker_gives_its_id_and_its_range(dict_name: str) -> None:
    img, cam, c = _marker_scene(dict_name, 7, 6.0, 0.36)
    det = FiducialDetector(dict_name, marker_size_m=0.36, camera=cam)
    ds = det.detect(Frame(0.0, img, 1))
    assert len(ds.detections) == 1
    d = ds.detections[0]
    marker_id, range_m, range_sigma_m = d.descriptor
    assert marker_id == 7
    assert range_m == pytest.approx(
        np.hypot(6.0, np.linalg.norm((c - [cam.cx_px, cam.cy_px]) / cam.fx_px * 6.0)), rel=0.05
    )
    assert 0 < range_sigma_m < 0.1 * range_m
    assert np.allclose(d.centre_px, c - 0.5, atol=1.0)


def test_a_marker_of_another_id_is_not_the_subject() -> None:
    img, cam, _ = _marker_scene("4x4_50", 3, 6.0, 0.36)
    assert FiducialDetector("4x4_50", ids=(7,)).detect(Frame(0.0, img, 1)).detections == ()
    assert len(FiducialDetector("4x4_50").detect(Frame(0.0, img, 1)).detections) == 1
    with pytest.raises(ValueError, match="unknown marker dictionary"):
        FiducialDetector("5x5_bogus")


def _textured(rng: np.random.Generator, w: int = 320, h: int = 240) -> np.ndarray:
    return cv2.GaussianBlur(rng.integers(0, 255, (h, w, 3)).astype(np.uint8), (3, 3), 0)


def test_orb_finds_the_template_where_it_moved() -> None:
    rng = np.random.default_rng(5)
    bg = _field(rng)
    patch = _textured(rng, 40, 60)
    a, b = bg.copy(), bg.copy()
    a[50:110, 60:100] = patch
    b[90:150, 180:220] = patch  # moved by (+120, +40)
    det = FeatureDetector("orb")
    assert det.set_template(a, (60, 50, 40, 60)) >= det.min_inliers
    ds = det.detect(Frame(0.0, b, 2))
    assert len(ds.detections) == 1
    assert np.allclose(ds.detections[0].centre_px, [200.0, 120.0], atol=1.5)
    assert FeatureDetector("orb").detect(Frame(0.0, b, 2)).detections == ()  # no template
    with pytest.raises(ValueError, match="'orb' or 'sift'"):
        FeatureDetector("surf")


@pytest.mark.parametrize("kind", ["mosse", "kcf", "csrt"])
def test_a_tracker_follows_a_moving_patch(kind: str) -> None:
    rng = np.random.default_rng(6)
    bg = _field(rng)
    patch = _textured(rng, 30, 30)
    trk = OpenCvTracker(kind, pad=2.0 if kind == "mosse" else 1.0, min_window_px=32)
    first = bg.copy()
    first[100:130, 100:130] = patch
    assert trk.seed(first, (100, 100, 30, 30))
    for k in range(1, 11):
        img = bg.copy()
        img[100 + k : 130 + k, 100 + 2 * k : 130 + 2 * k] = patch
        ds = trk.detect(Frame(0.1 * k, img, k))
        assert len(ds.detections) == 1, f"lost at frame {k}"
    assert np.allclose(ds.detections[0].centre_px, [135.0, 125.0], atol=2.0)
    with pytest.raises(ValueError, match="unknown tracker"):
        make_tracker("boosting-ish")


def test_a_lost_tracker_is_reseeded_by_the_colour_detector() -> None:
    rng = np.random.default_rng(7)
    img = _field(rng)
    img[100:120, 60:70] = (40, 30, 200)
    rt = ReseededTracker(OpenCvTracker("kcf"), ColourBlobDetector(), reseed_every=0)
    ds = rt.detect(Frame(0.0, img, 1))  # never seeded: the colour detector seeds it
    assert rt.reseeds == 1 and len(ds.detections) == 1
    assert np.allclose(ds.detections[0].centre_px, [65.0, 110.0], atol=1.0)
