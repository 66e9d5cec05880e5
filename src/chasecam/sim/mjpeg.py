"""An IP camera's MJPEG-over-HTTP server, from the standard library.

``GET /camera.mjpg`` answers ``multipart/x-mixed-replace; boundary=chasecamframe``; every
part is one JPEG with the headers::

    --chasecamframe
    Content-Type: image/jpeg
    Content-Length: 41234
    X-Timestamp: 1766318400.123456      capture time, Unix epoch seconds (µs)
    X-Frame-Seq: 42                     frame sequence number (gaps: frames not rendered)

``GET /snapshot.jpg`` returns the newest frame once (with the same X- headers), 503 before
the first. Any number of viewers: each waits for a frame newer than the one it sent last
and sends the newest, so a slow viewer skips frames and never holds up the renderer
(:meth:`FrameSlot.publish` only swaps a reference under a lock).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

BOUNDARY = "chasecamframe"
VIEWER_TIMEOUT_S = 10.0  # a viewer whose socket takes longer than this to accept a write is dropped


@dataclass(frozen=True)
class JpegFrame:
    """One encoded frame and its capture time (Unix epoch s) and sequence number."""

    jpeg: bytes
    capture_unix_s: float
    seq: int


class FrameSlot:
    """The newest frame, shared by the renderer (writer) and every viewer (readers)."""

    def __init__(self) -> None:
        self._frame: JpegFrame | None = None
        self._cv = threading.Condition()
        self.closed = False

    def publish(self, frame: JpegFrame) -> None:
        """Make ``frame`` the newest; wakes every waiting viewer. Never blocks on them."""
        with self._cv:
            self._frame = frame
            self._cv.notify_all()

    def latest(self) -> JpegFrame | None:
        """The newest frame, or None before the first."""
        with self._cv:
            return self._frame

    def wait_newer(self, seq: int, timeout_s: float) -> JpegFrame | None:
        """The newest frame if its ``seq`` is above ``seq``, waiting up to ``timeout_s``."""
        with self._cv:
            self._cv.wait_for(
                lambda: self.closed or (self._frame is not None and self._frame.seq > seq),
                timeout_s,
            )
            f = self._frame
            return f if f is not None and f.seq > seq and not self.closed else None

    def close(self) -> None:
        """Wake and end every viewer."""
        with self._cv:
            self.closed = True
            self._cv.notify_all()


def part_headers(f: JpegFrame) -> bytes:
    """The headers of one multipart part (boundary line included, blank line after)."""
    return (
        f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(f.jpeg)}\r\n"
        f"X-Timestamp: {f.capture_unix_s:.6f}\r\nX-Frame-Seq: {f.seq}\r\n\r\n"
    ).encode("ascii")


def _handler(slot: FrameSlot) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "chasecam-world/1"
        timeout = VIEWER_TIMEOUT_S

        def log_message(self, format: str, *args: object) -> None:  # noqa: A002
            pass  # quiet: a camera does not log every viewer

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            path = self.path.split("?", 1)[0]
            if path == "/camera.mjpg":
                self._stream()
            elif path == "/snapshot.jpg":
                self._snapshot()
            elif path == "/":
                body = b'<html><body><img src="/camera.mjpg"></body></html>\n'
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)
            else:
                self.send_error(404, "try /camera.mjpg or /snapshot.jpg")

        def _snapshot(self) -> None:
            f = slot.latest()
            if f is None:
                self.send_error(503, "no frame yet: waiting for the vehicle's pose")
                return
            self.send_response(200)
            self.send_header("Content-Type", "image/jpeg")
            self.send_header("Content-Length", str(len(f.jpeg)))
            self.send_header("X-Timestamp", f"{f.capture_unix_s:.6f}")
            self.send_header("X-Frame-Seq", str(f.seq))
            self.send_header("Cache-Control", "no-cache")
            self.end_headers()
            self.wfile.write(f.jpeg)

        def _stream(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
            self.send_header("Cache-Control", "no-cache")
            self.send_header("Connection", "close")
            self.end_headers()
            seq = -1
            try:
                while not slot.closed:
                    f = slot.wait_newer(seq, 1.0)
                    if f is None:
                        continue
                    seq = f.seq
                    self.wfile.write(part_headers(f) + f.jpeg + b"\r\n")
                    self.wfile.flush()
            except (OSError, ValueError):
                pass  # the viewer went away (or was too slow): its thread ends
            self.close_connection = True

    return Handler


class MjpegServer:
    """ThreadingHTTPServer serving a :class:`FrameSlot` (see the module docstring).

    Parameters
    ----------
    host, port : str, int
        Where to listen (port 0 picks a free one; see ``port`` after construction).
    slot : FrameSlot
        What to serve.
    """

    def __init__(self, host: str, port: int, slot: FrameSlot) -> None:
        self.slot = slot
        self.httpd = ThreadingHTTPServer((host, port), _handler(slot))
        self.httpd.daemon_threads = True
        self.host = host
        self.port = int(self.httpd.server_address[1])
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """The stream's URL."""
        return f"http://{self.host}:{self.port}/camera.mjpg"

    def start(self) -> None:
        """Serve on a background thread."""
        self._thread = threading.Thread(
            target=self.httpd.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop serving and end every viewer."""
        self.slot.close()
        self.httpd.shutdown()
        self.httpd.server_close()
        if self._thread is not None:
            self._thread.join(timeout=3.0)
