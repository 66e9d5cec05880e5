"""Rotation helpers, quaternions, camera frames and geodetic conversion."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chasecam.uncertainty import (
    R_BC,
    R_NC,
    GeodeticPoint,
    R_NB_from_euler,
    R_to_quat,
    euler_from_R_NB,
    geodetic_to_ned,
    ned_to_geodetic,
    quat_to_R,
    rot_x,
    rot_y,
    rot_z,
)

angle = st.floats(-np.pi, np.pi)
pitch_angle = st.floats(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3)
HOME = GeodeticPoint(47.397742, 8.545594, 488.0)


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def test_yaw_of_ninety_degrees_points_the_nose_east():
    np.testing.assert_allclose(
        R_NB_from_euler(0.0, 0.0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )


def test_positive_pitch_raises_the_nose_and_positive_roll_drops_the_right_wing():
    np.testing.assert_allclose(
        R_NB_from_euler(0.0, 0.3, 0.0) @ [1, 0, 0], [np.cos(0.3), 0, -np.sin(0.3)], atol=1e-15
    )
    np.testing.assert_allclose(
        R_NB_from_euler(0.3, 0.0, 0.0) @ [0, 1, 0], [0, np.cos(0.3), np.sin(0.3)], atol=1e-15
    )


def test_zyx_order_applies_roll_first_then_pitch_then_yaw():
    r = R_NB_from_euler(0.1, 0.2, 0.3)
    np.testing.assert_allclose(r, rot_z(0.3) @ rot_y(0.2) @ rot_x(0.1), atol=1e-15)


def test_elementary_rotations_are_vectorised_and_orthonormal():
    r = rot_x(np.linspace(-3, 3, 7))
    assert r.shape == (7, 3, 3)
    np.testing.assert_allclose(
        np.swapaxes(r, 1, 2) @ r, np.broadcast_to(np.eye(3), (7, 3, 3)), atol=1e-15
    )
    np.testing.assert_allclose(np.linalg.det(rot_y([0.5, 1.0])), 1.0)
    np.testing.assert_allclose(rot_z(np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


@settings(deadline=None)
@given(roll=angle, pitch=pitch_angle, yaw=angle)
def test_euler_angles_round_trip_through_the_rotation_matrix(roll, pitch, yaw):
    r, p, y = euler_from_R_NB(R_NB_from_euler(roll, pitch, yaw))
    np.testing.assert_allclose(_wrap(np.array([r - roll, p - pitch, y - yaw])), 0.0, atol=1e-6)


def test_gimbal_lock_still_reproduces_the_rotation():
    original = R_NB_from_euler(0.4, np.pi / 2, 1.0)
    np.testing.assert_allclose(R_NB_from_euler(*euler_from_R_NB(original)), original, atol=1e-9)
    original = R_NB_from_euler(0.4, -np.pi / 2, 1.0)
    np.testing.assert_allclose(R_NB_from_euler(*euler_from_R_NB(original)), original, atol=1e-9)


@settings(deadline=None)
@given(roll=angle, pitch=pitch_angle, yaw=angle)
def test_quaternions_round_trip_and_agree_with_scipy(roll, pitch, yaw):
    from scipy.spatial.transform import Rotation

    r = R_NB_from_euler(roll, pitch, yaw)
    q = R_to_quat(r)
    assert q[0] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-12
    np.testing.assert_allclose(quat_to_R(q), r, atol=1e-12)
    xyzw = Rotation.from_matrix(r).as_quat()
    wxyz = np.array([xyzw[3], *xyzw[:3]])
    np.testing.assert_allclose(q, wxyz if wxyz[0] >= 0 else -wxyz, atol=1e-9)


def test_quaternion_conversion_is_vectorised_and_handles_half_turns():
    rs = np.stack([rot_x(np.pi), rot_y(np.pi), rot_z(np.pi), np.eye(3)])
    q = R_to_quat(rs)
    assert q.shape == (4, 4)
    np.testing.assert_allclose(quat_to_R(q), rs, atol=1e-12)


def test_quaternion_of_a_yaw_matches_the_mavlink_convention():
    # MAVLink ATTITUDE_QUATERNION: (w, x, y, z), yaw ψ ↔ (cos ψ/2, 0, 0, sin ψ/2)
    np.testing.assert_allclose(quat_to_R([np.cos(0.4), 0, 0, np.sin(0.4)]), rot_z(0.8), atol=1e-15)


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [np.nan, 0, 0, 1]])
def test_bad_quaternions_are_rejected(bad):
    with pytest.raises(ValueError, match="quaternion"):
        quat_to_R(bad)


def test_non_rotation_matrices_are_rejected():
    with pytest.raises(ValueError, match="not a rotation matrix"):
        euler_from_R_NB(2.0 * np.eye(3))
    with pytest.raises(ValueError, match="shape"):
        R_to_quat(np.eye(2))


def test_camera_axes_map_to_body_right_down_forward():
    np.testing.assert_array_equal(R_BC @ [1, 0, 0], [0, 1, 0])  # camera x right = body y
    np.testing.assert_array_equal(R_BC @ [0, 1, 0], [0, 0, 1])  # camera y down = body z
    np.testing.assert_array_equal(R_BC @ [0, 0, 1], [1, 0, 0])  # camera z forward = body x
    assert np.linalg.det(R_BC) == pytest.approx(1.0)


def test_gimbal_pitched_down_ninety_degrees_looks_straight_down_with_image_top_north():
    r = R_NC(0.0, -np.pi / 2)
    np.testing.assert_allclose(r @ [0, 0, 1], [0, 0, 1], atol=1e-15)  # optical axis → down
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)  # image right → east
    np.testing.assert_allclose(r @ [0, -1, 0], [1, 0, 0], atol=1e-15)  # image up → north


def test_body_relative_gimbal_angles_compose_with_vehicle_attitude():
    r_nb = R_NB_from_euler(0.0, 0.0, np.pi / 2)  # facing east
    r = R_NC(0.0, -0.5, R_NB=r_nb)
    np.testing.assert_allclose(r @ [0, 0, 1], [0, np.cos(0.5), np.sin(0.5)], atol=1e-15)
    np.testing.assert_allclose(r, R_NC(np.pi / 2, -0.5), atol=1e-15)


def test_geodetic_to_ned_round_trips_and_matches_pymap3d():
    lat = HOME.lat_deg + np.array([0.0, 1e-3, -2e-3])
    lon = HOME.lon_deg + np.array([0.0, 1e-3, 5e-3])
    alt = HOME.alt_m + np.array([0.0, 10.0, -5.0])
    ned = geodetic_to_ned(lat, lon, alt, HOME)
    assert ned.shape == (3, 3)
    np.testing.assert_allclose(ned[0], 0.0, atol=1e-6)
    n, e, d = pymap3d.geodetic2ned(lat[1], lon[1], alt[1], HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
    np.testing.assert_allclose(ned[1], [n, e, d], atol=1e-9)
    assert ned[1, 0] == pytest.approx(111.2, abs=0.3) and ned[1, 2] == pytest.approx(
        -10.0, abs=0.01
    )
    back = ned_to_geodetic(ned, HOME)
    np.testing.assert_allclose(back[0], lat, atol=1e-10)
    np.testing.assert_allclose(back[1], lon, atol=1e-10)
    np.testing.assert_allclose(back[2], alt, atol=1e-6)


def test_geodetic_to_ned_accepts_scalars():
    assert geodetic_to_ned(HOME.lat_deg, HOME.lon_deg, HOME.alt_m + 1.0, HOME).shape == (3,)


@pytest.mark.parametrize(
    ("lat", "lon", "alt"), [(91.0, 0.0, 0.0), (0.0, 400.0, 0.0), (0.0, 0.0, np.nan)]
)
def test_bad_geodetic_points_are_rejected(lat, lon, alt):
    with pytest.raises(ValueError):
        GeodeticPoint(lat, lon, alt)
