"""Transports over real loopback sockets: connection strings, UDP replies, TCP reconnects."""

import socket
import time

import pytest

from chasecam.link.transport import (
    ConnectionStringError,
    Endpoint,
    Transport,
    load_signing_key,
    parse_connection,
)


def _free_port(kind=socket.SOCK_DGRAM):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _until(fn, timeout_s=3.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        got = fn()
        if got:
            return got
        time.sleep(0.005)
    return fn()


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("/dev/ttyAMA0,921600", Endpoint("serial", device="/dev/ttyAMA0", baud=921600)),
        ("/dev/ttyACM0", Endpoint("serial", device="/dev/ttyACM0", baud=57600)),
        ("serial:/dev/ttyUSB0:115200", Endpoint("serial", device="/dev/ttyUSB0", baud=115200)),
        ("udpin:0.0.0.0:14550", Endpoint("udpin", "0.0.0.0", 14550)),
        ("udp::14550", Endpoint("udpin", "0.0.0.0", 14550)),
        ("udpout:127.0.0.1:14551", Endpoint("udpout", "127.0.0.1", 14551)),
        ("tcp:127.0.0.1:5760", Endpoint("tcp", "127.0.0.1", 5760)),
        ("tcpin:0.0.0.0:5762", Endpoint("tcpin", "0.0.0.0", 5762)),
    ],
)
def test_connection_strings_are_read_as_users_write_them(text, want):
    assert parse_connection(text) == want


@pytest.mark.parametrize("text", ["", "bogus", "udpin:host", "tcp:1.2.3.4:99999", "/dev/x,fast"])
def test_a_bad_connection_string_says_which_forms_are_allowed(text):
    with pytest.raises(ConnectionStringError, match="udpin|HOST:PORT|baud|empty"):
        parse_connection(text)


def test_udpin_receives_a_datagram_and_replies_to_its_sender():
    port = _free_port()
    t = Transport(f"udpin:127.0.0.1:{port}")
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.settimeout(2.0)
    try:
        peer.sendto(b"\xfdhello", ("127.0.0.1", port))
        assert _until(t.read) == b"\xfdhello"
        t.write([b"one", b"two"])
        assert peer.recvfrom(100)[0] == b"one"  # one datagram per packet
        assert peer.recvfrom(100)[0] == b"two"
    finally:
        peer.close()
        t.close()


def test_udpin_drops_what_it_cannot_send_before_anyone_spoke():
    t = Transport(f"udpin:127.0.0.1:{_free_port()}")
    t.write([b"x"])
    assert t.tx_dropped == 1 and t.tx_packets == 0
    t.close()


def test_a_tcp_client_reconnects_after_the_server_drops_it_and_comes_back():
    port = _free_port(socket.SOCK_STREAM)
    lines = []
    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", port))
    srv.listen(1)
    srv.settimeout(3.0)
    t = Transport(f"tcp:127.0.0.1:{port}", log=lines.append)
    try:
        conn, _ = srv.accept()
        conn.sendall(b"abc")
        assert _until(t.read) == b"abc"
        conn.close()  # the link drops
        assert _until(lambda: (t.read(), not t.connected)[1])
        assert any("closed" in x for x in lines)
        assert _until(lambda: (t.read(), t.connected)[1])  # it comes back by itself
        conn2, _ = srv.accept()
        conn2.settimeout(2.0)
        t.write([b"ping"])
        assert conn2.recv(10) == b"ping"
        assert t.reconnects == 1
        conn2.close()
    finally:
        srv.close()
        t.close()


def test_a_tcp_server_takes_a_client_and_the_next_one_after_it_leaves():
    port = _free_port(socket.SOCK_STREAM)
    t = Transport(f"tcpin:127.0.0.1:{port}")
    try:
        for payload in (b"first", b"second"):
            c = socket.create_connection(("127.0.0.1", port), timeout=2.0)
            c.sendall(payload)
            assert _until(t.read) == payload
            c.close()
            _until(lambda: (t.read(), not t.connected)[1])
    finally:
        t.close()


def test_a_missing_serial_port_is_reported_and_retried_without_raising(tmp_path):
    lines = []
    dev = tmp_path / "ttyUSB9"
    t = Transport(f"{dev},115200", log=lines.append)
    assert not t.connected and t.read() == b""
    t.write([b"x"])
    assert t.tx_dropped == 1
    assert any("does not exist" in x for x in lines)
    t.close()


def test_signing_keys_are_read_as_hex_raw_bytes_or_a_passphrase(tmp_path):
    import hashlib

    hexfile = tmp_path / "k.hex"
    hexfile.write_text("ab" * 32 + "\n")
    assert load_signing_key(hexfile) == bytes([0xAB]) * 32
    raw = tmp_path / "k.bin"
    raw.write_bytes(bytes(range(32)))
    assert load_signing_key(raw) == bytes(range(32))
    pw = tmp_path / "k.txt"
    pw.write_text("correct horse\n")
    assert load_signing_key(pw) == hashlib.sha256(b"correct horse").digest()
    with pytest.raises(FileNotFoundError):
        load_signing_key(tmp_path / "none")
