"""The truth sidecar format round-trips exactly and rejects malformed lines by name."""

import json
import math

import numpy as np
import pytest

from chasecam.msgs.truth import FrameTruth, PixelTruth
from chasecam.sim.truth_io import TruthWriter, read_truth, sidecar_path


def _frame(seq: int) -> FrameTruth:
    a = PixelTruth(
        1,
        True,
        np.array([320.25, 240.5]),
        True,
        True,
        np.array([300.0, 200.0, 40.0, 90.0]),
        0.875,
        "walker",
    )
    b = PixelTruth(
        2, False, np.array([math.nan, math.nan]), False, False, np.zeros(4), 0.0, "cyclist"
    )
    return FrameTruth(seq / 30.0, seq, 640, 480, (a, b))


def test_the_sidecar_of_a_video_sits_beside_it_with_truth_jsonl_suffix(tmp_path):
    assert sidecar_path(tmp_path / "run.mp4") == tmp_path / "run.truth.jsonl"


def test_written_frames_read_back_with_the_same_fields(tmp_path):
    p = tmp_path / "t.truth.jsonl"
    with TruthWriter(p) as w:
        for k in (1, 2, 4):
            w.write(_frame(k))
    frames = read_truth(p)
    assert [f.frame_seq for f in frames] == [1, 2, 4]
    a, b = frames[2].actors
    assert a.kind == "walker" and a.is_subject and a.in_image
    assert a.centre_px.tolist() == [320.25, 240.5]
    assert a.box_xywh_px.tolist() == [300.0, 200.0, 40.0, 90.0]
    assert a.visible_fraction == 0.875
    assert not b.in_front and np.all(np.isnan(b.centre_px))


def test_each_line_has_exactly_the_documented_keys(tmp_path):
    p = tmp_path / "t.truth.jsonl"
    with TruthWriter(p) as w:
        w.write(_frame(3))
    d = json.loads(p.read_text().splitlines()[0])
    assert set(d) == {"frame", "stamp_s", "width_px", "height_px", "actors"}
    assert set(d["actors"][0]) == {
        "id",
        "kind",
        "is_subject",
        "centre_px",
        "in_image",
        "box_xywh_px",
        "visible_fraction",
    }
    assert d["actors"][1]["centre_px"] is None


def test_a_line_missing_a_key_is_rejected_naming_the_key_and_line(tmp_path):
    p = tmp_path / "bad.truth.jsonl"
    p.write_text('{"frame": 1, "stamp_s": 0.0, "width_px": 640, "actors": []}\n')
    with pytest.raises(ValueError, match=r"bad.truth.jsonl:1: missing key 'height_px'"):
        read_truth(p)
