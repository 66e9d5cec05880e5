"""``chasecam fly`` as a real process, fed 10⁵ hostile frames from the flight controller's
side over UDP: it does not crash and builds no setpoint from them."""

import math
import random
import socket
import time

from fly_harness import free_udp_port, spawn, stop
from pymavlink.dialects.v20 import ardupilotmega as mavlink


class Sink:
    def __init__(self):
        self.data = []

    def write(self, b):
        self.data.append(bytes(b))


def _hostile(rng: random.Random, mav: mavlink.MAVLink, sink: Sink, n: int) -> list[bytes]:
    """``n`` frames: random bytes, truncated packets and valid-CRC messages that cannot be true."""
    out: list[bytes] = []
    t_boot = [10_000]
    makers = [
        lambda: mav.attitude_send(t_boot[0], math.nan, 0.0, math.inf, 0, 0, 0),
        lambda: mav.attitude_send(t_boot[0], 1e30, -1e30, 7.0, 0, 0, 0),
        lambda: mav.global_position_int_send(
            t_boot[0], 2_100_000_000, -2_000_000_000, 0, 0, 0, 0, 0, 0
        ),
        lambda: mav.global_position_int_send(rng.randrange(2**32), 0, 0, 0, 0, 0, 0, 0, 0),
        lambda: mav.home_position_send(
            -2_000_000_000, 2_100_000_000, -(2**31), 0, 0, 0, [0, 0, 0, 0], 0, 0, 0
        ),
        lambda: mav.gimbal_device_attitude_status_send(
            0, 0, t_boot[0], 0, [math.nan] * 4, 0, 0, 0, 0
        ),
        lambda: mav.extended_sys_state_send(rng.randrange(256), rng.randrange(256)),
        lambda: mav.sys_status_send(
            *(rng.randrange(2**31) for _ in range(3)), 0, 0, -1, -1, 0, 0, 0, 0, 0, 0
        ),
        lambda: mav.command_ack_send(rng.randrange(65536), rng.randrange(256)),
        lambda: mav.timesync_send(rng.randrange(2**62), rng.randrange(2**62)),
        lambda: mav.ekf_status_report_send(rng.randrange(65536), math.nan, math.inf, -1e30, 0, 0),
        lambda: mav.statustext_send(
            rng.randrange(256), bytes(rng.randrange(256) for _ in range(50))
        ),
        lambda: mav.gps_raw_int_send(0, rng.randrange(256), 2_100_000_000, 0, 0, 0, 0, 0, 0, 255),
    ]
    for k in range(n):
        kind = k % 4
        if kind == 0:
            out.append(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))))
            continue
        rng.choice(makers)()
        pkt = sink.data.pop()
        if kind == 1:  # truncated or with a flipped byte
            cut = rng.randrange(1, len(pkt))
            pkt = (
                pkt[:cut]
                if rng.random() < 0.5
                else pkt[:cut] + bytes([pkt[cut] ^ 0xFF]) + pkt[cut + 1 :]
            )
        if kind == 3:
            t_boot[0] -= rng.randrange(1, 10_000_000)  # time going backwards (and wrapping)
            t_boot[0] %= 2**32
        out.append(pkt)
    return out


def test_a_hundred_thousand_hostile_frames_do_not_crash_fly_or_produce_a_setpoint(tmp_path):
    port = free_udp_port()
    fly = spawn(
        [
            "fly",
            "--connect",
            f"udpin:127.0.0.1:{port}",
            "--camera",
            "/dev/video99",
            "--set",
            "consent.takeoff=true",
            "--log-level",
            "info",
        ],
        tmp_path / "fly.log",
    )
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.0)
    sink = Sink()
    mav = mavlink.MAVLink(sink, srcSystem=1, srcComponent=1)
    rng = random.Random(7)
    from_fly: list[bytes] = []
    try:
        time.sleep(1.0)
        frames = _hostile(rng, mav, sink, 100_000)
        sent = 0
        for k, f in enumerate(frames):
            if k % 2000 == 0:  # a real autopilot's heartbeat, armed in GUIDED, in the flood
                mav.heartbeat_send(2, 3, 217, 4, 4)
                sock.sendto(sink.data.pop(), ("127.0.0.1", port))
                time.sleep(0.02)
                while True:
                    try:
                        from_fly.append(sock.recvfrom(65536)[0])
                    except BlockingIOError:
                        break
            sock.sendto(f, ("127.0.0.1", port))
            sent += 1
        time.sleep(1.0)
        assert fly.poll() is None, "fly died under hostile traffic"
        while True:
            try:
                from_fly.append(sock.recvfrom(65536)[0])
            except BlockingIOError:
                break
    finally:
        code = stop(fly)
        sock.close()
    assert code == 0
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    msgs = [m for d in from_fly for m in (rx.parse_buffer(d) or []) if m.get_type() != "BAD_DATA"]
    kinds = {m.get_type() for m in msgs}
    assert "HEARTBEAT" in kinds  # alive and talking
    assert not kinds & {"SET_POSITION_TARGET_GLOBAL_INT", "SET_POSITION_TARGET_LOCAL_NED"}
    log = (tmp_path / "fly.log").read_text()
    assert "Traceback" not in log
    assert "summary: link rx" in log
    assert sent == 100_000
