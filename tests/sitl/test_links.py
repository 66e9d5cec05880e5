"""Each endpoint of ``chasecam sitl`` is a MAVLink channel of its own, as in ArduPilot.

ArduPilot keeps stream rates per channel (GCS_MAVLINK: ``set_message_interval``,
``handle_request_data_stream``, the ``SRn_*`` of serial port n), answers a request on
the channel it came from, sends HEARTBEAT on every channel, STATUSTEXT to every active
or streaming channel and PARAM_VALUE after a PARAM_SET to every active channel. Rates
are measured on the vehicle's own clock (``time_boot_ms``), so the pacing of the process
does not matter.
"""

from __future__ import annotations

import time

from pymavlink import mavutil
from sitl_harness import Client, free_udp_port, src_ok, start_sitl

ATTITUDE, GLOBAL_POSITION_INT, AUTOPILOT_VERSION = 30, 33, 148
ALL_STREAMS = 0


def _rates(c: Client, types: tuple[str, ...], sim_s: float, timeout: float = 20.0) -> dict:
    """Messages per simulated second of each of ``types`` over ``sim_s`` of vehicle time."""
    stamps: dict[str, list[int]] = {t: [] for t in types}
    end = time.monotonic() + timeout
    t0 = None
    while time.monotonic() < end:
        m = c.recv()
        if m is None or not src_ok(m) or m.get_type() not in types:
            continue
        t_ms = int(m.time_boot_ms)
        if t0 is None:
            t0 = t_ms
        if t_ms - t0 > sim_s * 1000:
            break
        stamps[m.get_type()].append(t_ms)
    return {t: len(v) / sim_s for t, v in stamps.items()}


def test_a_ground_station_setting_its_rates_does_not_change_the_companions_streams(sitl):
    g, c = sitl.gcs, sitl.comp
    assert c.interval(ATTITUDE, 50) == 0 and c.interval(GLOBAL_POSITION_INT, 25) == 0
    # MAVProxy's way (every group at 1 Hz), then one message by interval at 2 Hz
    g.conn.mav.request_data_stream_send(1, 1, ALL_STREAMS, 1, 1)
    assert g.interval(GLOBAL_POSITION_INT, 2) == 0
    rc = _rates(c, ("ATTITUDE", "GLOBAL_POSITION_INT"), 4.0)
    assert 45 <= rc["ATTITUDE"] <= 55 and 22 <= rc["GLOBAL_POSITION_INT"] <= 28, rc
    rg = _rates(g, ("ATTITUDE", "GLOBAL_POSITION_INT"), 4.0)
    # ...and the companion's 50 Hz does not flood the ground station's link
    assert 0.5 <= rg["ATTITUDE"] <= 1.5 and 1.5 <= rg["GLOBAL_POSITION_INT"] <= 2.5, rg


def test_the_companions_command_acks_and_requested_messages_arrive_only_on_its_endpoint(sitl):
    g, c = sitl.gcs, sitl.comp
    assert c.command(197) == 0  # DO_SET_ROI_NONE
    assert c.command(512, AUTOPILOT_VERSION) == 0  # REQUEST_MESSAGE
    c.wait("AUTOPILOT_VERSION", timeout=5)
    c.conn.mav.param_request_read_send(1, 1, b"WPNAV_SPEED", -1)
    c.wait("PARAM_VALUE", lambda m: m.param_id == "WPNAV_SPEED", 5)
    for mtype in ("COMMAND_ACK", "AUTOPILOT_VERSION", "PARAM_VALUE"):
        g.none_within(mtype, timeout=0.7)


def test_heartbeat_statustext_and_a_param_set_reach_both_clients_but_not_a_silent_endpoint(
    tmp_path,
):
    port = free_udp_port()
    silent = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=250, dialect="ardupilotmega"
    )
    s = None
    gen = start_sitl(tmp_path, extra=["--out", f"udpout:127.0.0.1:{port}"])
    try:
        s = next(gen)
        g, c = s.gcs, s.comp
        quiet = Client(silent, 250, 190, 6, 8)
        quiet.heartbeats = False  # never speaks: not an active channel, and streams nothing
        quiet.wait("HEARTBEAT", timeout=10)  # HEARTBEAT goes to every channel
        assert c.command(197) == 0  # the companion has spoken: an active channel
        g.ready()  # a position estimate: FOLLOW is refused for FOLL_ENABLE, not for that
        assert g.set_mode(23) == 4  # FOLLOW without FOLL_ENABLE: FAILED and a STATUSTEXT
        for client in (g, c):
            client.text("Set FOLL_ENABLE = 1", timeout=5)
            client.wait("HEARTBEAT", timeout=5)
        assert g.param_set("RTL_ALT", 2000).param_value == 2000  # the setter's copy...
        c.wait("PARAM_VALUE", lambda m: m.param_id == "RTL_ALT", 5)  # ...and the others'
        quiet.none_within("STATUSTEXT", timeout=1.0)
        assert "Set FOLL_ENABLE = 1" not in quiet.texts
        assert "PARAM_VALUE" not in quiet.last and "COMMAND_ACK" not in quiet.last
        assert "HEARTBEAT" in quiet.last
    finally:
        gen.close()
        silent.close()


def test_sr1_stream_rates_set_the_second_endpoints_streams_and_not_the_firsts(tmp_path):
    gen = start_sitl(tmp_path, params={"SR1_POSITION": 5})
    try:
        s = next(gen)
        rc = _rates(s.comp, ("GLOBAL_POSITION_INT",), 3.0)
        assert 4 <= rc["GLOBAL_POSITION_INT"] <= 6, rc
        s.gcs.none_within("GLOBAL_POSITION_INT", timeout=0.7)
    finally:
        gen.close()
