"""ARDUPILOT.md "Parameters, missions, signing"."""

from __future__ import annotations

import os
import time

from sitl_harness import start_sitl

from chasecam.sim.vehicle.params import DEFAULTS


def test_param_request_list_sends_every_parameter_with_index_and_count(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.param_request_list_send(1, 1)
    got: dict[int, str] = {}
    count = None
    while count is None or len(got) < count:
        m = g.wait("PARAM_VALUE", timeout=10)
        count = m.param_count
        got[m.param_index] = m.param_id
    assert count == len(DEFAULTS)
    assert sorted(got) == list(range(count))
    assert set(got.values()) == set(DEFAULTS)


def test_param_read_by_name_and_index_with_ardupilot_defaults(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.param_request_read_send(1, 1, b"WPNAV_SPEED", -1)
    m = g.wait("PARAM_VALUE", lambda m: m.param_id == "WPNAV_SPEED")
    assert m.param_value == 1000.0 and m.param_type == 4  # INT16, cm/s
    g.conn.mav.param_request_read_send(1, 1, b"", m.param_index)
    assert g.wait("PARAM_VALUE", lambda m2: m2.param_index == m.param_index).param_id == (
        "WPNAV_SPEED"
    )
    for name, value in (
        ("GUID_TIMEOUT", 3.0),
        ("FS_GCS_TIMEOUT", 5.0),
        ("FENCE_RADIUS", 300.0),
        ("FOLL_POS_P", 0.1),
        ("ANGLE_MAX", 3000),
    ):
        g.conn.mav.param_request_read_send(1, 1, name.encode(), -1)
        assert (
            abs(g.wait("PARAM_VALUE", lambda m, n=name: m.param_id == n).param_value - value) < 1e-6
        )


def test_unknown_parameter_reads_and_sets_get_no_reply(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)
    g.conn.mav.param_set_send(1, 1, b"NO_SUCH_PARAM", 1.0, 9)
    g.none_within("PARAM_VALUE", timeout=1.0)


def test_param_set_is_broadcast_with_index_65535_and_read_back(shared_sitl):
    g = shared_sitl.gcs
    m = g.param_set("RTL_ALT", 2000)
    assert m.param_value == 2000 and m.param_index == 65535
    g.conn.mav.param_request_read_send(1, 1, b"RTL_ALT", -1)
    assert (
        g.wait(
            "PARAM_VALUE", lambda m: m.param_id == "RTL_ALT" and m.param_index != 65535
        ).param_value
        == 2000
    )


def test_mission_request_list_is_answered_with_count_zero_for_each_type(shared_sitl):
    g = shared_sitl.gcs
    for mission_type in (0, 1, 2):  # mission, fence, rally
        g.conn.mav.mission_request_list_send(1, 1, mission_type)
        m = g.wait("MISSION_COUNT", lambda m, t=mission_type: m.mission_type == t)
        assert m.count == 0 and g.for_me(m)


def test_mavftp_is_refused_with_a_nak(shared_sitl):
    g = shared_sitl.gcs
    payload = [0] * 251
    payload[0], payload[3] = 7, 4  # seq 7, OpenFileRO
    g.conn.mav.file_transfer_protocol_send(0, 1, 1, payload)
    m = g.wait("FILE_TRANSFER_PROTOCOL")
    assert m.payload[3] == 129 and m.payload[5] == 4  # NAK to OpenFileRO


def _signing_timestamp() -> int:
    """MAVLink signing time: 10 µs units since 2015-01-01, as MAVProxy sends it."""
    return int((time.time() - 1420070400) * 1e5)


def test_with_signing_unsigned_packets_are_dropped_and_signed_ones_answered(tmp_path):
    for s in start_sitl(tmp_path):
        g = s.gcs
        key = os.urandom(32)
        g.conn.mav.setup_signing_send(1, 1, list(key), _signing_timestamp())
        g.wait("HEARTBEAT")
        # unsigned: no answer
        g.conn.mav.command_long_send(1, 1, 511, 0, 30, 100000, 0, 0, 0, 0, 0)
        g.none_within("COMMAND_ACK", timeout=1.0)
        # signed with the key: answered, and the vehicle's own packets are signed
        g.conn.setup_signing(key, sign_outgoing=True)
        assert g.command(511, 30, 100000) == 0
        assert g.wait("HEARTBEAT").get_signed()
        # signed with another key: dropped again
        g.conn.setup_signing(
            os.urandom(32), sign_outgoing=True, allow_unsigned_callback=lambda *_: True
        )
        g.conn.mav.command_long_send(1, 1, 511, 0, 33, 100000, 0, 0, 0, 0, 0)
        g.none_within("COMMAND_ACK", timeout=1.0)
