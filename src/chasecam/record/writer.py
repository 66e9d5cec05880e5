"""The recorder's background writer: one thread, a bounded queue, a sync every second.

The pipeline only puts references on the queue (never waits: a full queue drops the
record and counts it). The thread, at a lower OS priority (nice 10), encodes and writes:
the .tlog, the video (JPEG stream and/or exact zstd-compressed pixels, with a per-frame
sidecar), and the MCAP segments.
Every ``sync_s`` it flushes each file, finishes the MCAP chunk in progress and fsyncs,
then appends a line to ``sync.jsonl`` saying what is now on disk. A process killed
with SIGKILL loses at most what came after that line; every file is append-only, and
each reader stops quietly at a cut-off tail.

Segments: the MCAP and video files rotate every ``segment_s`` (closed segments are
complete files any tool reads). With a quota (``max_bytes``) the oldest closed video
video goes first (its exact frames, then its JPEG stream), then the oldest MCAP segment;
the .tlog and the frame sidecars are kept. Warnings (quota
near, disk filling, drops) go to ``warnings`` for the pipeline thread to publish.
"""

from __future__ import annotations

import base64
import json
import logging
import os
import shutil
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import cv2
import zstandard
from mcap.writer import CompressionType, Writer

from chasecam.link.tlog import PacketSplitter, tlog_entry
from chasecam.record.encode import dumps, json_schema, to_plain
from chasecam.record.records import FrameRef, Input, RecordStats

log = logging.getLogger("chasecam")
STOP = object()
DISK_RESERVE_BYTES = 200 * 2**20  # below this much free space, video stops first
WARN_FILL_S = 300.0  # warn when the disk or quota would fill within this at the current rate
POLL_S = 0.005  # the writer's nap when the queue is empty
WRITER_NICE = 10  # the writer thread yields the CPU to the pipeline on a busy computer


def _lower_priority() -> None:
    """Nice this thread (Linux: per-thread): the pipeline wins a contended CPU."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), WRITER_NICE)
    except (AttributeError, OSError):
        pass


@dataclass
class WriterOptions:
    """How the writer writes (see :class:`chasecam.record.recorder.RecordOptions`)."""

    video: str = "jpeg"  # jpeg | lossless | both | none
    jpeg_quality: int = 90
    sync_s: float = 1.0
    segment_s: float = 300.0
    max_bytes: int = 0  # 0: no quota
    queue_size: int = 8192
    max_frames_queued: int = 60
    wait_when_full: bool = False  # lockstep: the simulation waits for the disk, drops nothing


@dataclass
class _Segment:
    index: int
    files: list[Path] = field(default_factory=list)


def _fsync(f: IO[bytes]) -> None:
    f.flush()
    os.fsync(f.fileno())


class RecordWriter:
    """Owns every file of one recording; :meth:`put` from the pipeline, the rest inside.

    Parameters
    ----------
    folder : Path
        The recording's folder (exists).
    unix_offset_s : float
        Unix time minus pipeline time: .tlog and MCAP stamps are Unix time.
    options : WriterOptions
    """

    def __init__(self, folder: Path, unix_offset_s: float, options: WriterOptions) -> None:
        self.folder = folder
        self.unix_offset_s = unix_offset_s
        self.opt = options
        self.q: deque[Any] = deque()
        # frames queued = put − written; each counter has one writer (the putting thread,
        # the writer thread): a count both threads updated lost updates under contention,
        # and a lockstep run waiting for a queue it thought full then waited for ever
        self._frames_put = 0
        self._frames_done = 0
        self.dropped = 0
        self.dropped_frames = 0
        self.warnings: deque[str] = deque()  # for the pipeline thread to publish
        self.warning_log: list[str] = []  # every warning, for the summary
        self.errors = 0
        self.messages = 0
        self.channel_counts: dict[str, int] = {}
        self.frames = 0
        self.tlog_packets = 0
        self.bytes_written = 0
        self.last_t_s = 0.0
        self._seq = 0
        self._splitter = PacketSplitter()
        self._tlog = open(folder / "flight.tlog", "ab")  # noqa: SIM115 - held for the run
        self._zstd = zstandard.ZstdCompressor(level=1)
        self._segments: list[_Segment] = []
        self._seg_start_t: float | None = None
        self._mcap: Writer | None = None
        self._mcap_f: IO[bytes] | None = None
        self._channels: dict[str, int] = {}
        self._schemas: dict[type, int] = {}
        self._video: IO[bytes] | None = None
        self._lossless: IO[bytes] | None = None
        self._sidecar: IO[bytes] | None = None
        self._sync_f = open(folder / "sync.jsonl", "ab")  # noqa: SIM115
        self._warned: set[str] = set()
        self._video_off = False
        self._last_sync_wall = time.monotonic()
        self._last_sync_bytes = 0
        self._thread = threading.Thread(target=self._run, name="chasecam-recorder", daemon=True)
        self._open_segment(0.0)

    # ------------------------------------------------------------------ pipeline side
    def start(self) -> None:
        """Start the writer thread."""
        self._thread.start()

    @property
    def frames_queued(self) -> int:
        """Frames put and not yet written."""
        return self._frames_put - self._frames_done

    def put(self, item: tuple[Any, ...], is_frame: bool = False) -> bool:
        """Queue a record; False (and counted) if the queue is full. Never blocks.

        The queue is a deque (appends are atomic under the GIL, no lock): the pipeline
        thread pays well under a microsecond a record; the writer polls it.
        """
        q = self.q
        if self.opt.wait_when_full:
            while (
                len(q) >= self.opt.queue_size
                or (is_frame and self.frames_queued >= self.opt.max_frames_queued)
            ) and self._thread.is_alive():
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

    def close(self, timeout_s: float = 30.0) -> None:
        """Write everything queued, sync, finish the files."""
        self.q.append(STOP)  # past the bound: the marker must get in
        self._thread.join(timeout_s)

    # ------------------------------------------------------------------ writer thread
    def _warn(self, key: str, text: str, once: bool = True) -> None:
        if once and key in self._warned:
            return
        self._warned.add(key)
        log.warning("recording: %s", text)
        self.warnings.append(text)
        self.warning_log.append(text)

    def _run(self) -> None:
        _lower_priority()
        next_sync = time.monotonic() + self.opt.sync_s
        q = self.q
        stop = False
        while not stop:
            if not q:
                time.sleep(POLL_S)
            batch = 0
            while q and batch < 512:
                item = q.popleft()
                if item is STOP:
                    stop = True
                    break
                self._handle(item)
                batch += 1
                if time.monotonic() >= next_sync:
                    break
            if stop or time.monotonic() >= next_sync:
                self._sync()
                next_sync = time.monotonic() + self.opt.sync_s
        self._finish()

    def _handle(self, item: tuple[Any, ...]) -> None:
        try:
            kind = item[0]
            if kind == "bus":
                _, name, msg, t = item
                self._message(name, msg, t)
            elif kind == "frame":
                self._frames_done += 1
                self._frame(item[1], item[2])
            elif kind == "rx":
                _, data, t = item
                for p in self._splitter.feed(data):
                    self._tlog_write(p, t)
                self._message(
                    "replay/input", Input(t, "rx", base64.b64encode(data).decode("ascii")), t
                )
            elif kind == "tx":
                _, packets, t = item
                for p in packets:
                    self._tlog_write(p, t)
            elif kind == "input":
                self._message("replay/input", item[1], item[1].t_s)
        except Exception as exc:  # noqa: BLE001 - the recorder must not die on one record
            self.errors += 1
            self._warn(f"error:{type(exc).__name__}", f"a record could not be written: {exc!r}")

    def _tlog_write(self, packet: bytes, t: float) -> None:
        data = tlog_entry(t + self.unix_offset_s, packet)
        self._tlog.write(data)
        self.tlog_packets += 1
        self.bytes_written += len(data)

    def _unix_ns(self, t: float) -> int:
        return max(0, int(round((t + self.unix_offset_s) * 1e9)))

    def _channel(self, name: str, cls: type) -> int:
        cid = self._channels.get(name)
        if cid is None:
            assert self._mcap is not None
            sid = self._schemas.get(cls)
            if sid is None:
                sid = self._mcap.register_schema(
                    name=f"chasecam.{cls.__name__}",
                    encoding="jsonschema",
                    data=json.dumps(json_schema(cls)).encode(),
                )
                self._schemas[cls] = sid
            cid = self._mcap.register_channel(topic=name, message_encoding="json", schema_id=sid)
            self._channels[name] = cid
        return cid

    def _message(self, name: str, msg: Any, t: float) -> None:
        if self._seg_start_t is not None and t - self._seg_start_t >= self.opt.segment_s:
            self._rotate(t)
        if self._seg_start_t is None:
            self._seg_start_t = t
        assert self._mcap is not None
        cid = self._channel(name, type(msg))
        data = dumps(msg)
        ns = self._unix_ns(t)
        self._mcap.add_message(cid, log_time=ns, data=data, publish_time=ns, sequence=self._seq)
        self._seq += 1
        self.messages += 1
        self.channel_counts[name] = self.channel_counts.get(name, 0) + 1
        self.bytes_written += len(data)
        self.last_t_s = t

    def _frame(self, frame: Any, t: float) -> None:
        img = frame.image
        h, w = img.shape[:2]
        seg = self._segments[-1].index
        jname, jo, jl, lname, lo, ll = "", 0, 0, "", 0, 0
        if not self._video_off:
            if self._video is not None:
                ok, buf = cv2.imencode(
                    ".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, self.opt.jpeg_quality]
                )
                if ok:
                    jname, jo, jl = f"video-{seg:04d}.mjpeg", self._video.tell(), len(buf)
                    self._video.write(buf.tobytes())
            if self._lossless is not None:
                data = self._zstd.compress(img.tobytes())
                lname, lo, ll = f"frames-{seg:04d}.zst", self._lossless.tell(), len(data)
                self._lossless.write(data)
        else:
            self.dropped_frames += 1
        ref = FrameRef(
            frame.stamp_s, frame.seq, frame.camera_id, w, h, jname, jo, jl, lname, lo, ll
        )
        if self._sidecar is not None:
            line = {"unix_s": t + self.unix_offset_s, "t_s": t, **to_plain(ref)}
            self._sidecar.write(dumps(line) + b"\n")
        self.bytes_written += jl + ll
        self.frames += 1
        self._message("camera/frame", ref, t)
        self._message(
            "replay/input",
            Input(t, "frame", seq=frame.seq, stamp_s=frame.stamp_s, camera_id=frame.camera_id),
            t,
        )

    # ------------------------------------------------------------------ files
    def _open_segment(self, t: float) -> None:
        k = len(self._segments) and self._segments[-1].index + 1
        seg = _Segment(k)
        f = open(self.folder / f"bus-{k:04d}.mcap", "wb")  # noqa: SIM115
        self._mcap_f = f
        self._mcap = Writer(f, chunk_size=4 * 2**20, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library="chasecam")
        self._channels, self._schemas = {}, {}
        seg.files.append(self.folder / f"bus-{k:04d}.mcap")
        v = self.opt.video
        if v in ("jpeg", "both"):
            self._video = open(self.folder / f"video-{k:04d}.mjpeg", "ab")  # noqa: SIM115
            seg.files.insert(0, self.folder / f"video-{k:04d}.mjpeg")
        if v in ("lossless", "both"):
            self._lossless = open(self.folder / f"frames-{k:04d}.zst", "ab")  # noqa: SIM115
            seg.files.insert(0, self.folder / f"frames-{k:04d}.zst")
        if v != "none":
            self._sidecar = open(self.folder / f"video-{k:04d}.jsonl", "ab")  # noqa: SIM115
            seg.files.append(self.folder / f"video-{k:04d}.jsonl")
        self._segments.append(seg)
        self._seg_start_t = None

    def _close_segment(self) -> None:
        if self._mcap is not None:
            self._mcap.finish()
            assert self._mcap_f is not None
            _fsync(self._mcap_f)
            self._mcap_f.close()
        for f in (self._video, self._lossless, self._sidecar):
            if f is not None:
                _fsync(f)
                f.close()
        self._mcap = self._mcap_f = self._video = self._lossless = self._sidecar = None

    def _rotate(self, t: float) -> None:
        self._close_segment()
        self._open_segment(t)
        self._seg_start_t = t

    def _sync(self) -> None:
        try:
            if self._mcap is not None:
                self._mcap.flush()  # finishes the chunk in progress: readable up to here
            for f in (self._tlog, self._mcap_f, self._video, self._lossless, self._sidecar):
                if f is not None:
                    _fsync(f)
            self._check_space()
            stats = RecordStats(
                self.last_t_s,
                self.messages,
                self.frames,
                self.tlog_packets,
                self.dropped,
                self.dropped_frames,
                self.bytes_written,
                self._free_bytes(),
            )
            line = {
                **to_plain(stats),
                "unix_s": time.time(),
                "segment": self._segments[-1].index,
                "channels": dict(self.channel_counts),
            }
            self._sync_f.write(json.dumps(line).encode() + b"\n")
            _fsync(self._sync_f)
            if self.dropped or self.dropped_frames:
                self._warn(
                    f"drops:{self.dropped}:{self.dropped_frames}",
                    f"{self.dropped} records and {self.dropped_frames} frames dropped so far "
                    "(the writer cannot keep up)",
                )
        except OSError as exc:
            self.errors += 1
            self._warn(f"sync:{exc.errno}", f"sync failed: {exc}")

    def _free_bytes(self) -> int:
        try:
            return int(shutil.disk_usage(self.folder).free)
        except OSError:
            return -1

    def _used_bytes(self) -> int:
        total = 0
        for p in self.folder.iterdir():
            try:
                total += p.stat().st_size
            except OSError:
                pass
        return total

    def _check_space(self) -> None:
        now = time.monotonic()
        rate = (self.bytes_written - self._last_sync_bytes) / max(1e-3, now - self._last_sync_wall)
        self._last_sync_wall, self._last_sync_bytes = now, self.bytes_written
        free = self._free_bytes()
        if 0 <= free < DISK_RESERVE_BYTES and not self._video_off:
            self._video_off = True
            self._warn("disk-full", f"disk nearly full ({free / 2**20:.0f} MB free): video stopped")
        elif free >= 0 and rate > 0 and (free - DISK_RESERVE_BYTES) / rate < WARN_FILL_S:
            secs = max(0.0, (free - DISK_RESERVE_BYTES) / rate)
            self._warn("disk-filling", f"disk fills in {secs:.0f} s at {rate / 2**20:.1f} MB/s")
        cap = self.opt.max_bytes
        if cap <= 0:
            return
        used = self._used_bytes()
        if used > 0.9 * cap:
            self._warn(
                "quota-90",
                f"recording uses {used / 2**30:.3g} GB of its {cap / 2**30:.3g} GB quota: "
                "the oldest segments will be deleted",
            )
        while used > cap:
            victim = self._oldest_closed_file()
            if victim is None:
                if not self._video_off:
                    self._video_off = True
                    self._warn("quota-full", "quota reached with one segment left: video stopped")
                return
            size = victim.stat().st_size
            victim.unlink()
            used -= size
            self._warn(f"deleted:{victim.name}", f"quota: deleted {victim.name}", once=False)

    def _oldest_closed_file(self) -> Path | None:
        """The next file a full quota deletes: the oldest closed segment's exact frames,
        then its JPEG video, through every closed segment, then the oldest MCAP segment
        (the frame sidecars and the .tlog are small and kept)."""
        for kind in (".zst", ".mjpeg", ".mcap"):
            for seg in self._segments[:-1]:
                for p in seg.files:
                    if p.suffix == kind and p.exists():
                        return p
        return None

    def _finish(self) -> None:
        self._sync()
        self._close_segment()
        _fsync(self._tlog)
        self._tlog.close()
        self._sync_f.close()
