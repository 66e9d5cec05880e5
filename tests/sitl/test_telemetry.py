"""ARDUPILOT.md "Telemetry": rates, stream groups, units, versions, TIMESYNC."""

from __future__ import annotations

import math

import pytest

DENIED, ACCEPTED, FAILED = 2, 0, 4


def _rate_hz(client, mtype: str, n: int = 6) -> float:
    stamps = []
    while len(stamps) < n:
        m = client.wait(mtype)
        stamps.append(m.time_boot_ms)
    return 1000.0 * (n - 1) / (stamps[-1] - stamps[0])


def test_set_message_interval_sets_the_rate_in_simulated_time(shared_sitl):
    g = shared_sitl.gcs
    assert g.command(511, 30, 40000) == ACCEPTED  # ATTITUDE at 25 Hz
    assert _rate_hz(g, "ATTITUDE", 12) == pytest.approx(25.0, rel=0.15)


@pytest.mark.parametrize(
    "params, result",
    [
        ((30, -2), DENIED),  # interval < -1
        ((30, 1000, 1), DENIED),  # p3 != 0
        ((9999, 1000), DENIED),  # unknown message id
    ],
)
def test_bad_set_message_interval_is_denied(shared_sitl, params, result):
    assert shared_sitl.gcs.command(511, *params) == result


def test_interval_minus_one_stops_a_stream_and_get_interval_reports_it(shared_sitl):
    g = shared_sitl.gcs
    assert g.command(511, 74, 100000) == ACCEPTED  # VFR_HUD 10 Hz
    g.wait("VFR_HUD")
    # ArduPilot sends MESSAGE_INTERVAL, then the ACK
    assert g.command(510, 74) == ACCEPTED
    assert g.last["MESSAGE_INTERVAL"].message_id == 74
    assert g.last["MESSAGE_INTERVAL"].interval_us == 100000
    assert g.command(511, 74, -1) == ACCEPTED
    assert g.command(510, 74) == ACCEPTED
    assert g.last["MESSAGE_INTERVAL"].interval_us == -1
    g.wait("HEARTBEAT")
    g.none_within("VFR_HUD", timeout=1.0)


def test_request_message_sends_one_copy_and_unknown_ids_fail(shared_sitl):
    g = shared_sitl.gcs
    assert g.command(512, 148) == ACCEPTED
    ver = g.wait("AUTOPILOT_VERSION")
    assert ver.flight_sw_version >> 24 == 4
    assert ver.flight_sw_version & 0xFF == 255
    for bit in (2, 4, 8, 128, 256, 8192):  # PARAM_FLOAT MISSION_INT COMMAND_INT SET_POS_* MAVLINK2
        assert ver.capabilities & bit
    assert not ver.capabilities & 32  # no MAVFTP: ground stations use the parameter protocol
    assert g.command(512, 9999) == FAILED


def test_request_data_stream_groups_start_their_messages(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.request_data_stream_send(1, 1, 2, 4, 1)  # EXT_STAT at 4 Hz
    g.wait("SYS_STATUS")
    g.wait("GPS_RAW_INT")
    g.conn.mav.request_data_stream_send(1, 1, 12, 4, 1)  # EXTRA3
    g.wait("BATTERY_STATUS")
    g.wait("EKF_STATUS_REPORT")
    g.wait("GIMBAL_DEVICE_ATTITUDE_STATUS")
    g.conn.mav.request_data_stream_send(1, 1, 6, 4, 1)  # POSITION
    g.wait("LOCAL_POSITION_NED")


def test_attitude_quaternion_is_in_no_group_but_comes_by_interval(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.request_data_stream_send(1, 1, 0, 4, 1)  # ALL
    g.wait("ATTITUDE")
    g.none_within("ATTITUDE_QUATERNION", timeout=0.5)
    assert g.command(511, 31, 100000) == ACCEPTED
    q = g.wait("ATTITUDE_QUATERNION")
    assert math.isclose(q.q1**2 + q.q2**2 + q.q3**2 + q.q4**2, 1.0, abs_tol=1e-4)


def test_units_of_position_home_and_gps_are_ardupilots(shared_sitl):
    g = shared_sitl.gcs
    for mid in (33, 24, 1):
        assert g.interval(mid, 5) == ACCEPTED
    assert g.command(512, 242) == ACCEPTED
    home = g.wait("HOME_POSITION")
    # default home: ArduPilot's CMAC field, 584 m AMSL
    assert abs(home.latitude - (-353632610)) < 2 and abs(home.altitude - 584000) < 2
    gpi = g.wait("GLOBAL_POSITION_INT")
    assert abs(gpi.alt - gpi.relative_alt - home.altitude) < 50  # mm AMSL vs above home
    assert abs(gpi.lat - home.latitude) < 200  # degE7: within ~2 m
    gps = g.wait("GPS_RAW_INT", lambda m: m.fix_type >= 3)
    assert gps.satellites_visible >= 6 and 0 < gps.eph < 500 and gps.h_acc > 0
    ss = g.wait("SYS_STATUS")
    assert 11000 < ss.voltage_battery < 13000  # mV
    assert ss.onboard_control_sensors_present & 0x10000000  # PREARM_CHECK bit
    assert ss.onboard_control_sensors_health & 0x20  # GPS healthy


def test_ekf_status_report_flags_and_extended_sys_state_on_ground(shared_sitl):
    g = shared_sitl.gcs
    assert g.interval(193, 5) == ACCEPTED and g.interval(245, 5) == ACCEPTED
    ekf = g.wait("EKF_STATUS_REPORT")
    assert ekf.flags & (1 | 2 | 8 | 16 | 32) == (1 | 2 | 8 | 16 | 32)
    assert ekf.pos_horiz_variance < 0.8 and not ekf.flags & 32768
    assert g.wait("EXTENDED_SYS_STATE").landed_state == 1


def test_timesync_request_is_answered_with_own_time_and_echo(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.timesync_send(0, 123456789)
    m = g.wait("TIMESYNC", lambda m: m.ts1 == 123456789)
    assert m.tc1 > 0
