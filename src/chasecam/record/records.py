"""The recorder's own records, beside the bus messages (MCAP channels ``camera/frame``,
``replay/input`` and ``record/stats``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class FrameRef:
    """A camera frame by reference: where its image is in the flight's video files.

    ``file``/``offset``/``length`` locate the viewable JPEG in the ``.mjpeg`` stream,
    ``lossless_*`` the exact pixels (one zstd frame of the raw BGR bytes); an empty
    file name means that form was not recorded.
    """

    stamp_s: float
    seq: int
    camera_id: str
    width_px: int
    height_px: int
    file: str
    offset: int
    length: int
    lossless_file: str
    lossless_offset: int
    lossless_length: int


@dataclass(frozen=True, slots=True)
class Input:
    """One input to the companion, in the order it happened (what replay feeds back).

    ``kind``: ``rx`` (bytes from the flight controller, base64 in ``data_b64``),
    ``frame`` (camera frame ``seq`` with exposure time ``stamp_s``), ``tick`` (the
    periodic tasks ran) or ``pull`` (the control task pulled to a frame, ``within_s``).
    ``t_s`` is the pipeline clock at that moment, exact.
    """

    t_s: float
    kind: str
    data_b64: str = ""
    seq: int = -1
    stamp_s: float = 0.0
    camera_id: str = ""
    within_s: float = 0.0


@dataclass(frozen=True, slots=True)
class RecordStats:
    """The recorder's counters at a sync (once a second)."""

    t_s: float
    messages: int
    frames: int
    tlog_packets: int
    dropped: int
    dropped_frames: int
    bytes_written: int
    disk_free_bytes: int
