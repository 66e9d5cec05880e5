"""``chasecam sitl`` command line: bad input errors, scenarios, TCP, simulated radio faults."""

from __future__ import annotations

import socket
import subprocess
import time

import pytest
from pymavlink import mavutil
from sitl_harness import CHASECAM, ROOT, free_tcp_port, start_sitl


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*CHASECAM, "sitl", *args, "--duration", "0.5", "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--home", "91,0,0"], "--home out of range"),
        (["--home", "a,b,c"], "--home must be numbers"),
        (["--out", "serial:/dev/null"], "--out 'serial:/dev/null': use one of"),
        (["--params", "/nonexistent.parm"], "--params /nonexistent.parm: no such file"),
        (["--scenario", "no_such_scenario"], "unknown scenario 'no_such_scenario'"),
        (["--speedup", "0"], "--speedup must be in (0, 1000]"),
        (["--radio-loss", "150"], "--radio-loss must be a percentage"),
        (["--radio-outage", "5-2"], "--radio-outage: need 0 <= START < END"),
    ],
)
def test_bad_arguments_exit_2_with_a_message_naming_the_problem(args, needle):
    r = _run(*args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr


def test_a_bad_parm_file_names_the_file_line_and_parameter(tmp_path):
    parm = tmp_path / "bad.parm"
    parm.write_text("# comment\nWPNAV_SPEED 500\nNOT_A_PARAM 1\n")
    r = _run("--params", str(parm))
    assert r.returncode == 2 and f"{parm}:3: NOT_A_PARAM is not a parameter" in r.stderr
    parm.write_text("WPNAV_SPEED fast\n")
    r = _run("--params", str(parm))
    assert r.returncode == 2 and "value of WPNAV_SPEED is not a number" in r.stderr


def test_params_file_and_home_are_applied(tmp_path):
    for s in start_sitl(tmp_path, params={"WPNAV_SPEED": 735}, extra=["--home", "51.5,-0.1,35,90"]):
        g = s.gcs
        g.conn.mav.param_request_read_send(1, 1, b"WPNAV_SPEED", -1)
        assert g.wait("PARAM_VALUE", lambda m: m.param_id == "WPNAV_SPEED").param_value == 735
        assert g.command(512, 242) == 0
        h = g.wait("HOME_POSITION")
        assert abs(h.latitude - 515000000) < 2 and abs(h.altitude - 35000) < 2
        assert g.interval(30, 5) == 0
        assert abs(g.wait("ATTITUDE").yaw - 1.5708) < 0.05


def test_scenario_sets_home_and_vehicle_parameters(tmp_path):
    for s in start_sitl(tmp_path, extra=["--scenario", "walk"]):
        g = s.gcs
        assert g.command(512, 242) == 0
        assert abs(g.wait("HOME_POSITION").latitude - (-319804000)) < 2
        g.conn.mav.param_request_read_send(1, 1, b"WPNAV_SPEED", -1)
        assert g.wait("PARAM_VALUE", lambda m: m.param_id == "WPNAV_SPEED").param_value == 500


def test_tcpin_endpoint_serves_a_tcp_client():
    port = free_tcp_port()
    proc = subprocess.Popen(
        [*CHASECAM, "sitl", "--quiet", "--speedup", "5", "--out", f"tcpin:127.0.0.1:{port}"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    conn = None
    try:
        end = time.monotonic() + 20
        while conn is None:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    pass
                conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255)
            except OSError:
                assert time.monotonic() < end, "tcpin endpoint never listened"
                proc.poll()
                assert proc.returncode is None
                time.sleep(0.1)  # waiting for the process to open its socket, not for sim time
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
        assert hb is not None and hb.autopilot == 3
        conn.mav.command_long_send(1, 1, 511, 0, 30, 100000, 0, 0, 0, 0, 0)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=10)
        assert ack is not None and ack.result == 0
    finally:
        proc.kill()
        proc.wait(timeout=10)
        if conn is not None:
            conn.close()


def _attitude_stamps(g, hz: float, until_ms: int, timeout_s: float = 30.0) -> list[int]:
    """ATTITUDE time stamps until ``until_ms`` of vehicle time, re-requesting the stream
    (a lossy radio may drop the request)."""
    stamps: list[int] = []
    end = time.monotonic() + timeout_s
    next_req = 0.0
    while not stamps or stamps[-1] < until_ms:
        assert time.monotonic() < end, f"only {len(stamps)} ATTITUDE messages"
        if time.monotonic() >= next_req:
            next_req = time.monotonic() + 0.3
            g.conn.mav.request_data_stream_send(1, 1, 10, int(hz), 1)  # EXTRA1: ATTITUDE
        m = g.recv(timeout=0.1)
        if m is not None and m.get_type() == "ATTITUDE":
            stamps.append(m.time_boot_ms)
    return stamps


def test_radio_loss_drops_about_that_share_of_packets(tmp_path):
    for s in start_sitl(tmp_path, extra=["--radio-loss", "50"]):
        first = _attitude_stamps(s.gcs, 20, 0)[0]  # the stream may start late (lost requests)
        stamps = _attitude_stamps(s.gcs, 20, first + 11000)
        stamps = [t for t in stamps if t >= first + 1000]  # steady stream only: 10 s of it
        expected = (stamps[-1] - stamps[0]) / 1000.0 * 20 + 1
        assert 0.3 < len(stamps) / expected < 0.7, (len(stamps), expected)


def test_radio_outage_silences_the_link_for_its_window(tmp_path):
    for s in start_sitl(tmp_path, extra=["--radio-outage", "3-8"]):
        stamps = _attitude_stamps(s.gcs, 10, 10000)
        assert not any(3000 <= t < 8000 for t in stamps)
        assert any(t < 3000 for t in stamps) and any(t >= 8000 for t in stamps)
