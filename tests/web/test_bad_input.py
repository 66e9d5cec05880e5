"""Hostile and broken input to the page's server: refused with the right status, no crash,
the chase unaffected. Against the live chase of conftest.py, over loopback."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import httpx
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from chasecam.msgs import topics as T
from chasecam.web.commands import CommandError, validate
from chasecam.web.security import HostPolicy, Tokens


@pytest.fixture
def client(live):
    with httpx.Client(base_url=live.base, timeout=10.0) as c:
        yield c


def post(client, live, body, token=None, headers=None):
    h = {"Authorization": f"Bearer {token or live.token}", "Content-Type": "application/json"}
    h.update(headers or {})
    data = body if isinstance(body, bytes | str) else json.dumps(body)
    return client.post("/api/command", content=data, headers=h)


def raw(live, data: bytes) -> bytes:
    with socket.create_connection(("127.0.0.1", live.server.port), timeout=5) as s:
        s.sendall(data)
        out = b""
        try:
            while chunk := s.recv(4096):
                out += chunk
        except TimeoutError:
            pass
        return out


def chase_state(live):
    sup = live.sim.companion.supervisor
    return sup.state, sup.subject.track_id if sup.subject else None


def test_no_token_is_401_and_a_wrong_one_403_on_every_endpoint(client, live) -> None:
    for path in ("/", "/api/state", "/frame.jpg", "/video.mjpg"):
        assert client.get(path).status_code == 401, path
        assert client.get(path, params={"token": "x" * 32}).status_code == 403, path
    assert post(client, live, {"cmd": "rtl"}, token="wrong").status_code == 403
    r = client.post("/api/command", json={"cmd": "rtl"})
    assert r.status_code == 401


def test_a_viewer_token_may_watch_but_not_command(client, live) -> None:
    assert client.get("/api/state", params={"token": live.viewer}).json()["role"] == "viewer"
    r = post(client, live, {"cmd": "stop"}, token=live.viewer)
    assert r.status_code == 403 and "read-only" in r.json()["text"]


def test_a_foreign_origin_or_host_is_refused(client, live) -> None:
    before = chase_state(live)
    r = post(client, live, {"cmd": "stop"}, headers={"Origin": "http://evil.example"})
    assert r.status_code == 403
    r = client.get("/api/state", params={"token": live.token}, headers={"Host": "evil.example"})
    assert r.status_code == 400  # DNS rebinding
    origin = f"http://127.0.0.1:{live.server.port}"
    r = post(client, live, {"cmd": "select", "args": {"u": 1, "v": 1}}, headers={"Origin": origin})
    assert r.status_code == 409  # same origin: accepted, and refused by the pipeline
    assert chase_state(live) == before


@pytest.mark.parametrize(
    ("body", "ctype", "status"),
    [
        (b"{not json", "application/json", 400),
        (b"[1, 2]", "application/json", 400),
        (b'{"cmd": "arm_and_fly_away"}', "application/json", 400),
        (b'{"cmd": "rtl", "args": {"now": 1}}', "application/json", 400),
        (b'{"cmd": "select", "args": {"u": NaN, "v": 3}}', "application/json", 400),
        (b'{"cmd": "select", "args": {"u": true, "v": 3}}', "application/json", 400),
        (b'{"cmd": "select", "args": {"u": 9000, "v": 3}}', "application/json", 400),
        (
            b'{"cmd": "select_box", "args": {"x": 600, "y": 0, "w": 100, "h": 50}}',
            "application/json",
            400,
        ),
        (b'{"cmd": "select", "args": {"u": 1, "v": 1, "seq": 1.5}}', "application/json", 400),
        (b'{"cmd": "rtl", "extra": 1}', "application/json", 400),
        (b'{"cmd": "rtl"}', "text/plain", 415),
        (b'{"cmd": "rtl", "pad": "' + b"x" * 5000 + b'"}', "application/json", 413),
    ],
)
def test_malformed_or_unknown_commands_are_refused_with_400s(client, live, body, ctype, status):
    before = chase_state(live)
    r = post(client, live, body, headers={"Content-Type": ctype})
    assert r.status_code == status, r.text
    assert r.json()["ok"] is False
    assert chase_state(live) == before


def test_malformed_http_is_answered_400_and_the_server_lives_on(client, live) -> None:
    assert raw(live, b"GARBAGE\r\n\r\n").startswith(b"HTTP/1.1 400")
    huge = b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nX: " + b"a" * 70000
    assert raw(live, huge + b"\r\n\r\n")[:12] in (b"HTTP/1.1 400", b"HTTP/1.1 401", b"HTTP/1.1 431")
    assert raw(live, b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03" + bytes(64)).startswith(
        b"HTTP/1.1 400"
    )  # a TLS hello to a plain-HTTP port
    assert client.get("/api/state", params={"token": live.token}).status_code == 200


def ws_url(live, token):
    return f"ws://127.0.0.1:{live.server.port}/ws?token={token}"


def test_websocket_needs_the_token_and_the_pages_origin(live) -> None:
    for token, origin in (("", None), ("wrong", None), (live.token, "http://evil.example")):
        hdr = {"Origin": origin} if origin else None
        with pytest.raises(InvalidStatus) as e:
            connect(ws_url(live, token), additional_headers=hdr, open_timeout=5)
        assert e.value.response.status_code == 403
    with connect(ws_url(live, live.viewer), open_timeout=5) as ws:
        assert json.loads(ws.recv(5))["role"] == "viewer"
        ws.send(json.dumps({"cmd": "rtl"}))
        replies = [json.loads(ws.recv(5)) for _ in range(20)]
        assert any(m.get("type") == "error" and "read-only" in m["text"] for m in replies)


def test_malformed_websocket_payloads_get_errors_then_the_socket_is_closed(live) -> None:
    before = chase_state(live)
    origin = f"http://127.0.0.1:{live.server.port}"
    with connect(ws_url(live, live.token), additional_headers={"Origin": origin}) as ws:
        for bad in ("not json", b"\x00\x01binary", '{"cmd": "self_destruct"}', "[]", "{}"):
            ws.send(bad)
        errors, telemetry = [], 0
        end = time.monotonic() + 10
        while len(errors) < 5 and time.monotonic() < end:
            m = json.loads(ws.recv(5))
            if m.get("type") == "error":
                errors.append(m["text"])
            else:
                telemetry += 1
        assert len(errors) == 5 and telemetry >= 0
        end = time.monotonic() + 10
        # a client that keeps sending junk is dropped: the close can come while it is still
        # sending (CI saw the server close before the 30th) or while it reads
        with pytest.raises(ConnectionClosed):
            for _ in range(30):
                ws.send("junk")
            while time.monotonic() < end:
                ws.recv(5)
        assert time.monotonic() < end
    assert chase_state(live) == before


FLOOD = """
import json, re, socket, sys, threading
port, token, n, k = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
body = b'{"cmd": "select", "args": {"u": 5, "v": 5}}'
get = f"GET /api/state?token={token} HTTP/1.1\\r\\nHost: 127.0.0.1\\r\\n\\r\\n".encode()
post = (f"POST /api/command HTTP/1.1\\r\\nHost: 127.0.0.1\\r\\nAuthorization: Bearer {token}"
        f"\\r\\nContent-Type: application/json\\r\\nContent-Length: {len(body)}\\r\\n\\r\\n"
        ).encode() + body
codes, lock = {"dropped": 0}, threading.Lock()
def hammer(m, chunk=100):
    # pipelined HTTP/1.1 requests, 100 to a connection; the server may close it early
    # (a client that ignores 429s): what it did not answer counts as dropped
    for start in range(0, m, chunk):
        reqs = [get if i % 2 else post for i in range(start, min(m, start + chunk))]
        reqs[-1] = get.replace(b"\\r\\n\\r\\n", b"\\r\\nConnection: close\\r\\n\\r\\n")
        s = socket.create_connection(("127.0.0.1", port), timeout=60)
        try:
            s.sendall(b"".join(reqs))
        except OSError:
            pass
        data = b""
        try:
            while part := s.recv(1 << 16):
                data += part
        except OSError:
            pass
        s.close()
        found = re.findall(rb"HTTP/1.1 (\\d{3}) ", data)
        with lock:
            for c in found:
                codes[c.decode()] = codes.get(c.decode(), 0) + 1
            codes["dropped"] += len(reqs) - len(found)
ts = [threading.Thread(target=hammer, args=(n // k,)) for _ in range(k)]
[t.start() for t in ts]
[t.join() for t in ts]
print(json.dumps(codes))
"""


def pace(live, seconds: float) -> float:
    """Simulated seconds per wall second over the next ``seconds``."""
    t0, w0 = live.sim.t_s, time.monotonic()
    time.sleep(seconds)
    return (live.sim.t_s - t0) / (time.monotonic() - w0)


def test_a_flood_of_10000_requests_is_bounded_and_the_chase_goes_on(live) -> None:
    # The flood comes from another process, as it would from another machine: in this one
    # only the page's server thread competes with the pipeline (which here carries the
    # simulator and its renderer too).
    sup = live.sim.companion.supervisor
    state0, subject0 = chase_state(live)
    before = pace(live, 4.0)
    gaps: list[float] = []
    last = [time.monotonic()]

    def on_frame(_f) -> None:  # runs on the pipeline thread
        now = time.monotonic()
        gaps.append(now - last[0])
        last[0] = now

    live.sim.companion.bus.subscribe(T.FRAME, on_frame)
    t_sim0, wall0 = live.sim.t_s, time.monotonic()
    out = subprocess.run(
        [sys.executable, "-c", FLOOD, str(live.server.port), live.token, "10000", "10"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    wall = time.monotonic() - wall0
    during = (live.sim.t_s - t_sim0) / wall
    frames = len(gaps)
    codes = json.loads(out.stdout)
    dropped = codes.pop("dropped")
    codes = {int(k): v for k, v in codes.items()}
    assert sum(codes.values()) + dropped == 10_000
    assert set(codes) <= {200, 409, 429, 503}, codes
    # the rate limits did the refusing: 429s, then the connection is closed
    assert codes.get(429, 0) + dropped > 8000 and codes.get(429, 0) > 1000, (codes, dropped)
    assert live.sim.companion.bus.errors == []
    # the pipeline kept going at much its own pace, with no stall, and kept its subject
    assert during >= 0.6 * before, (during, before, codes, wall)
    assert frames >= 15 * wall and max(gaps[1:]) < 1.0, (frames, wall, max(gaps[1:]))
    assert (sup.state, sup.subject.track_id) == (state0, subject0)
    time.sleep(1.0)  # the buckets refill: the page works again
    r = httpx.get(f"{live.base}/api/state", params={"token": live.token})
    assert r.status_code == 200


def test_validation_refuses_what_the_page_would_never_send() -> None:
    for obj in (None, 3, {"cmd": 3}, {"cmd": "select", "args": []}, {"cmd": "select"}):
        with pytest.raises(CommandError):
            validate(obj, 640, 480)
    assert validate({"cmd": "select", "args": {"u": 1, "v": 2, "seq": 7}}, 640, 480) == (
        "select",
        {"u": 1.0, "v": 2.0, "seq": 7.0},
    )


def test_tokens_and_hosts() -> None:
    t = Tokens()
    assert t.operator != t.viewer and len(t.operator) >= 32
    assert (t.role(t.operator), t.role(t.viewer), t.role("x"), t.role(None)) == (
        "operator",
        "viewer",
        None,
        None,
    )
    loop = HostPolicy("127.0.0.1")
    assert loop.host_ok("127.0.0.1:8080") and loop.host_ok("localhost:8080")
    assert not loop.host_ok("192.168.1.5:8080") and not loop.host_ok("evil.example:8080")
    field = HostPolicy("0.0.0.0", frozenset({"drone.local"}))
    assert field.host_ok("192.168.1.5:8080") and field.host_ok("drone.local:8080")
    assert not field.host_ok("evil.example") and not field.host_ok(None)
    assert loop.origin_ok(None, "127.0.0.1:8080")
    assert loop.origin_ok("http://127.0.0.1:8080", "127.0.0.1:8080")
    assert not loop.origin_ok("http://127.0.0.1:9999", "127.0.0.1:8080")
