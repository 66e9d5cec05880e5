"""Camera sources behind one interface, chosen by a URI string.

=====================================  ==============================================
URI                                    source
=====================================  ==============================================
``v4l2:/dev/video0``, ``/dev/video0``  a V4L2 device (``cv2.CAP_V4L2``)
``0``, ``v4l2:0``                      a V4L2 device by index
``file:clip.mp4``, ``clip.mp4``        a video file (FFmpeg)
``rtsp://host/stream``                 an RTSP stream (FFmpeg)
``http://host:port/camera.mjpg``       an MJPEG-over-HTTP IP camera (:class:`MjpegHttpSource`,
                                       capture time from each part's ``X-Timestamp``)
``gst:... ! appsink``                  a GStreamer pipeline (needs OpenCV with GStreamer)
``sim:``                               frames pushed in by the simulator (:class:`SimSource`)
=====================================  ==============================================

Every source has ``open()`` (raises :class:`CameraError` naming the URI and the reason)
and ``read()`` (returns ``(image, capture_stamp_s)`` or None when no frame came). A file
that has ended, a device that went away and a stream that stopped all read as None; the
grabber (``perception.grabber``) turns that into one error line and an ``Event``.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO, Protocol
from urllib.parse import urlsplit

import cv2
import numpy as np
from numpy.typing import NDArray


class CameraError(RuntimeError):
    """A camera could not be opened or stopped delivering; the message names URI and reason."""

    def __init__(self, uri: str, reason: str) -> None:
        super().__init__(f"camera {uri!r}: {reason}")
        self.uri = uri
        self.reason = reason


class CameraSource(Protocol):
    """Anything that yields BGR images with their capture times."""

    uri: str
    is_live: bool  # live sources drop stale frames; files and the simulator do not

    def open(self) -> None:
        """Open the device; raises CameraError with the reason if it cannot."""
        ...

    def read(self) -> tuple[NDArray[np.uint8], float] | None:
        """The next image (H, W, 3) uint8 BGR and its capture time (s), or None if none came."""
        ...

    def close(self) -> None:
        """Release the device (idempotent)."""
        ...


def gstreamer_available() -> bool:
    """Whether this OpenCV build can open GStreamer pipelines."""
    for line in cv2.getBuildInformation().splitlines():
        if line.strip().startswith("GStreamer:"):
            return line.split(":", 1)[1].strip().upper().startswith("YES")
    return False


class OpenCvSource:
    """A ``cv2.VideoCapture`` on a device, file, RTSP URL or GStreamer pipeline.

    Parameters
    ----------
    uri : str
        As the user wrote it (kept for messages).
    target : str or int
        What is handed to ``cv2.VideoCapture``.
    api : int
        OpenCV backend (``cv2.CAP_V4L2``, ``cv2.CAP_FFMPEG``, ``cv2.CAP_GSTREAMER``).
    is_live : bool
        True for devices and streams; False for files (every frame is wanted).
    clock : callable, optional
        Returns the pipeline time (s) at which a live frame arrived. Files are stamped from
        their own timeline (``CAP_PROP_POS_MSEC``) so replay is deterministic.
    """

    def __init__(
        self,
        uri: str,
        target: str | int,
        api: int,
        is_live: bool,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.uri = uri
        self.target = target
        self.api = api
        self.is_live = is_live
        self.clock = clock
        self._cap: cv2.VideoCapture | None = None
        self._n = 0
        self.fps = 0.0

    def open(self) -> None:
        """Open the capture; CameraError with a reason the user can act on otherwise."""
        t = self.target
        if self.api == cv2.CAP_GSTREAMER and not gstreamer_available():
            raise CameraError(
                self.uri,
                "this OpenCV build has no GStreamer support "
                "(cv2.getBuildInformation() says 'GStreamer: NO'); install an "
                "OpenCV built with GStreamer, or use a v4l2:, file or rtsp:// URI",
            )
        if isinstance(t, str) and self.api == cv2.CAP_V4L2 and not Path(t).exists():
            raise CameraError(
                self.uri, f"device {t} does not exist (unplugged? see 'v4l2-ctl --list-devices')"
            )
        if isinstance(t, str) and self.api == cv2.CAP_FFMPEG and "://" not in t:
            p = Path(t)
            if not p.is_file():
                raise CameraError(self.uri, f"video file {t} does not exist")
        cap = cv2.VideoCapture(t, self.api)
        if not cap.isOpened():
            cap.release()
            raise CameraError(
                self.uri,
                "cv2.VideoCapture could not open it (wrong path, "
                "unsupported format, permission denied or device busy)",
            )
        self._cap = cap
        self.fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)

    def read(self) -> tuple[NDArray[np.uint8], float] | None:
        """The next frame and its capture time, or None when the source delivered nothing."""
        if self._cap is None:
            return None
        ok, img = self._cap.read()
        if not ok or img is None:
            return None
        self._n += 1
        if self.is_live and self.clock is not None:
            stamp = float(self.clock())
        else:
            ms = float(self._cap.get(cv2.CAP_PROP_POS_MSEC) or 0.0)
            # POS_MSEC is the position after the read on some backends: use the frame count
            # and the file's frame rate when it is known.
            stamp = (self._n - 1) / self.fps if self.fps > 0 else ms / 1e3
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        return np.ascontiguousarray(img, dtype=np.uint8), stamp

    def close(self) -> None:
        """Release the capture."""
        if self._cap is not None:
            self._cap.release()
            self._cap = None


class SimSource:
    """A source fed frames by the simulator (``push``), for the same pipeline code path.

    Parameters
    ----------
    uri : str
        Normally ``"sim:"``.
    maxlen : int
        Frames held before the oldest is dropped.
    """

    is_live = False

    def __init__(self, uri: str = "sim:", maxlen: int = 4) -> None:
        self.uri = uri
        self._q: deque[tuple[NDArray[np.uint8], float]] = deque(maxlen=maxlen)
        self._cv = threading.Condition()
        self._closed = False
        self.timeout_s = 1.0

    def open(self) -> None:
        """Nothing to open."""
        self._closed = False

    def push(self, image: NDArray[np.uint8], stamp_s: float) -> None:
        """Hand in one rendered image and its exposure time (s)."""
        with self._cv:
            self._q.append((image, float(stamp_s)))
            self._cv.notify()

    def read(self) -> tuple[NDArray[np.uint8], float] | None:
        """The oldest pushed frame, or None if none arrives within ``timeout_s``."""
        with self._cv:
            if not self._q and not self._closed:
                self._cv.wait(self.timeout_s)
            return self._q.popleft() if self._q else None

    def close(self) -> None:
        """Stop: a waiting ``read`` returns None."""
        with self._cv:
            self._closed = True
            self._cv.notify_all()


class MjpegHttpSource:
    """An IP camera's MJPEG over HTTP (``multipart/x-mixed-replace``), read by our own parser.

    Each part's ``X-Timestamp`` (capture time, Unix epoch s) becomes the frame's capture
    stamp on the pipeline's time base: the frame's age on the wall clock
    (``time.time() − X-Timestamp``) subtracted from ``clock()`` now (``time.monotonic()``
    without a clock); a part without the header is stamped at its arrival. A reader thread
    takes parts off the socket as they come and keeps only the newest, so decoding never
    works through a backlog (live: the newest frame wins); it reconnects, every
    ``reconnect_s``, after the server goes away. ``cv2.VideoCapture`` can read such a stream
    but cannot see part headers, hence this reader.

    Parameters
    ----------
    uri : str
        ``http://HOST[:PORT]/PATH``.
    clock : callable, optional
        Pipeline clock (s).
    timeout_s : float
        Socket timeout, and how long :meth:`read` waits for a frame, s.
    """

    is_live = True

    def __init__(
        self,
        uri: str,
        clock: Callable[[], float] | None = None,
        timeout_s: float = 1.0,
        reconnect_s: float = 0.5,
    ) -> None:
        self.uri = uri
        self.clock = clock or time.monotonic
        self.timeout_s = timeout_s
        self.reconnect_s = reconnect_s
        parts = urlsplit(uri)
        if parts.scheme != "http" or not parts.hostname:
            raise CameraError(uri, "expected http://HOST[:PORT]/PATH for an MJPEG stream")
        self.host = parts.hostname
        self.port = parts.port or 80
        self.path = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
        self.parts = 0
        self.skipped = 0  # parts overwritten before read() took them
        self.reconnects = 0
        self._cv = threading.Condition()
        self._slot: tuple[bytes, float | None, float, int] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sock: socket.socket | None = None

    # ------------------------------------------------------------ connection
    def _connect(self) -> tuple[socket.socket, BinaryIO, bytes]:
        """Connect and read the response headers; (socket, reader, boundary)."""
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise CameraError(
                self.uri,
                f"cannot connect to {self.host}:{self.port}: {exc} (is the camera, or "
                "'chasecam world', running there?)",
            ) from exc
        try:
            sock.sendall(
                f"GET {self.path} HTTP/1.1\r\nHost: {self.host}:{self.port}\r\n"
                "Accept: multipart/x-mixed-replace\r\nConnection: close\r\n\r\n".encode()
            )
            f = sock.makefile("rb")
            status = f.readline(1024).decode("latin-1").strip()
            headers = _read_headers(f)
        except OSError as exc:
            sock.close()
            raise CameraError(self.uri, f"no HTTP answer: {exc}") from exc
        code = status.split(" ", 2)[1] if len(status.split(" ")) > 1 else ""
        ctype = headers.get("content-type", "")
        if code != "200":
            sock.close()
            raise CameraError(self.uri, f"HTTP answer {status!r} (wrong path?)")
        if "multipart" not in ctype.lower() or "boundary=" not in ctype:
            sock.close()
            raise CameraError(
                self.uri, f"not an MJPEG stream: Content-Type {ctype!r} (want multipart/…)"
            )
        boundary = ctype.split("boundary=", 1)[1].split(";", 1)[0].strip().strip('"')
        if boundary.startswith("--"):
            boundary = boundary[2:]
        return sock, f, ("--" + boundary).encode("latin-1")

    def open(self) -> None:
        """Connect (CameraError naming the URI if it cannot) and start the reader thread."""
        self.close()
        sock, f, boundary = self._connect()
        self._stop.clear()
        self._sock = sock
        self._thread = threading.Thread(
            target=self._run, args=(sock, f, boundary), name=f"mjpeg-{self.uri}", daemon=True
        )
        self._thread.start()

    def _run(self, sock: socket.socket, f: BinaryIO, boundary: bytes) -> None:
        while not self._stop.is_set():
            try:
                self._read_parts(f, boundary)
            except (OSError, ValueError):
                pass  # the server went away or sent garbage: reconnect
            try:
                sock.close()
            except OSError:
                pass
            while not self._stop.wait(self.reconnect_s):
                try:
                    sock, f, boundary = self._connect()
                except CameraError:
                    continue
                self._sock = sock
                self.reconnects += 1
                break

    def _read_parts(self, f: BinaryIO, boundary: bytes) -> None:
        while not self._stop.is_set():
            line = f.readline(1024)
            if not line:
                raise OSError("stream ended")
            if not line.strip().startswith(boundary):
                continue  # preamble, or the CRLF after the previous part
            headers = _read_headers(f)
            n = headers.get("content-length")
            if n is None or not n.strip().isdigit():
                raise ValueError("part without Content-Length")
            data = f.read(int(n))
            if len(data) < int(n):
                raise OSError("stream ended inside a part")
            arrived = self.clock()
            stamp_unix = _float_or_none(headers.get("x-timestamp"))
            seq = headers.get("x-frame-seq", "")
            with self._cv:
                if self._slot is not None:
                    self.skipped += 1
                self._slot = (data, stamp_unix, arrived, int(seq) if seq.isdigit() else -1)
                self.parts += 1
                self._cv.notify_all()

    # ----------------------------------------------------------------- read
    def read(self) -> tuple[NDArray[np.uint8], float] | None:
        """The newest frame and its capture time, or None if none came within ``timeout_s``."""
        with self._cv:
            if self._slot is None:
                self._cv.wait(self.timeout_s)
            got, self._slot = self._slot, None
        if got is None:
            return None
        data, stamp_unix, arrived, _seq = got
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        if img is None:
            return None
        if stamp_unix is None:
            stamp = arrived
        else:  # the frame's age on the wall clock, carried onto the pipeline clock
            stamp = float(self.clock()) - (time.time() - stamp_unix)
        return np.ascontiguousarray(img, dtype=np.uint8), stamp

    def close(self) -> None:
        """Stop the reader thread and close the socket (idempotent)."""
        self._stop.set()
        sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._thread = None
        with self._cv:
            self._slot = None
            self._cv.notify_all()


def _read_headers(f: BinaryIO) -> dict[str, str]:
    """HTTP-style header lines up to the blank line, names lower-cased."""
    out: dict[str, str] = {}
    for _ in range(100):
        line = f.readline(8192)
        if not line:
            raise OSError("connection closed in the headers")
        s = line.decode("latin-1").strip()
        if not s:
            return out
        name, _, value = s.partition(":")
        out[name.strip().lower()] = value.strip()
    raise ValueError("too many header lines")


def _float_or_none(s: str | None) -> float | None:
    try:
        v = float(s) if s is not None else math.nan
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def open_source(uri: str, clock: Callable[[], float] | None = None) -> CameraSource:
    """Make (not yet open) the source for ``uri``; CameraError for a URI it cannot parse.

    Parameters
    ----------
    uri : str
        See the module docstring for the forms accepted.
    clock : callable, optional
        Pipeline clock for stamping live frames (s).
    """
    u = uri.strip()
    if not u:
        raise CameraError(
            uri,
            "empty camera URI; give e.g. v4l2:/dev/video0, 0, clip.mp4, "
            "rtsp://host/stream, 'gst:videotestsrc ! appsink' or sim:",
        )
    if u == "sim:" or u.startswith("sim:"):
        return SimSource(u)
    if u.startswith("gst:"):
        return OpenCvSource(uri, u[4:].strip(), cv2.CAP_GSTREAMER, True, clock)
    if "!" in u and "appsink" in u:
        return OpenCvSource(uri, u, cv2.CAP_GSTREAMER, True, clock)
    if u.startswith("http://"):
        return MjpegHttpSource(u, clock)
    if u.startswith(("rtsp://", "rtsps://", "https://", "udp://", "rtmp://")):
        return OpenCvSource(uri, u, cv2.CAP_FFMPEG, True, clock)
    if u.startswith("v4l2:"):
        rest = u[5:]
        if rest.isdigit():
            return OpenCvSource(uri, int(rest), cv2.CAP_V4L2, True, clock)
        return OpenCvSource(uri, rest, cv2.CAP_V4L2, True, clock)
    if u.isdigit():
        return OpenCvSource(uri, int(u), cv2.CAP_V4L2, True, clock)
    if u.startswith("/dev/"):
        return OpenCvSource(uri, u, cv2.CAP_V4L2, True, clock)
    if u.startswith("file:"):
        u = u[5:]
    return OpenCvSource(uri, u, cv2.CAP_FFMPEG, False, clock)
