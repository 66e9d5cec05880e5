"""The flight recorder: one more bus subscriber, plus a hook where MAVLink bytes cross.

A recording is a folder (one per flight) holding::

    meta.yaml            chasecam version, start time, source (fly/sim/replay), command line
    config.yaml          the effective deployment config (terrain map copied beside it)
    camera.yaml          the camera model the pipeline used (ROS camera_info)
    flight.tlog          MAVLink, both directions, MAVProxy's format (µs Unix stamp + packet)
    bus-NNNN.mcap        every bus message (JSON, JSON Schema), the frame references and
                         the companion's inputs (``replay/input``), segment NNNN
    video-NNNN.mjpeg     the camera as a JPEG stream (ffplay/VLC/mpv play it)
    frames-NNNN.zst      the exact pixels, one zstd frame per image (for replay)
    video-NNNN.jsonl     per frame: seq, exposure and Unix time, offsets in both files
    sync.jsonl           one line per sync: what is on disk at that moment
    summary.json         written at a clean end: counts, drops, and the caller's extras

The pipeline thread only queues references (:class:`~chasecam.record.writer.RecordWriter`
encodes and writes); the hooks are :meth:`Recorder.mavlink_in`, :meth:`mavlink_out`,
:meth:`tick` and :meth:`pull`, called where the runner moves bytes and runs its tasks.
"""

from __future__ import annotations

import json
import logging
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from chasecam import __version__
from chasecam.bus import Bus, Topic
from chasecam.clock import Clock
from chasecam.geometry import PinholeCamera
from chasecam.geometry.camera_io import save_ros_yaml
from chasecam.msgs import Event, Frame
from chasecam.msgs import topics as T
from chasecam.record.proc_writer import ProcessWriter
from chasecam.record.records import Input
from chasecam.record.writer import RecordWriter, WriterOptions

log = logging.getLogger("chasecam")
EVENT_KIND = "recording"


@dataclass(frozen=True)
class RecordOptions:
    """What to record and how (``--record-*`` options).

    ``video``: ``jpeg`` (a viewable MJPEG stream), ``lossless`` (exact pixels, zstd; what
    a bit-for-bit replay needs), ``both`` or ``none``. ``max_gb``: quota of the folder
    (0: none); the oldest segments are deleted past it. ``segment_s``: MCAP and video
    files rotate this often (pipeline seconds). ``wait_when_full``: a full queue makes the
    pipeline wait instead of dropping — for lockstep simulation and replay only, whose
    clock is not the wall's (a live pipeline never waits for the disk). ``process``: the
    writer runs in its own process (:mod:`chasecam.record.proc_writer`: its encoding never
    holds the pipeline's GIL); by default it is a thread of the pipeline's process (at
    load 2.7 the process cost the pipeline more, not less: docs/recording.md).
    """

    video: str = "jpeg"
    jpeg_quality: int = 90
    max_gb: float = 0.0
    segment_s: float = 300.0
    sync_s: float = 1.0
    queue_size: int = 8192
    wait_when_full: bool = False
    process: bool = False

    def writer(self) -> WriterOptions:
        """The writer's options."""
        if self.video not in ("jpeg", "lossless", "both", "none"):
            raise ValueError(f"record video {self.video!r}: use jpeg, lossless, both or none")
        return WriterOptions(
            video=self.video,
            jpeg_quality=self.jpeg_quality,
            sync_s=self.sync_s,
            segment_s=self.segment_s,
            max_bytes=int(self.max_gb * 2**30),
            queue_size=self.queue_size,
            wait_when_full=self.wait_when_full,
        )


def all_topics() -> list[Topic[Any]]:
    """Every topic of the pipeline's wiring diagram (:mod:`chasecam.msgs.topics`)."""
    return [v for v in vars(T).values() if isinstance(v, Topic)]


def new_folder(parent: str | Path, label: str) -> Path:
    """A fresh folder for one flight under ``parent``: ``YYYYmmdd-HHMMSS-label``."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    stem = time.strftime("%Y%m%d-%H%M%S") + (f"-{label}" if label else "")
    path, k = parent / stem, 1
    while path.exists():
        k += 1
        path = parent / f"{stem}-{k}"
    path.mkdir()
    return path


class Recorder:
    """Records one flight into ``folder``.

    Parameters
    ----------
    folder : Path
        A new, empty folder (see :func:`new_folder`).
    bus, clock : Bus, Clock
        The pipeline's; every topic is subscribed now (after the pipeline's own
        subscribers, so it sees what they published).
    config : dict
        The effective deployment config as plain data (written as config.yaml).
    camera : PinholeCamera, optional
        The camera model the pipeline uses.
    meta : dict, optional
        Extra lines for meta.yaml (source, scenario, seed …).
    files : dict, optional
        Files to copy into the recording, name → source path (e.g. the scenario, the
        terrain map).
    options : RecordOptions, optional
    """

    def __init__(
        self,
        folder: str | Path,
        bus: Bus,
        clock: Clock,
        config: dict[str, Any],
        camera: PinholeCamera | None = None,
        meta: dict[str, Any] | None = None,
        files: dict[str, str | Path] | None = None,
        options: RecordOptions | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.bus = bus
        self.clock = clock
        self.options = options or RecordOptions()
        self.started_unix_s = time.time()
        unix_offset = self.started_unix_s - clock.now_s()
        info = {
            "chasecam_version": __version__,
            "started_unix_s": self.started_unix_s,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "unix_offset_s": unix_offset,
            "command": " ".join(sys.argv),
            "video": self.options.video,
            **(meta or {}),
        }
        for name, src in (files or {}).items():
            shutil.copyfile(src, self.folder / name)
        (self.folder / "meta.yaml").write_text(yaml.safe_dump(info, sort_keys=False))
        (self.folder / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        if camera is not None:
            save_ros_yaml(camera, self.folder / "camera.yaml")
        make = ProcessWriter if self.options.process else RecordWriter
        self.writer: RecordWriter | ProcessWriter = make(
            self.folder, unix_offset, self.options.writer()
        )
        self.writer.start()
        self._closed = False
        self._warned_drops = 0
        for topic in all_topics():
            if topic is T.FRAME:
                bus.subscribe(T.FRAME, self._on_frame)
            else:
                bus.subscribe(topic, self._subscriber(topic.name))

    def _subscriber(self, name: str) -> Any:
        w = self.writer
        put, now, q, limit = w.put, self.clock.now_s, w.q, w.opt.queue_size
        slow = w.opt.wait_when_full

        def record(msg: Any) -> None:
            # the common case inline (a deque append); full or waiting: the writer's put
            if slow or len(q) >= limit:
                put(("bus", name, msg, now()))
            else:
                q.append(("bus", name, msg, now()))

        return record

    def _on_frame(self, frame: Frame) -> None:
        self.writer.put(("frame", frame, self.clock.now_s()), is_frame=True)

    # ------------------------------------------------------------------ hooks
    def mavlink_in(self, data: bytes, t_s: float | None = None) -> None:
        """Bytes the companion received from the flight controller (before it parses them)."""
        if data:
            self.writer.put(("rx", bytes(data), self.clock.now_s() if t_s is None else t_s))
        self._pump()

    def mavlink_out(self, packets: list[bytes], t_s: float | None = None) -> None:
        """Packets the companion sends to the flight controller."""
        if packets:
            self.writer.put(("tx", list(packets), self.clock.now_s() if t_s is None else t_s))

    def tick(self, t_s: float) -> None:
        """The periodic tasks ran at ``t_s`` (call only when at least one ran)."""
        self.writer.put(("input", Input(t_s, "tick")))

    def pull(self, t_s: float, within_s: float) -> None:
        """The control task was pulled to ``t_s`` (call only when it ran)."""
        self.writer.put(("input", Input(t_s, "pull", within_s=within_s)))

    def _pump(self) -> None:
        """Publish the writer's warnings as Events (on the pipeline's thread)."""
        w = self.writer
        while w.warnings:
            text = w.warnings.popleft()
            self.bus.publish(T.EVENT, Event(self.clock.now_s(), EVENT_KIND, text, "warning"))

    @property
    def dropped(self) -> int:
        """Records and frames dropped so far."""
        return self.writer.dropped + self.writer.dropped_frames

    def close(self, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        """Finish every file and write summary.json; returns the summary."""
        if self._closed:
            return {}
        self._closed = True
        w = self.writer
        w.close()
        summary = {
            "clean": True,
            "messages": w.messages,
            "channels": dict(w.channel_counts),
            "frames": w.frames,
            "tlog_packets": w.tlog_packets,
            "dropped_records": w.dropped,
            "dropped_frames": w.dropped_frames,
            "write_errors": w.errors,
            "bytes_written": w.bytes_written,
            "warnings": list(w.warning_log),
            "duration_s": time.time() - self.started_unix_s,
            **(extra or {}),
        }
        (self.folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        if w.dropped or w.dropped_frames:
            log.warning(
                "recording %s: %d records and %d frames were dropped",
                self.folder,
                w.dropped,
                w.dropped_frames,
            )
        return summary
