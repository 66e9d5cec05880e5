"""The grabber thread and the camera node that reports camera trouble to the supervisor.

:class:`Grabber` reads a :class:`~chasecam.perception.sources.CameraSource` on its own
thread. For a live source it keeps only the newest frame (a one-slot mailbox): a frame
the pipeline had no time for is overwritten and counted in ``dropped``, so the pipeline
always works on the freshest image and never on a backlog. For a file or the simulator
it hands over every frame in order (the reader waits for the pipeline).

A source that cannot be opened, or stops delivering (a file that ended, a device that was
unplugged, a stream that went quiet for ``stall_timeout_s``), sets ``error`` to a
:class:`~chasecam.perception.sources.CameraError`. :class:`CameraNode` turns that into
one error line (``chasecam: camera 'URI': reason``) and one ``Event`` of kind
``"camera"`` on ``topics.EVENT`` per failure; the pipeline keeps running and the node
tries to reopen a live source every ``reopen_s``.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable

from chasecam.bus import Bus
from chasecam.msgs import Event, Frame
from chasecam.msgs import topics as T
from chasecam.perception.sources import CameraError, CameraSource

FAILED_READS_BEFORE_ERROR = 5


class Grabber:
    """Reads a source on a background thread and hands out the newest frame.

    Parameters
    ----------
    source : CameraSource
        Not yet opened; the thread opens it.
    camera_id : str
        Put into every Frame.
    stall_timeout_s : float
        A live source that delivers nothing for this long is reported as stopped, s
        (wall time: this is about a real device).
    """

    def __init__(
        self, source: CameraSource, camera_id: str = "main", stall_timeout_s: float = 2.0
    ) -> None:
        self.source = source
        self.camera_id = camera_id
        self.stall_timeout_s = stall_timeout_s
        self.captured = 0
        self.delivered = 0
        self.dropped = 0
        self.error: CameraError | None = None
        self._slot: Frame | None = None
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_frame_wall = time.monotonic()

    @property
    def running(self) -> bool:
        """Whether the reader thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Start (or restart after an error) the reader thread."""
        if self.running:
            return
        self.error = None
        self._stop.clear()
        self._last_frame_wall = time.monotonic()
        self._thread = threading.Thread(
            target=self._run, name=f"grab-{self.source.uri}", daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and release the source."""
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.source.close()

    def _fail(self, exc: CameraError) -> None:
        with self._cv:
            self.error = exc
            self._cv.notify_all()

    def _run(self) -> None:
        try:
            self.source.open()
        except CameraError as exc:
            self._fail(exc)
            return
        except Exception as exc:  # noqa: BLE001 - any backend failure is a camera error
            self._fail(CameraError(self.source.uri, f"could not open: {exc}"))
            return
        failures = 0
        while not self._stop.is_set():
            got = self.source.read()
            if got is None:
                failures += 1
                if not self.source.is_live:
                    self._fail(
                        CameraError(
                            self.source.uri,
                            f"stopped delivering: end of stream after {self.captured} frames",
                        )
                    )
                    break
                if failures >= FAILED_READS_BEFORE_ERROR:
                    self._fail(
                        CameraError(
                            self.source.uri,
                            f"stopped delivering: {failures} reads failed in a row (unplugged?)",
                        )
                    )
                    break
                continue
            failures = 0
            image, stamp_s = got
            self.captured += 1
            frame = Frame(stamp_s, image, self.captured, self.camera_id)
            with self._cv:
                if not self.source.is_live:
                    while self._slot is not None and not self._stop.is_set():
                        self._cv.wait(0.5)
                elif self._slot is not None:
                    self.dropped += 1
                self._slot = frame
                self._last_frame_wall = time.monotonic()
                self._cv.notify_all()
        self.source.close()

    def get(self, timeout_s: float = 0.0) -> Frame | None:
        """The newest frame not yet handed out, waiting up to ``timeout_s``; None if none.

        A live source that has delivered nothing for ``stall_timeout_s`` is marked failed.
        """
        with self._cv:
            if self._slot is None and self.error is None and timeout_s > 0:
                self._cv.wait(timeout_s)
            frame, self._slot = self._slot, None
            if frame is not None:
                self.delivered += 1
                self._cv.notify_all()
            elif (
                self.error is None
                and self.source.is_live
                and self.running
                and time.monotonic() - self._last_frame_wall > self.stall_timeout_s
            ):
                self.error = CameraError(
                    self.source.uri,
                    f"stopped delivering: no frame for {self.stall_timeout_s:.1f} s",
                )
            return frame

    def wait_captured(self, n: int, timeout_s: float) -> bool:
        """Wait until the thread has captured ``n`` frames (or failed); True if it has."""
        with self._cv:
            self._cv.wait_for(lambda: self.captured >= n or self.error is not None, timeout_s)
            return self.captured >= n

    def finished(self) -> bool:
        """True when nothing more will come: the thread ended and the slot is empty."""
        with self._cv:
            return self._slot is None and not self.running


class CameraNode:
    """Publishes a grabber's frames on the bus and reports camera trouble once per failure.

    Parameters
    ----------
    bus : Bus
        Frames go to ``topics.FRAME``, trouble to ``topics.EVENT``.
    grabber : Grabber
        Started by :meth:`start`.
    clock : callable
        Pipeline time (s) for the Event stamp.
    log : callable
        Where the one error line goes (default: standard error).
    reopen_s : float
        A failed live source is reopened after this long, s (wall time); 0 never.
    """

    def __init__(
        self,
        bus: Bus,
        grabber: Grabber,
        clock: Callable[[], float],
        log: Callable[[str], None] | None = None,
        reopen_s: float = 2.0,
    ) -> None:
        self.bus = bus
        self.grabber = grabber
        self.clock = clock
        self.log = log or (lambda s: print(s, file=sys.stderr, flush=True))
        self.reopen_s = reopen_s
        self.reported: list[CameraError] = []
        self._reported_error: CameraError | None = None
        self._failed_wall = 0.0
        self._last_text = ""

    def start(self) -> None:
        """Start grabbing."""
        self.grabber.start()

    def poll(self, timeout_s: float = 0.0) -> Frame | None:
        """Publish the newest frame if there is one; report a new failure. Never raises."""
        frame = self.grabber.get(timeout_s)
        if frame is not None:
            self._last_text = ""
            self.bus.publish(T.FRAME, frame)
            return frame
        err = self.grabber.error
        if err is not None and err is not self._reported_error:
            self._reported_error = err
            self._failed_wall = time.monotonic()
            if str(err) == self._last_text:
                return None  # the same failure again after a reopen: said once already
            self._last_text = str(err)
            self.reported.append(err)
            self.log(f"chasecam: error: {err}")
            self.bus.publish(T.EVENT, Event(float(self.clock()), "camera", str(err), "error"))
        elif (
            err is not None
            and self.grabber.source.is_live
            and self.reopen_s > 0
            and not self.grabber.running
            and time.monotonic() - self._failed_wall > self.reopen_s
        ):
            self.grabber.start()
        return None

    def stop(self) -> None:
        """Stop grabbing."""
        self.grabber.stop()
