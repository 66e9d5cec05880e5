"""Camera sources by URI, the grabber's newest-frame hand-off, and camera-trouble reports."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from chasecam.bus import Bus
from chasecam.msgs import Event, Frame
from chasecam.msgs import topics as T
from chasecam.perception.grabber import CameraNode, Grabber
from chasecam.perception.sources import (
    CameraError,
    OpenCvSource,
    SimSource,
    gstreamer_available,
    open_source,
)


def _node(uri: str) -> tuple[CameraNode, list[Event], list[Frame], list[str]]:
    bus = Bus()
    events: list[Event] = []
    frames: list[Frame] = []
    lines: list[str] = []
    bus.subscribe(T.EVENT, events.append)
    bus.subscribe(T.FRAME, frames.append)
    node = CameraNode(
        bus, Grabber(open_source(uri)), clock=lambda: 12.5, log=lines.append, reopen_s=0.0
    )
    return node, events, frames, lines


def _write_clip(path: Path, n: int) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 30.0, (64, 48))
    for i in range(n):
        w.write(np.full((48, 64, 3), 20 * i % 255, np.uint8))
    w.release()


def test_uris_choose_the_backend_the_user_means() -> None:
    cases = {
        "v4l2:/dev/video0": ("/dev/video0", cv2.CAP_V4L2, True),
        "0": (0, cv2.CAP_V4L2, True),
        "v4l2:2": (2, cv2.CAP_V4L2, True),
        "clip.mp4": ("clip.mp4", cv2.CAP_FFMPEG, False),
        "file:a/b.avi": ("a/b.avi", cv2.CAP_FFMPEG, False),
        "rtsp://10.0.0.2/live": ("rtsp://10.0.0.2/live", cv2.CAP_FFMPEG, True),
        "gst:videotestsrc ! appsink": ("videotestsrc ! appsink", cv2.CAP_GSTREAMER, True),
    }
    for uri, (target, api, live) in cases.items():
        src = open_source(uri)
        assert isinstance(src, OpenCvSource), uri
        assert (src.target, src.api, src.is_live) == (target, api, live), uri
    assert isinstance(open_source("sim:"), SimSource)
    with pytest.raises(CameraError, match="empty camera URI"):
        open_source("  ")


def test_a_gstreamer_pipeline_without_gstreamer_says_so() -> None:
    if gstreamer_available():
        pytest.skip("this OpenCV has GStreamer")
    with pytest.raises(CameraError, match="no GStreamer support"):
        open_source("gst:videotestsrc ! appsink").open()


def test_a_file_that_ends_gives_one_error_line_and_one_event(tmp_path: Path) -> None:
    clip = tmp_path / "short.mp4"
    _write_clip(clip, 5)
    node, events, frames, lines = _node(str(clip))
    node.start()
    for _ in range(20):  # the pipeline keeps polling after the end: no more reports
        node.poll(timeout_s=1.0)
    node.stop()
    assert len(frames) == 5
    assert [f.seq for f in frames] == [1, 2, 3, 4, 5]
    assert len(lines) == 1 and len(events) == 1
    assert str(clip) in lines[0] and "end of stream after 5 frames" in lines[0]
    ev = events[0]
    assert (ev.kind, ev.severity, ev.stamp_s) == ("camera", "error", 12.5)
    assert str(clip) in ev.text


def test_a_device_that_does_not_exist_gives_one_error_line_and_one_event() -> None:
    node, events, frames, lines = _node("v4l2:/dev/video-chasecam-missing")
    node.start()
    for _ in range(5):
        node.poll(timeout_s=1.0)
    node.stop()
    assert frames == []
    assert len(lines) == 1 and len(events) == 1
    assert "/dev/video-chasecam-missing" in lines[0] and "does not exist" in lines[0]
    assert lines[0].startswith("chasecam: error: camera ")


def test_a_missing_video_file_is_reported_with_its_path(tmp_path: Path) -> None:
    node, events, _, lines = _node(str(tmp_path / "nope.mp4"))
    node.start()
    node.poll(timeout_s=1.0)
    node.poll(timeout_s=1.0)
    node.stop()
    assert len(lines) == 1 and "does not exist" in lines[0] and len(events) == 1


def test_a_live_source_hands_over_the_newest_frame_and_counts_the_dropped_ones() -> None:
    src = SimSource()
    src.is_live = True  # behave like a camera: frames the pipeline misses are dropped
    g = Grabber(src)
    for i in range(4):
        src.push(np.full((8, 8, 3), i, np.uint8), 0.1 * i)
    g.start()
    assert g.wait_captured(4, timeout_s=5.0)
    f = g.get()
    assert f is not None and f.seq == 4 and f.stamp_s == pytest.approx(0.3)
    assert int(f.image[0, 0, 0]) == 3
    assert g.dropped == 3 and g.get() is None
    g.stop()


def test_a_file_source_hands_over_every_frame_in_order(tmp_path: Path) -> None:
    clip = tmp_path / "c.mp4"
    _write_clip(clip, 12)
    g = Grabber(open_source(str(clip)))
    g.start()
    seqs = []
    while True:
        f = g.get(timeout_s=1.0)
        if f is None and (g.error is not None or g.finished()):
            break
        if f is not None:
            seqs.append(f.seq)
    g.stop()
    assert seqs == list(range(1, 13)) and g.dropped == 0
    assert g.error is not None and "end of stream" in g.error.reason
