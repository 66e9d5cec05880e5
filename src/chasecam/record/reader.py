"""Reading a recording back: messages, inputs and frames, also from a crashed one.

The MCAP segments are read with the ``mcap`` package's stream reader, record by record:
a segment whose process was killed has no summary and ends in a cut-off record; what
came before it (everything up to the last sync) is read and the cut is reported in
:attr:`Recording.truncated`, not raised. JSON lines files (the frame sidecar, the sync
log) lose at most their last, partial line the same way.
"""

from __future__ import annotations

import base64
import json
import struct
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from chasecam.msgs import topics as T
from chasecam.record.encode import from_plain, loads
from chasecam.record.recorder import all_topics
from chasecam.record.records import FrameRef, Input, RecordStats

RECORD_TYPES: dict[str, type] = {
    "camera/frame": FrameRef,
    "replay/input": Input,
    "record/stats": RecordStats,
    **{t.name: t.msg_type for t in all_topics() if t is not T.FRAME},
}
_TRUNCATION = (McapError, EOFError, struct.error, ValueError, zstandard.ZstdError, OSError)


def is_recording(path: Path) -> bool:
    """Whether ``path`` is one flight's folder."""
    return (path / "meta.yaml").is_file()


def find_recordings(path: str | Path) -> list[Path]:
    """The recordings in ``path`` (itself, or its sub-folders), oldest first."""
    p = Path(path)
    if is_recording(p):
        return [p]
    if not p.is_dir():
        return []
    return sorted(q for q in p.iterdir() if q.is_dir() and is_recording(q))


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Every complete line of a JSON-lines file (a cut-off last line is skipped)."""
    out = []
    if not path.is_file():
        return out
    for line in path.read_bytes().split(b"\n"):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except ValueError:
            break
    return out


class Recording:
    """One flight's folder."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if not is_recording(self.folder):
            raise FileNotFoundError(f"{self.folder}: not a chasecam recording (no meta.yaml)")
        self.meta: dict[str, Any] = yaml.safe_load((self.folder / "meta.yaml").read_text())
        cfg = self.folder / "config.yaml"
        self.config_data: dict[str, Any] = yaml.safe_load(cfg.read_text()) if cfg.is_file() else {}
        self.truncated: list[str] = []
        self._frames: dict[int, dict[str, Any]] | None = None
        self._files: dict[str, Any] = {}
        self._dctx = zstandard.ZstdDecompressor()

    # ------------------------------------------------------------------ files
    @property
    def tlog(self) -> Path:
        """The flight's .tlog."""
        return self.folder / "flight.tlog"

    def segments(self) -> list[Path]:
        """The MCAP segments in order (deleted ones by a quota are simply absent)."""
        return sorted(self.folder.glob("bus-*.mcap"))

    def summary(self) -> dict[str, Any] | None:
        """summary.json of a cleanly closed recording, else None."""
        p = self.folder / "summary.json"
        return json.loads(p.read_text()) if p.is_file() else None

    def syncs(self) -> list[dict[str, Any]]:
        """The sync log: what was on disk at each sync."""
        return read_jsonl(self.folder / "sync.jsonl")

    # ------------------------------------------------------------------ MCAP
    def records(self) -> Iterator[tuple[str, Schema | None, Message]]:
        """(topic, schema, message) of every MCAP message, in the order written."""
        self.truncated = []
        for seg in self.segments():
            channels: dict[int, Channel] = {}
            schemas: dict[int, Schema] = {}
            with open(seg, "rb") as f:
                reader = StreamReader(f, record_size_limit=256 * 2**20)
                it = reader.records
                while True:
                    try:
                        rec = next(it)
                    except StopIteration:
                        break
                    except _TRUNCATION as exc:
                        self.truncated.append(f"{seg.name}: cut off at {f.tell()} B ({exc!r})")
                        break
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        ch = channels[rec.channel_id]
                        yield ch.topic, schemas.get(ch.schema_id), rec

    def messages(self, topics: set[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, log time ns, decoded message) in the order written, for ``topics``."""
        for topic, _, m in self.records():
            if topics is not None and topic not in topics:
                continue
            cls = RECORD_TYPES.get(topic)
            data = loads(m.data)
            yield topic, m.log_time, (from_plain(cls, data) if cls else data)

    def counts(self) -> Counter[str]:
        """Messages per channel."""
        return Counter(topic for topic, _, _ in self.records())

    def inputs(self) -> Iterator[tuple[Input, bytes]]:
        """The companion's inputs in order, with the received bytes of ``rx`` ones."""
        for _, _, inp in self.messages({"replay/input"}):
            data = base64.b64decode(inp.data_b64) if inp.kind == "rx" else b""
            yield inp, data

    # ------------------------------------------------------------------ frames
    def frame_index(self) -> dict[int, dict[str, Any]]:
        """seq → sidecar entry of every frame written."""
        if self._frames is None:
            self._frames = {}
            for side in sorted(self.folder.glob("video-*.jsonl")):
                for e in read_jsonl(side):
                    self._frames[int(e["seq"])] = e
        return self._frames

    def _blob(self, name: str, offset: int, length: int) -> bytes | None:
        p = self.folder / name
        if not name or not p.is_file():
            return None
        f = self._files.get(name)
        if f is None:
            f = self._files[name] = open(p, "rb")  # noqa: SIM115 - kept for the next frame
        f.seek(offset)
        data = f.read(length)
        return data if len(data) == length else None

    def frame_image(self, seq: int, exact: bool = True) -> np.ndarray | None:
        """The image of frame ``seq``: the exact pixels if recorded (and ``exact``), else
        the decoded JPEG; None if neither is on disk."""
        import cv2

        e = self.frame_index().get(seq)
        if e is None:
            return None
        if exact:
            raw = self._blob(e["lossless_file"], e["lossless_offset"], e["lossless_length"])
            if raw is not None:
                flat = np.frombuffer(self._dctx.decompress(raw), np.uint8)
                return flat.reshape(e["height_px"], e["width_px"], 3).copy()
        jpg = self._blob(e["file"], e["offset"], e["length"])
        if jpg is None:
            return None
        return cv2.imdecode(np.frombuffer(jpg, np.uint8), cv2.IMREAD_COLOR)

    def has_exact_frames(self) -> bool:
        """Whether the exact pixels were recorded (replay can then be bit for bit)."""
        return any(e.get("lossless_file") for e in self.frame_index().values())
