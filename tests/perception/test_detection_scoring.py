"""The detection scorer: claims against true boxes, recall by visibility, NEES."""

from __future__ import annotations

import numpy as np
import pytest

from chasecam.bench.detection import DetectionScorer
from chasecam.msgs import Detection, DetectionSet


def _truth(box: list[float], vis: float, centre: list[float] | None) -> dict:
    return {
        "frame": 0,
        "actors": [
            {
                "id": 1,
                "is_subject": True,
                "in_image": vis > 0,
                "box_xywh_px": box,
                "centre_px": centre,
                "visible_fraction": vis,
            },
            {
                "id": 2,
                "is_subject": False,
                "in_image": True,
                "box_xywh_px": [200, 0, 10, 30],
                "centre_px": [205, 15],
                "visible_fraction": 1.0,
            },
        ],
    }


def _dets(*centres: tuple[float, float], var: float = 1.0) -> DetectionSet:
    d = tuple(
        Detection(0.0, 0, np.array(c), np.eye(2) * var, np.array([c[0], c[1], 1, 1]), 0.5, "t")
        for c in centres
    )
    return DetectionSet(0.0, 0, d, 320, 240)


def test_a_claim_inside_the_subjects_box_is_correct_and_one_on_a_look_alike_is_not() -> None:
    s = DetectionScorer("t")
    assert s.add(_truth([10, 10, 10, 30], 1.0, [15, 25]), _dets((16, 25))) is True
    assert s.add(_truth([10, 10, 10, 30], 1.0, [15, 25]), _dets((205, 15), (15, 25))) is False
    assert s.add(_truth([10, 10, 10, 30], 1.0, [15, 25]), _dets()) is None
    m = s.metrics()
    assert (m.claims, m.correct, m.visible_frames) == (2, 1, 3)
    assert m.precision == pytest.approx(0.5) and m.recall_visible == pytest.approx(1 / 3, abs=1e-4)
    assert m.loc_err_median_px == pytest.approx(1.0) and m.nees == pytest.approx(1.0)


def test_a_half_hidden_subject_counts_for_any_visibility_recall_only() -> None:
    s = DetectionScorer("t", min_visible=0.8)
    s.add(_truth([10, 10, 10, 30], 0.5, [15, 25]), _dets((15, 25), var=4.0))
    s.add(_truth([0, 0, 0, 0], 0.0, None), _dets((100, 100)))  # claim with no subject: wrong
    m = s.metrics()
    assert m.visible_frames == 0 and m.any_visible_frames == 1 and m.recall_any == 1.0
    assert m.precision == 0.5 and np.isnan(m.recall_visible) and m.nees == 0.0
