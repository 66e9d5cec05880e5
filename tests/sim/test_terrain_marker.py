"""Terrain shapes, and the fiducial marker on an actor's back that cv2.aruco can read."""

import math

import cv2
import numpy as np

from chasecam.geometry import R_NC_from_gimbal
from chasecam.sim.config import ActorConfig, CameraConfig, WorldConfig
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.render.renderer import SKY_BGR
from chasecam.sim.world import Terrain, World


def test_the_ski_slope_falls_at_its_angle_along_the_fall_line():
    t = Terrain(WorldConfig(terrain="slope", slope_deg=20.0, downhill_deg=90.0))
    assert float(t.height_m(0.0, 100.0)) == np.float64(-100 * math.tan(math.radians(20)))
    assert abs(float(t.height_m(50.0, 0.0))) < 1e-12


def test_hills_stay_within_their_amplitude_and_are_zero_at_home():
    t = Terrain(WorldConfig(terrain="hills", hills_amplitude_m=4.0))
    n, e = np.meshgrid(np.linspace(-300, 300, 121), np.linspace(-300, 300, 121))
    h = t.height_m(n, e)
    assert abs(float(t.height_m(0.0, 0.0))) < 1e-9
    assert np.abs(h).max() <= 4.0 * 2.0 and np.ptp(h) > 4.0


def test_rendered_hills_fill_the_view_below_the_horizon_and_actors_stand_on_them():
    cfg = WorldConfig(terrain="hills", hills_amplitude_m=5.0, hills_wavelength_m=60.0)
    w = World([ActorConfig(start_n_m=20.0)], np.random.default_rng(1), cfg)
    cam_cfg = CameraConfig(noise_sigma=0.0)
    r = Renderer(camera_from_config(cam_cfg), np.random.default_rng(2), cam_cfg, cfg)
    img, (t,) = r.render(
        np.array([0.0, 0.0, -12.0]), R_NC_from_gimbal(0.0, math.radians(-30)), w.actors
    )
    sky = np.all(img == SKY_BGR, axis=2)
    assert not sky[240:].any()
    a = w.actors[0]
    assert a.ground_m == float(w.terrain.height_m(*a.pos_ne_m)) and abs(a.ground_m) > 0.1
    assert t.in_image and t.visible_fraction > 0.95


def test_the_marker_on_the_subjects_back_is_read_by_cv2_aruco():
    actor = ActorConfig(
        start_n_m=6.0,
        heading_deg=0.0,
        marker_id=7,
        marker_dict="4X4_50",
        marker_size_m=0.3,
        shirt="red",
    )
    w = World([actor], np.random.default_rng(1))
    cam_cfg = CameraConfig(noise_sigma=2.0, hfov_deg=50.0)
    r = Renderer(camera_from_config(cam_cfg), np.random.default_rng(2), cam_cfg)
    # From behind (south of it, facing north) at chest height, looking at its back.
    img, _ = r.render(np.array([3.5, 0.0, -1.25]), R_NC_from_gimbal(0.0, 0.0), w.actors)
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = det.detectMarkers(img)
    assert ids is not None and ids.ravel().tolist() == [7]
