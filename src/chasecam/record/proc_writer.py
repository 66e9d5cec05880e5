"""The recorder's writer in its own process: encoding and writing never hold the pipeline's GIL.

:class:`~chasecam.record.writer.RecordWriter` on a thread of the pipeline's process did its
JSON encoding, MCAP framing, JPEG and zstd work under the interpreter lock the pipeline
needs: the recorder's own calls cost the pipeline 2–3 % of its frame time, but the frame
time rose 37–41 % with recording on. :class:`ProcessWriter` keeps the pipeline's side as it
was (a bounded deque; a full queue drops and counts, never blocks a live pipeline) and moves
everything else into a child process, which runs the same ``RecordWriter``:

- a sender thread here takes batches off the deque, pickles them (C code: microseconds a
  message, one memory copy a frame) and writes them to a pipe (the write releases the GIL);
- the child's writer waits for its own disk work instead of dropping, so a slow disk backs up
  the pipe and then this process's bounded deque, where drops are counted — the counts ride
  with every batch and are what the child's syncs and summary report;
- the child's warnings come back on a second pipe for the pipeline thread to publish.

A pipeline killed with SIGKILL closes the pipe: the child writes what it was sent, finishes
every file and exits, so the recording loses only what was still in the dead process.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import threading
import time
from collections import deque
from dataclasses import replace
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from chasecam.record.writer import POLL_S, STOP, RecordWriter, WriterOptions

BATCH = 256  # records a pipe message carries at most
READY_TIMEOUT_S = 20.0  # the longest start() waits for the writer process to be writing
COUNTERS = (
    "messages", "channel_counts", "frames", "tlog_packets", "errors", "bytes_written",
    "warning_log", "last_t_s",
)  # fmt: skip


def _child(
    conn: Connection, back: Connection, folder: Path, unix_offset_s: float, opt: WriterOptions
) -> None:
    """The writer process: a RecordWriter fed from ``conn``; warnings and counts to ``back``."""
    w = RecordWriter(folder, unix_offset_s, replace(opt, wait_when_full=True))
    w.start()
    back.send(("ready", None))  # the pipeline's start() waits for this (no frame lost to it)
    stop = threading.Event()

    def forward_warnings() -> None:
        while not stop.wait(0.2):
            while w.warnings:
                back.send(("warning", w.warnings.popleft()))

    fw = threading.Thread(target=forward_warnings, daemon=True)
    fw.start()
    while True:
        try:
            dropped, dropped_frames, items = pickle.loads(conn.recv_bytes())
        except (EOFError, OSError):
            break  # the pipeline went away (killed): finish what arrived
        w.dropped, w.dropped_frames = dropped, dropped_frames
        if items is None:
            break
        for item in items:
            w.put(item, is_frame=item[0] == "frame")
    w.close(timeout_s=600.0)
    stop.set()
    fw.join(1.0)
    while w.warnings:
        back.send(("warning", w.warnings.popleft()))
    back.send(("done", {k: getattr(w, k) for k in COUNTERS}))


class ProcessWriter:
    """The pipeline's end of a writer process; the interface of :class:`RecordWriter`.

    Parameters
    ----------
    folder : Path
        The recording's folder (exists).
    unix_offset_s : float
        Unix time minus pipeline time.
    options : WriterOptions
    """

    def __init__(self, folder: Path, unix_offset_s: float, options: WriterOptions) -> None:
        self.folder = folder
        self.opt = options
        self.q: deque[Any] = deque()
        # frames queued = put − sent; each counter has one writer (the pipeline's thread,
        # the sender), so no update is lost between the two threads
        self._frames_put = 0
        self._frames_sent = 0
        self.dropped = 0
        self.dropped_frames = 0
        self.warnings: deque[str] = deque()
        self.warning_log: list[str] = []
        self.errors = 0
        self.messages = 0
        self.channel_counts: dict[str, int] = {}
        self.frames = 0
        self.tlog_packets = 0
        self.bytes_written = 0
        self.last_t_s = 0.0
        ctx = mp.get_context("spawn")  # never fork a process that runs threads
        child_conn, self._conn = ctx.Pipe(duplex=False)  # (receiving end, sending end)
        self._back, self._back_send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(
            target=_child,
            args=(child_conn, self._back_send, folder, unix_offset_s, options),
            name="chasecam-recorder",
            daemon=False,  # it must outlive a killed pipeline to finish the files
        )
        self._child_conn = child_conn
        self._sender = threading.Thread(target=self._send, name="chasecam-record-send", daemon=True)
        self._receiver = threading.Thread(
            target=self._receive, name="chasecam-record-recv", daemon=True
        )
        self._done = threading.Event()
        self._alive = True

    # ------------------------------------------------------------------ pipeline side
    def start(self, ready_timeout_s: float = READY_TIMEOUT_S) -> None:
        """Start the writer process, wait until it is writing, start the threads that
        talk to it. The wait (the child's imports, ~1–3 s) keeps the recording's first
        seconds: queued before the child reads, they overflowed the frame queue and were
        dropped (4–16 frames at the start of every recording). A child not ready in
        ``ready_timeout_s`` is warned of and not waited for (its frames queue, then drop
        and are counted)."""
        self._proc.start()
        self._child_conn.close()  # the child holds its end; EOF reaches it when we die
        self._back_send.close()
        ready = False
        try:
            if self._back.poll(ready_timeout_s):
                ready = self._back.recv()[0] == "ready"
        except (EOFError, OSError):
            self._alive = False
        if not ready:
            text = (
                f"the recording's writer process did not start in {ready_timeout_s:.0f} s"
                if self._alive
                else "the recording's writer process stopped before it started"
            )
            self.warnings.append(text)
            self.warning_log.append(text)
        self._sender.start()
        self._receiver.start()

    @property
    def frames_queued(self) -> int:
        """Frames put and not yet sent to the writer process."""
        return self._frames_put - self._frames_sent

    def put(self, item: tuple[Any, ...], is_frame: bool = False) -> bool:
        """Queue a record; False (and counted) if the queue is full (as RecordWriter.put)."""
        q = self.q
        if self.opt.wait_when_full:
            while (
                len(q) >= self.opt.queue_size
                or (is_frame and self.frames_queued >= self.opt.max_frames_queued)
            ) and self._alive:
                time.sleep(POLL_S)
        if len(q) >= self.opt.queue_size:
            if is_frame:
                self.dropped_frames += 1
            else:
                self.dropped += 1
            return False
        if is_frame:
            if self.frames_queued >= self.opt.max_frames_queued:
                self.dropped_frames += 1
                return False
            self._frames_put += 1
        q.append(item)
        return True

    def close(self, timeout_s: float = 60.0) -> None:
        """Send everything queued, let the child finish the files, take its counts."""
        self.q.append(STOP)
        self._sender.join(timeout_s)
        self._done.wait(timeout_s)
        self._proc.join(timeout_s)
        if self._proc.is_alive():
            self._proc.kill()

    # ------------------------------------------------------------------ threads here
    def _send(self) -> None:
        q, conn = self.q, self._conn
        try:
            while True:
                if not q:
                    time.sleep(POLL_S)
                    continue
                items: list[Any] = []
                frames = 0
                stop = False
                while q and len(items) < BATCH:
                    item = q.popleft()
                    if item is STOP:
                        stop = True
                        break
                    items.append(item)
                    frames += item[0] == "frame"
                data = pickle.dumps(
                    (self.dropped, self.dropped_frames, items), protocol=pickle.HIGHEST_PROTOCOL
                )
                conn.send_bytes(data)  # blocks while the child is behind: the deque fills
                self._frames_sent += frames
                if stop:
                    conn.send_bytes(pickle.dumps((self.dropped, self.dropped_frames, None)))
                    return
        except (OSError, EOFError) as exc:  # the writer process died
            self._alive = False
            text = f"the recording's writer process stopped: {exc!r}; recording ended"
            self.warnings.append(text)
            self.warning_log.append(text)
        finally:
            conn.close()

    def _receive(self) -> None:
        try:
            while True:
                kind, value = self._back.recv()
                if kind == "warning":
                    self.warnings.append(value)
                elif kind == "done":
                    for k in COUNTERS:
                        if k == "warning_log":
                            self.warning_log = list(value[k]) + self.warning_log
                        else:
                            setattr(self, k, value[k])
                    return
        except (EOFError, OSError):
            self._alive = False
        finally:
            self._done.set()
