"""Detectors scored from ground truth on a real rendered MP4 read back by cv2.VideoCapture."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from chasecam.app.cli import main
from chasecam.app.cmd_detect import detect_source
from chasecam.bench.detection import read_truth, truth_path_for


def test_the_rendered_video_is_a_real_mp4_with_one_truth_line_per_frame(walk_video: Path) -> None:
    cap = cv2.VideoCapture(str(walk_video))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    truth = read_truth(truth_path_for(walk_video))
    assert n == len(truth) >= 119
    subj = [a for a in truth[0]["actors"] if a["is_subject"]][0]
    assert subj["in_image"] and subj["visible_fraction"] > 0.9


@pytest.mark.parametrize("name", ["colour", "colour-roi", "colour-half"])
def test_colour_finds_the_walking_subject_in_every_well_visible_frame(
    walk_video: Path, name: str
) -> None:
    m = detect_source(
        str(walk_video), name, read_truth(truth_path_for(walk_video)), log=lambda s: None
    ).metrics
    assert m is not None
    assert m["recall_visible"] >= 0.97 and m["precision"] >= 0.99
    assert m["loc_err_median_px"] < 3.0


def test_the_colour_covariance_is_honest_on_the_walk(walk_video: Path) -> None:
    m = detect_source(
        str(walk_video), "colour", read_truth(truth_path_for(walk_video)), log=lambda s: None
    ).metrics
    assert m is not None and 1.2 <= m["nees"] <= 3.0


@pytest.mark.parametrize("name", ["mosse", "kcf", "kcf+colour"])
def test_trackers_seeded_by_the_operators_box_keep_the_subject(walk_video: Path, name: str) -> None:
    m = detect_source(
        str(walk_video), name, read_truth(truth_path_for(walk_video)), log=lambda s: None
    ).metrics
    assert m is not None and m["recall_visible"] >= 0.9 and m["precision"] >= 0.95


def test_chasecam_detect_writes_detections_and_prints_scores(
    walk_video: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d.jsonl"
    rc = main(
        [
            "detect",
            "--camera",
            str(walk_video),
            "--detector",
            "colour-roi",
            "--truth",
            str(truth_path_for(walk_video)),
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert len(lines) >= 119 and all(len(r["detections"]) >= 1 for r in lines)
    got = capsys.readouterr()
    m = json.loads(got.out)
    assert m["recall_visible"] >= 0.97
    assert got.err.count("chasecam: error: camera") == 1  # the file ended, said once


def test_chasecam_detect_on_a_missing_device_says_so_once_and_fails(
    capsys: pytest.CaptureFixture[str],
) -> None:
    rc = main(["detect", "--camera", "v4l2:/dev/video-chasecam-none", "--detector", "colour"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.count("chasecam: error: camera '/dev/video-chasecam-none'") == 0
    assert err.count("chasecam: error: camera 'v4l2:/dev/video-chasecam-none'") == 1
    assert "does not exist" in err


def test_chasecam_detect_rejects_a_bad_truth_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "t.jsonl"
    bad.write_text('{"frame": 0}\n')
    rc = main(["detect", "--camera", "x.mp4", "--truth", str(bad)])
    assert rc == 2 and "missing key 'actors'" in capsys.readouterr().err


def test_orb_template_matching_keeps_the_walking_subject(walk_video: Path) -> None:
    m = detect_source(
        str(walk_video), "orb-roi", read_truth(truth_path_for(walk_video)), log=lambda s: None
    ).metrics
    assert m is not None and m["recall_visible"] >= 0.9 and m["precision"] >= 0.9


def test_the_subjects_marker_is_read_with_no_false_claims(close_video: Path) -> None:
    m = detect_source(
        str(close_video), "aruco", read_truth(truth_path_for(close_video)), log=lambda s: None
    ).metrics
    assert m is not None and m["precision"] >= 0.99 and m["recall_visible"] >= 0.3
    assert m["claims"] >= 30
