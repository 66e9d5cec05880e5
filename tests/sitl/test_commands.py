"""ARDUPILOT.md "Commands": COMMAND_LONG / COMMAND_INT and their COMMAND_ACK results."""

from __future__ import annotations

import math

import pytest
from sitl_harness import start_sitl

ACCEPTED, DENIED, UNSUPPORTED, FAILED = 0, 2, 3, 4


def test_unknown_command_is_unsupported(sitl):
    assert sitl.gcs.command(31999) == UNSUPPORTED


def test_set_mode_needs_the_custom_mode_flag_and_a_known_mode(sitl):
    g = sitl.gcs
    g.ready()
    assert g.command(176, 0, 4) == DENIED
    assert g.command(176, 1, 99) == FAILED
    assert g.command(176, 1, 5) == ACCEPTED
    g.wait_mode(5)


def test_set_mode_message_changes_mode_without_an_ack(sitl):
    g = sitl.gcs
    g.ready()
    g.conn.mav.set_mode_send(1, 1, 4)
    g.wait_mode(4)
    g.none_within("COMMAND_ACK", timeout=0.5)


def test_arming_twice_is_accepted_and_disarming_in_flight_needs_force(sitl):
    g = sitl.gcs
    g.takeoff(5)
    assert g.command(400, 1) == ACCEPTED
    assert g.command(400, 0) == FAILED
    assert g.command(400, 0, 21196) == ACCEPTED
    hb = g.wait("HEARTBEAT")
    assert not hb.base_mode & 128


def test_takeoff_needs_guided_and_armed(sitl):
    g = sitl.gcs
    g.ready()
    assert g.command(22, 0, 0, 0, 0, 0, 0, 10) == FAILED  # STABILIZE, disarmed
    assert g.set_mode(4) == ACCEPTED
    assert g.command(22, 0, 0, 0, 0, 0, 0, 10) == FAILED  # disarmed


def test_arming_without_gps_fails_with_a_prearm_text(tmp_path):
    for s in start_sitl(tmp_path, params={"SIM_GPS1_ENABLE": 0}):
        g = s.gcs
        assert g.command(400, 1) == FAILED
        assert g.text("PreArm:").startswith("PreArm: GPS")
        assert g.set_mode(4) == FAILED  # GUIDED needs a position estimate
        assert g.command(400, 1, 21196) == ACCEPTED  # forced arming skips the checks


def test_rtl_and_land_commands_change_mode_and_land_disarms(sitl):
    g = sitl.gcs
    g.takeoff(6)
    assert g.command(21) == ACCEPTED
    g.wait_mode(9)
    g.wait("HEARTBEAT", lambda m: not m.base_mode & 128, timeout=40)
    assert abs(g.rel_alt_m()) < 1.5  # GPS altitude on the ground: vertical sigma 0.45 m


def test_condition_yaw_turns_to_the_absolute_heading(sitl):
    g = sitl.gcs
    g.takeoff(5)
    assert g.interval(30, 10) == ACCEPTED
    assert g.command(115, 90, 0, 1, 0) == ACCEPTED
    g.wait("ATTITUDE", lambda m: abs(math.degrees(m.yaw) - 90) < 3, timeout=15)
    assert g.command(115, float("nan")) == DENIED


def test_change_speed_rejects_non_positive_speeds(sitl):
    g = sitl.gcs
    assert g.command(178, 1, 0) == DENIED
    assert g.command(178, 1, -3) == DENIED
    assert g.command(178, 1, 3) == ACCEPTED
    m = g.param_set("WPNAV_SPEED", 300)  # read back through the parameter protocol
    assert m.param_value == 300


def test_gimbal_manager_pitchyaw_is_clamped_to_the_mount_limits(sitl):
    g = sitl.gcs
    assert g.interval(285, 20) == ACCEPTED
    assert g.command(1000, -150, 0, math.nan, math.nan, 0) == ACCEPTED

    def pitch(m):
        w, x, y, z = m.q
        return math.degrees(math.asin(max(-1, min(1, 2 * (w * y - z * x)))))

    m = g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS", lambda m: pitch(m) < -89, timeout=10)
    assert m.flags & (4 | 8) == 12 and m.flags & 32
    assert g.command(1000, 45, 0, math.nan, math.nan, 0) == ACCEPTED
    g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS", lambda m: abs(pitch(m) - 20) < 1, timeout=10)
    # rates when the angles are not finite
    assert g.command(1000, math.nan, math.nan, -30, 0, 0) == ACCEPTED
    g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS", lambda m: pitch(m) < 0, timeout=10)
    # DO_MOUNT_CONTROL, angles in degrees, mode 2 (MAVLINK_TARGETING)
    assert g.command(205, -45, 0, 0, 0, 0, 0, 2) == ACCEPTED
    g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS", lambda m: abs(pitch(m) + 45) < 1, timeout=10)
    # GIMBAL_MANAGER_SET_PITCHYAW message: radians, no ACK
    g.conn.mav.gimbal_manager_set_pitchyaw_send(
        1, 1, 0, 0, math.radians(-10), 0, math.nan, math.nan
    )
    g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS", lambda m: abs(pitch(m) + 10) < 1, timeout=10)


def test_command_int_reposition_flies_to_the_point_in_guided(sitl):
    g = sitl.gcs
    g.takeoff(5)
    home = g.wait("GLOBAL_POSITION_INT")
    lat = home.lat + 1800  # ~20 m north
    assert g.command_int(192, 6, -1, 0, 0, 0, lat, home.lon, 8) == ACCEPTED
    g.wait(
        "GLOBAL_POSITION_INT",
        lambda m: abs(m.lat - lat) < 90 and abs(m.relative_alt - 8000) < 700,
        timeout=40,
    )


def test_reposition_outside_guided_fails_without_the_change_mode_flag(sitl):
    g = sitl.gcs
    g.takeoff(5)
    assert g.set_mode(5) == ACCEPTED  # LOITER
    home = g.wait("GLOBAL_POSITION_INT")
    assert g.command_int(192, 6, -1, 0, 0, 0, home.lat + 900, home.lon, 5) == FAILED
    assert g.command_int(192, 6, -1, 1, 0, 0, home.lat + 900, home.lon, 5) == ACCEPTED
    g.wait_mode(4)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 1e30])
def test_hostile_command_parameters_are_answered_not_crashed(sitl, value):
    g = sitl.gcs
    for cmd in (400, 176, 22, 115, 178, 1000, 205, 511, 512, 192, 195):
        assert g.command(cmd, value, value, value, value, value, value, value) in (
            ACCEPTED,
            DENIED,
            FAILED,
            UNSUPPORTED,
        )
    g.wait("HEARTBEAT")


def test_roi_location_points_the_mount_and_turns_the_nose_then_roi_none_clears(sitl):
    g = sitl.gcs
    g.takeoff(10)
    assert g.interval(30, 10) == ACCEPTED and g.interval(285, 10) == ACCEPTED
    h = g.wait("GLOBAL_POSITION_INT")
    # a point on the ground ~20 m east: no pan axis, so the vehicle yaws to face it
    lon = h.lon + 2200
    assert g.command_int(195, 6, 0, 0, 0, 0, h.lat, lon, 0) == ACCEPTED
    g.wait("ATTITUDE", lambda m: abs(math.degrees(m.yaw) - 90) < 8, timeout=20)

    def pitch(m):
        w, x, y, z = m.q
        return math.degrees(math.asin(max(-1, min(1, 2 * (w * y - z * x)))))

    m = g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS", lambda m: pitch(m) < -20, timeout=10)
    assert -40 < pitch(m) < -20  # atan(10 / 20) ≈ 27° down
    assert g.command(197) == ACCEPTED
