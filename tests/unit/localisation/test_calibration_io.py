"""Calibration from rendered chessboards, and calibration files in both formats."""

import cv2
import numpy as np
import pytest

from chasecam.app.cli import main
from chasecam.geometry import PinholeCamera, rot_x, rot_y, rot_z
from chasecam.geometry.calibration import calibrate
from chasecam.geometry.camera_io import load_camera, load_opencv_yaml, load_ros_yaml, save_ros_yaml

TRUE = PinholeCamera(
    640, 480, 520.0, 515.0, 322.0, 236.0, np.array([-0.18, 0.06, 0.0008, -0.0005, 0.0])
)
COLS, ROWS, SQ, PPS = 9, 6, 0.025, 40  # inner corners, square m, texture px per square


def _board_texture():
    w, h = (COLS + 1) * PPS, (ROWS + 1) * PPS
    tex = np.full((h + 2 * PPS, w + 2 * PPS), 255, np.uint8)
    for j in range(ROWS + 1):
        for i in range(COLS + 1):
            if (i + j) % 2 == 0:
                tex[PPS + j * PPS : PPS + (j + 1) * PPS, PPS + i * PPS : PPS + (i + 1) * PPS] = 0
    return tex


def _distort_maps(cam):
    u, v = np.meshgrid(
        np.arange(cam.width_px, dtype=np.float32), np.arange(cam.height_px, dtype=np.float32)
    )
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    und = cv2.undistortPoints(pts, cam.K, cam.dist, P=cam.K).reshape(cam.height_px, cam.width_px, 2)
    return und[..., 0].astype(np.float32), und[..., 1].astype(np.float32)


def render_boards(n, rng, cam=TRUE):
    """n distorted images of the board at random poses (render, then remap)."""
    tex = _board_texture()
    mx, my = _distort_maps(cam)
    # Texture px → board metres, origin at the first inner corner.
    S = np.array([[SQ / PPS, 0, -2 * SQ], [0, SQ / PPS, -2 * SQ], [0, 0, 1]])
    out = []
    while len(out) < n:
        R = (
            rot_z(rng.uniform(-0.3, 0.3))
            @ rot_y(rng.uniform(-0.5, 0.5))
            @ rot_x(rng.uniform(-0.5, 0.5))
        )
        centre = np.array([COLS * SQ / 2, ROWS * SQ / 2, 0.0])
        t = (
            np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06), rng.uniform(0.38, 0.6)])
            - R @ centre
        )
        H = cam.K @ np.column_stack([R[:, 0], R[:, 1], t]) @ S
        ideal = cv2.warpPerspective(
            tex, H, (cam.width_px, cam.height_px), flags=cv2.INTER_AREA, borderValue=128
        )
        img = cv2.remap(ideal, mx, my, cv2.INTER_LINEAR, borderValue=128)
        out.append((f"view{len(out):02d}.png", img))
    return out


def test_calibration_from_20_rendered_views_recovers_the_camera():
    res = calibrate(render_boards(20, np.random.default_rng(4)), COLS, ROWS, SQ)
    c = res.camera
    assert len(res.used) >= 18
    assert abs(c.fx_px / TRUE.fx_px - 1) < 0.01 and abs(c.fy_px / TRUE.fy_px - 1) < 0.01
    assert res.rms_px < 0.3
    # The distortion is recovered well enough to undistort: compare projections.
    pts = np.column_stack([np.linspace(-0.3, 0.3, 25), np.linspace(-0.2, 0.2, 25), np.ones(25)])
    a, _ = c.project(pts)
    b, _ = TRUE.project(pts)
    assert np.max(np.linalg.norm(a - b, axis=1)) < 1.0


def test_calibrate_command_writes_a_ros_file_that_loads_back(tmp_path, capsys):
    for name, img in render_boards(8, np.random.default_rng(9)):
        cv2.imwrite(str(tmp_path / name), img)
    out = tmp_path / "cam.yaml"
    assert (
        main(
            [
                "calibrate",
                "--images",
                str(tmp_path),
                "--board",
                "9x6",
                "--square",
                "0.025",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "reprojection error RMS" in capsys.readouterr().out
    cam = load_camera(out)
    assert abs(cam.fx_px / TRUE.fx_px - 1) < 0.02


def test_calibrate_command_on_a_folder_without_boards_says_what_to_check(tmp_path, capsys):
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i}.png"), np.full((100, 100), 128, np.uint8))
    assert main(["calibrate", "--images", str(tmp_path)]) == 2
    assert "check --board" in capsys.readouterr().err


def test_ros_yaml_round_trips(tmp_path):
    save_ros_yaml(TRUE, tmp_path / "c.yaml")
    cam = load_ros_yaml(tmp_path / "c.yaml")
    assert np.allclose(cam.K, TRUE.K) and np.allclose(cam.dist, TRUE.dist)
    assert (cam.width_px, cam.height_px) == (640, 480)


def test_opencv_filestorage_yaml_loads(tmp_path):
    p = tmp_path / "cv.yaml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", TRUE.K)
    fs.write("distortion_coefficients", TRUE.dist.reshape(1, 5))
    fs.release()
    for cam in (load_opencv_yaml(p), load_camera(p)):
        assert np.allclose(cam.K, TRUE.K) and np.allclose(cam.dist, TRUE.dist)


@pytest.mark.parametrize("text", ["image_width: 640\n", "[1, 2]\n", "camera_matrix: {data: x}\n"])
def test_a_broken_calibration_file_is_a_clear_error(tmp_path, text):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ValueError, match="bad.yaml"):
        load_camera(p)
    with pytest.raises(ValueError, match="does not exist"):
        load_camera(tmp_path / "missing.yaml")
