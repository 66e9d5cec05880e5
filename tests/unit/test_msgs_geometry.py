"""Messages reject malformed arrays; rotations and the camera model agree with OpenCV."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chasecam.geometry import (
    PinholeCamera,
    R_from_quat,
    R_NB_from_euler,
    R_NC_from_gimbal,
    euler_from_R_NB,
    quat_from_R,
)
from chasecam.msgs import Observation, Setpoint

angles = st.floats(-3.0, 3.0)


def test_setpoint_with_nan_cannot_be_built():
    with pytest.raises(ValueError, match="non-finite"):
        Setpoint(0.0, np.array([1.0, math.nan, -10.0]), 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        Setpoint(0.0, np.array([1.0, 2.0, -10.0]), math.inf)


def test_observation_checks_shape_and_symmetry():
    with pytest.raises(ValueError, match="shape"):
        Observation(0.0, np.zeros(2), np.eye(3), "camera")
    bad = np.eye(3)
    bad[0, 1] = 1.0
    with pytest.raises(ValueError, match="symmetric"):
        Observation(0.0, np.zeros(3), bad, "camera")


def test_message_arrays_are_read_only():
    o = Observation(0.0, np.zeros(3), np.eye(3), "camera")
    with pytest.raises(ValueError):
        o.pos_ned_m[0] = 1.0


@settings(max_examples=60, deadline=None)
@given(angles, st.floats(-1.4, 1.4), angles)
def test_euler_round_trips_through_the_rotation_matrix(roll, pitch, yaw):
    r, p, y = euler_from_R_NB(R_NB_from_euler(roll, pitch, yaw))
    assert np.allclose([r, p, y], [roll, pitch, yaw], atol=1e-9) or np.allclose(
        R_NB_from_euler(r, p, y), R_NB_from_euler(roll, pitch, yaw), atol=1e-9
    )


@settings(max_examples=60, deadline=None)
@given(angles, st.floats(-1.4, 1.4), angles)
def test_quaternion_round_trips(roll, pitch, yaw):
    R = R_NB_from_euler(roll, pitch, yaw)
    assert np.allclose(R_from_quat(quat_from_R(R)), R, atol=1e-9)


def test_level_camera_looks_north_with_image_right_east():
    R_NC = R_NC_from_gimbal(0.0, 0.0)
    assert np.allclose(R_NC @ [0, 0, 1], [1, 0, 0])  # optical axis → north
    assert np.allclose(R_NC @ [1, 0, 0], [0, 1, 0])  # image right → east
    assert np.allclose(R_NC @ [0, 1, 0], [0, 0, 1])  # image down → down


def test_gimbal_pitch_down_points_the_axis_at_the_ground():
    axis = R_NC_from_gimbal(0.0, math.radians(-90)) @ [0, 0, 1]
    assert np.allclose(axis, [0, 0, 1], atol=1e-12)


def test_projection_matches_opencv_with_distortion():
    cam = PinholeCamera(
        640, 480, 500.0, 505.0, 318.0, 242.0, np.array([-0.2, 0.05, 0.001, -0.002, 0.0])
    )
    rng = np.random.default_rng(3)
    pts = np.column_stack(
        [rng.uniform(-2, 2, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(3, 20, 50)]
    )
    ours, front = cam.project(pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.dist)
    assert front.all()
    assert np.max(np.abs(ours - ref.reshape(-1, 2))) < 1e-6


def test_pixel_to_ray_inverts_projection():
    cam = PinholeCamera(640, 480, 500.0, 500.0, 320.0, 240.0, np.array([-0.1, 0.01, 0.0, 0.0, 0.0]))
    pts = np.array([[0.3, -0.2, 5.0], [1.0, 0.8, 4.0]])
    px, _ = cam.project(pts)
    rays = cam.pixel_to_ray(px)
    assert np.allclose(rays, pts / np.linalg.norm(pts, axis=1, keepdims=True), atol=1e-5)
