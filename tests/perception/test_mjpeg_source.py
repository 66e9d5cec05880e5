"""The MJPEG-over-HTTP camera source against a real server on loopback."""

from __future__ import annotations

import socket
import threading
import time

import cv2
import numpy as np
import pytest

from chasecam.perception.grabber import Grabber
from chasecam.perception.sources import CameraError, MjpegHttpSource, open_source
from chasecam.sim.mjpeg import FrameSlot, JpegFrame, MjpegServer


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Camera:
    """An MJPEG server publishing a numbered grey image at 50 Hz, stamped ``age_s`` ago."""

    def __init__(self, port: int, age_s: float = 0.0, first_seq: int = 1) -> None:
        self.slot = FrameSlot()
        self.server = MjpegServer("127.0.0.1", port, self.slot)
        self.age_s = age_s
        self.seq = first_seq - 1
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.02):
            self.seq += 1
            img = np.full((48, 64, 3), self.seq % 250, np.uint8)
            jpg = cv2.imencode(".jpg", img)[1].tobytes()
            self.slot.publish(JpegFrame(jpg, time.time() - self.age_s, self.seq))

    def __enter__(self) -> _Camera:
        self.server.start()
        self._t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._t.join(timeout=2)
        self.server.stop()


def _frames(g: Grabber, n: int, timeout_s: float = 5.0) -> list:
    out, end = [], time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < end:
        f = g.get(0.2)
        if f is not None:
            out.append(f)
    return out


def test_the_grabber_reads_mjpeg_parts_stamped_with_their_capture_time_on_its_clock():
    port = _free_port()
    with _Camera(port, age_s=0.5):
        src = open_source(f"http://127.0.0.1:{port}/camera.mjpg", clock=time.monotonic)
        assert isinstance(src, MjpegHttpSource)
        g = Grabber(src)
        g.start()
        try:
            frames = _frames(g, 10)
        finally:
            g.stop()
    assert len(frames) == 10
    stamps = [f.stamp_s for f in frames]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    # captured 0.5 s before it was sent: the stamp says so, on the monotonic clock
    age = time.monotonic() - stamps[-1]
    assert 0.45 < age < 0.8
    assert frames[-1].image.shape == (48, 64, 3)


def test_the_mjpeg_source_reconnects_after_the_server_restarts():
    port = _free_port()
    src = MjpegHttpSource(f"http://127.0.0.1:{port}/camera.mjpg", timeout_s=0.5)
    g = Grabber(src, stall_timeout_s=10.0)
    with _Camera(port):
        g.start()
        assert len(_frames(g, 3)) == 3
    # the server is gone; a new one (new frame numbers) comes up on the same port
    with _Camera(port, first_seq=1000) as cam2:
        end = time.monotonic() + 10.0
        while src.reconnects == 0 and time.monotonic() < end:
            time.sleep(0.05)
        got = _frames(g, 3)
        seq_now = cam2.seq
    g.stop()
    assert src.reconnects >= 1
    assert len(got) == 3
    assert seq_now >= 1000
    assert g.error is None


def test_a_missing_mjpeg_server_is_a_camera_error_naming_the_uri():
    uri = f"http://127.0.0.1:{_free_port()}/camera.mjpg"
    with pytest.raises(CameraError) as exc:
        MjpegHttpSource(uri).open()
    assert uri in str(exc.value)
    assert "cannot connect" in str(exc.value)
    g = Grabber(MjpegHttpSource(uri))
    g.start()
    assert not g.wait_captured(1, 3.0)
    g.stop()
    assert g.error is not None and uri in str(g.error)


def test_a_server_that_is_not_mjpeg_is_a_camera_error_saying_so():
    port = _free_port()
    with _Camera(port) as cam:
        end = time.monotonic() + 5.0
        while cam.slot.latest() is None and time.monotonic() < end:
            time.sleep(0.02)
        with pytest.raises(CameraError, match="not an MJPEG stream"):
            MjpegHttpSource(f"http://127.0.0.1:{port}/snapshot.jpg").open()
