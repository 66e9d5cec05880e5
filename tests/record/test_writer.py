"""The recorder's writer: bounded queue with counted drops, segments, quota, warnings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.msgs import Event, Frame, SupervisorState
from chasecam.msgs import topics as T
from chasecam.record import Recorder, Recording, RecordOptions
from chasecam.record.reader import read_jsonl
from chasecam.record.writer import RecordWriter, WriterOptions


def test_a_full_queue_drops_and_counts_records_instead_of_blocking(tmp_path: Path) -> None:
    w = RecordWriter(tmp_path, 0.0, WriterOptions(queue_size=3, video="none"))
    msg = SupervisorState(0.0, "IDLE", "waiting")
    accepted = [w.put(("bus", T.SUPERVISOR.name, msg, 0.0)) for _ in range(5)]
    assert accepted == [True, True, True, False, False] and w.dropped == 2
    w.start()
    w.close()
    last = read_jsonl(tmp_path / "sync.jsonl")[-1]
    assert last["dropped"] == 2 and last["channels"] == {T.SUPERVISOR.name: 3}


def test_the_writers_warnings_reach_the_bus_as_events(tmp_path: Path) -> None:
    bus, clock = Bus(), SimClock()
    seen: list[Event] = []
    bus.subscribe(T.EVENT, seen.append)
    rec = Recorder(tmp_path / "r", bus, clock, {}, options=RecordOptions(video="none"))
    rec.writer.warnings.append("disk fills in 40 s at 18.0 MB/s")
    rec.mavlink_in(b"")
    rec.close()
    assert [(e.kind, e.severity, e.text) for e in seen] == [
        ("recording", "warning", "disk fills in 40 s at 18.0 MB/s")
    ]


def _record_frames(folder: Path, options: RecordOptions, n: int, dt_s: float) -> Recording:
    bus, clock = Bus(), SimClock()
    rec = Recorder(folder, bus, clock, {}, options=options)
    rng = np.random.default_rng(1)
    for k in range(n):
        clock.set(k * dt_s)
        img = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)  # incompressible
        bus.publish(T.FRAME, Frame(k * dt_s, img, k))
        bus.publish(T.SUPERVISOR, SupervisorState(k * dt_s, "FOLLOW", "following track 1"))
    rec.close()
    return Recording(folder)


def test_segments_rotate_and_each_closed_segment_is_a_complete_mcap_file(tmp_path: Path) -> None:
    r = _record_frames(tmp_path / "r", RecordOptions(video="both", segment_s=1.0), 8, 0.5)
    segs = r.segments()
    assert [p.name for p in segs] == [f"bus-{k:04d}.mcap" for k in range(4)]
    total = 0
    for p in segs:
        with open(p, "rb") as f:
            summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics is not None
        total += summary.statistics.channel_message_counts[
            next(c.id for c in summary.channels.values() if c.topic == T.SUPERVISOR.name)
        ]
    assert total == 8
    assert len(r.frame_index()) == 8 and all(r.frame_image(k) is not None for k in range(8))


def test_past_the_quota_the_oldest_video_goes_first_with_a_warning(tmp_path: Path) -> None:
    # 8 frames of 225 KB each (raw, incompressible) in 4 segments; quota 0.7 MB
    opts = RecordOptions(video="lossless", segment_s=1.0, max_gb=0.7 / 1024)
    r = _record_frames(tmp_path / "r", opts, 8, 0.5)
    left = sorted(p.name for p in r.folder.glob("frames-*.zst"))
    assert left == ["frames-0002.zst", "frames-0003.zst"]
    assert len(r.segments()) == 4  # the messages are kept while the video can go
    assert sum(p.stat().st_size for p in r.folder.iterdir()) <= 0.7 * 2**20
    assert r.frame_image(0) is None and r.frame_image(7) is not None
    summary = r.summary()
    assert summary is not None
    warnings = summary["warnings"]
    assert any("GB of its 0.000684 GB quota" in w for w in warnings)
    assert "quota: deleted frames-0000.zst" in warnings
