"""The scorer's framing_error_p95 and time_to_reacquire_s, from frame truth on the bus."""

import math

import numpy as np
import pytest

from chasecam.bench.scorer import Scorer
from chasecam.bus import Bus
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, PixelTruth
from chasecam.planning import ChaseConfig, EnvelopeConfig

W, H, FPS = 640, 480, 30.0


def frame(i, offset_px, visible=1.0):
    """Frame ``i`` with the subject ``offset_px`` right of the image centre."""
    u = W / 2 + offset_px
    inside = 0 <= u < W
    subj = PixelTruth(1, True, np.array([u, H / 2]), True, inside, np.zeros(4), visible)
    return FrameTruth(i / FPS, i, W, H, (subj,))


def score(offsets, visible=None, warmup_s=0.0):
    bus = Bus()
    s = Scorer(bus, ChaseConfig(), EnvelopeConfig(), 1.1, warmup_s)
    for i, off in enumerate(offsets):
        bus.publish(T.TRUTH_FRAME, frame(i, off, 1.0 if visible is None else visible[i]))
    return s.metrics(
        scenario="x", mode="vision", seed=1, sim_duration_s=len(offsets) / FPS, wall_s=1.0,
        pipeline_ms=[],
    )  # fmt: skip


def test_p95_is_the_95th_percentile_of_the_framing_errors():
    offsets = np.linspace(0.0, 64.0, 101)  # errors 0 … 0.1 image widths
    m = score(offsets)
    assert m.framing_error_median == pytest.approx(0.05, abs=1e-4)
    assert m.framing_error_p95 == pytest.approx(0.095, abs=1e-4)


def test_time_to_reacquire_is_the_longest_time_out_of_the_frame_or_hidden():
    n = int(FPS)
    offsets = [0.0] * n + [400.0] * n + [0.0] * n  # 1 s out of the image (u = 720)
    visible = [1.0] * 3 * n + [0.1] * (2 * n) + [1.0] * n  # then 2 s hidden by a canopy
    m = score(offsets + [0.0] * 3 * n, visible)
    assert m.in_frame_pct == pytest.approx(100.0 * 5 / 6, abs=0.1)
    assert m.time_to_reacquire_s == pytest.approx(2.0, abs=0.01)


def test_no_loss_gives_nan_and_a_loss_before_the_warm_up_is_not_counted():
    n = int(FPS)
    assert math.isnan(score([0.0] * n).time_to_reacquire_s)
    m = score([400.0] * n + [0.0] * 2 * n, warmup_s=1.5)
    assert math.isnan(m.time_to_reacquire_s)
