"""The world's MJPEG server: every viewer gets the newest frame; a stuck one blocks nobody."""

from __future__ import annotations

import re
import socket
import threading
import time

from chasecam.sim.mjpeg import FrameSlot, JpegFrame, MjpegServer


def _read_seqs(sock: socket.socket, n: int, timeout_s: float = 5.0) -> list[int]:
    buf, end = b"", time.monotonic() + timeout_s
    while time.monotonic() < end:
        seqs = [int(x) for x in re.findall(rb"X-Frame-Seq: (\d+)", buf)]
        if len(seqs) >= n:
            return seqs
        buf += sock.recv(1 << 20)
    raise AssertionError(f"fewer than {n} parts within {timeout_s} s")


def test_a_stuck_viewer_never_blocks_the_renderer_nor_the_other_viewers():
    slot = FrameSlot()
    server = MjpegServer("127.0.0.1", 0, slot)
    server.start()
    payload = bytes(200_000)  # big parts: the stuck viewer's socket fills at once
    worst = [0.0]
    stop = threading.Event()

    def render() -> None:
        seq = 0
        while not stop.wait(0.01):
            seq += 1
            t = time.perf_counter()
            slot.publish(JpegFrame(payload, time.time(), seq))
            worst[0] = max(worst[0], time.perf_counter() - t)

    t = threading.Thread(target=render, daemon=True)
    t.start()
    request = b"GET /camera.mjpg HTTP/1.1\r\nHost: x\r\n\r\n"
    try:
        stuck = socket.create_connection(("127.0.0.1", server.port), timeout=5)
        stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stuck.sendall(request)  # and never reads
        viewers = [
            socket.create_connection(("127.0.0.1", server.port), timeout=5) for _ in range(2)
        ]
        for v in viewers:
            v.sendall(request)
        for v in viewers:
            seqs = _read_seqs(v, 20)
            assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
        assert worst[0] < 0.05  # publish only swaps a reference
        for v in (*viewers, stuck):
            v.close()
    finally:
        stop.set()
        t.join(timeout=2)
        server.stop()


def test_the_snapshot_is_the_newest_frame_with_its_stamp_headers():
    slot = FrameSlot()
    server = MjpegServer("127.0.0.1", 0, slot)
    server.start()
    try:
        slot.publish(JpegFrame(b"\xff\xd8old\xff\xd9", 1.5, 1))
        slot.publish(JpegFrame(b"\xff\xd8new\xff\xd9", 1766318400.123456, 2))
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
            s.sendall(b"GET /snapshot.jpg HTTP/1.1\r\nHost: x\r\n\r\n")
            data = b""
            while not data.endswith(b"\xff\xd9"):
                chunk = s.recv(65536)
                if not chunk:
                    break
                data += chunk
        assert b"X-Timestamp: 1766318400.123456\r\n" in data
        assert b"X-Frame-Seq: 2\r\n" in data and data.endswith(b"new\xff\xd9")
    finally:
        server.stop()
