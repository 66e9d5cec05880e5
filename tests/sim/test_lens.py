"""The rendered lens: distortion drawn by remap lands points where cv2.projectPoints does."""

import math

import cv2
import numpy as np
import pytest

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.schema import ConfigError
from chasecam.sim.config import ActorConfig, CameraConfig
from chasecam.sim.render import Lens, Renderer, camera_from_config, load_calibration
from chasecam.sim.world import World

BARREL = CameraConfig(hfov_deg=80, k1=-0.25, k2=0.08, p1=0.002, p2=-0.0015, k3=-0.01)
PINCUSHION = CameraConfig(hfov_deg=60, k1=0.15, k2=0.02)


def _blob_centroids(img: np.ndarray) -> np.ndarray:
    """Intensity-weighted centroids of the bright blobs, (N, 2) px."""
    n, lab = cv2.connectedComponents((img > 0).astype(np.uint8))
    out = []
    for k in range(1, n):
        ys, xs = np.nonzero(lab == k)
        w = img[ys, xs].astype(float)
        out.append([np.sum(w * xs) / w.sum(), np.sum(w * ys) / w.sum()])
    return np.array(out)


@pytest.mark.parametrize("cfg", [BARREL, PINCUSHION], ids=["barrel", "pincushion"])
def test_dots_drawn_in_the_virtual_camera_land_where_projectpoints_puts_them(cfg):
    cam = camera_from_config(cfg)
    lens = Lens(cam)
    rng = np.random.default_rng(4)
    # 3-D points spread over the whole distorted image, including its corners.
    uv = np.stack(
        [rng.uniform(15, cam.width_px - 15, 60), rng.uniform(15, cam.height_px - 15, 60)], axis=1
    )
    rays = cam.pixel_to_ray(uv)
    pts = rays * rng.uniform(5, 40, (60, 1))
    keep = []
    vimg = np.zeros((lens.virtual.height_px, lens.virtual.width_px), np.uint8)
    vp, _ = lens.virtual.project(pts)
    for k, p in enumerate(vp):
        far = all(np.hypot(*(p - vp[j])) > 25 for j in keep)
        if far:
            keep.append(k)
            cv2.circle(
                vimg,
                (int(round(p[0] * 16)), int(round(p[1] * 16))),
                2 * 16,
                255,
                -1,
                cv2.LINE_AA,
                4,
            )
    img = lens.distort(vimg)
    found = _blob_centroids(img)
    expect, _ = cv2.projectPoints(pts[keep], np.zeros(3), np.zeros(3), cam.K, cam.dist)
    expect = expect.reshape(-1, 2)
    assert len(found) == len(expect) > 20
    err = np.array([np.min(np.hypot(*(found - e).T)) for e in expect])
    assert err.max() < 0.5, err.max()


def test_truth_centres_of_actors_equal_projectpoints_through_the_distorted_lens(clean):
    cfg = clean(BARREL)
    cam = camera_from_config(cfg)
    actors = [
        ActorConfig(start_n_m=8 + 3 * i, start_e_m=-8 + 4 * i, is_subject=i == 0) for i in range(5)
    ]
    world = World(actors, np.random.default_rng(1))
    r = Renderer(cam, np.random.default_rng(2), cfg)
    pos = np.array([0.0, 0.0, -6.0])
    R_NC = R_NC_from_gimbal(0.0, math.radians(-25))
    _, truths = r.render(pos, R_NC, world.actors)
    R_CN = R_NC.T
    rvec, _ = cv2.Rodrigues(R_CN)
    centres = np.array([a.centre_ned_m() for a in world.actors])
    expect, _ = cv2.projectPoints(centres, rvec, -R_CN @ pos, cam.K, cam.dist)
    got = np.array([t.centre_px for t in truths])
    assert np.abs(got - expect.reshape(-1, 2)).max() < 0.01


def test_a_rendered_actor_is_drawn_around_its_true_centre_through_the_lens(clean):
    cfg = clean(BARREL)
    cam = camera_from_config(cfg)
    a = ActorConfig(
        shape="box", width_m=0.3, depth_m=0.3, height_m=0.5, shirt="red", start_n_m=12, start_e_m=-6
    )
    world = World([a], np.random.default_rng(1))
    r = Renderer(cam, np.random.default_rng(2), cfg)
    R_NC = R_NC_from_gimbal(math.radians(-20), math.radians(-70))
    img, (t,) = r.render(np.array([0.0, 0.0, -14.0]), R_NC, world.actors)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    mask = ((hsv[..., 0] > 170) | (hsv[..., 0] < 10)) & (hsv[..., 1] > 120)
    ys, xs = np.nonzero(mask)
    # The blob covers the top face and sides; its middle lies within 2 px of the true centre.
    assert mask.sum() > 30
    assert abs(xs.mean() - t.centre_px[0]) < 2.0 and abs(ys.mean() - t.centre_px[1]) < 2.0


def test_an_opencv_calibration_file_gives_its_intrinsics_scaled_to_the_image(tmp_path):
    p = tmp_path / "cam.yaml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 960)
    fs.write("camera_matrix", np.array([[900.0, 0, 640], [0, 905.0, 480], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[-0.2, 0.05, 0.001, 0.002, 0.0]]))
    fs.release()
    w, h, K, d = load_calibration(p)
    assert (w, h) == (1280, 960) and K[0, 0] == 900.0 and d[0] == -0.2
    cam = camera_from_config(CameraConfig(width_px=640, height_px=480, calibration_file=str(p)))
    assert cam.fx_px == pytest.approx(450.0) and cam.cy_px == pytest.approx(240.0)
    assert cam.dist[3] == pytest.approx(0.002)


def test_a_ros_calibration_file_is_read_too(tmp_path):
    p = tmp_path / "ros.yaml"
    p.write_text(
        "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
        "  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
        "distortion_coefficients:\n  rows: 1\n  cols: 5\n"
        "  data: [-0.1, 0.01, 0, 0, 0]\n"
    )
    cam = camera_from_config(CameraConfig(calibration_file=str(p)))
    assert cam.fx_px == 500.0 and cam.dist[0] == -0.1


def test_a_missing_calibration_file_is_a_clear_error_naming_the_key(tmp_path):
    with pytest.raises(ConfigError, match="camera.calibration_file: .* does not exist"):
        camera_from_config(CameraConfig(calibration_file=str(tmp_path / "nope.yaml")))


def test_an_undistorted_camera_renders_without_a_remap():
    lens = Lens(PinholeCamera.from_hfov(640, 480, 70))
    assert lens.identity and lens.virtual.width_px == 640
