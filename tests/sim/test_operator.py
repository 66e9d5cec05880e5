"""The operator in the simulator: taps the true subject's pixel, retries, re-selects."""

import numpy as np
import pytest

from chasecam.app.scenario import load_scenario
from chasecam.bus import Bus
from chasecam.msgs import Track, TrackSet
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, PixelTruth
from chasecam.schema import ConfigError, load
from chasecam.sim.operator import Operator, OperatorConfig


def _frame(bus, t, in_image=True):
    a = PixelTruth(1, True, np.array([200.0, 150]), True, in_image, np.array([190.0, 120, 20, 60]))
    b = PixelTruth(2, False, np.array([400.0, 150]), True, True, np.array([390.0, 120, 20, 60]))
    bus.publish(T.TRUTH_FRAME, FrameTruth(t, int(t * 30), 640, 480, (a, b)))


def _tracks(bus, t, subject):
    tr = Track(t, 5, np.zeros(6), np.eye(6), "confirmed", subject)
    bus.publish(T.TRACKS, TrackSet(t, (tr,)))


class _Companion:
    def __init__(self, answers):
        self.answers = list(answers)
        self.calls = []

    def select(self, **kw):
        self.calls.append(kw)
        return self.answers.pop(0) if self.answers else 5


def _play(cfg, answers, t_end=6.0, subject_until=None, in_image_from=0.0):
    bus, comp = Bus(), _Companion(answers)
    op = Operator(cfg, bus, comp.select, np.random.default_rng(3))
    for k in range(int(t_end * 10)):
        t = k / 10
        _frame(bus, t, in_image=t >= in_image_from)
        chased = op.chosen is not None and (subject_until is None or t < subject_until)
        _tracks(bus, t, chased)
        op.step(t)
    return op, comp


def test_the_operator_taps_the_true_subject_with_their_error_and_retries_each_second():
    op, comp = _play(OperatorConfig(select_at_s=2.0, pixel_sigma_px=5.0), [None, None, 5])
    assert [round(t, 1) for t, _, _ in op.taps] == [2.0, 3.0, 4.0]  # answered None twice
    taps = np.array([c["pixel_xy"] for c in comp.calls])
    assert np.all(np.abs(taps - [200.0, 150.0]) < 25) and np.any(taps != [200.0, 150.0])
    assert op.chosen == 5


def test_the_operator_waits_for_the_subject_to_come_into_view_and_can_drag_a_box():
    op, comp = _play(
        OperatorConfig(select_at_s=1.0, box=True, pixel_sigma_px=2.0), [], in_image_from=3.05
    )
    assert round(op.taps[0][0], 1) == 3.1 and len(op.taps) == 1
    x, y, w, h = comp.calls[0]["box_xywh_px"]
    assert abs(x - 190) < 10 and abs(w - 20) < 10 and abs(h - 60) < 10


def test_no_operator_never_taps_and_a_loss_brings_a_reselection_only_if_asked():
    op, comp = _play(OperatorConfig(), [])
    assert comp.calls == [] and op.chosen is None
    op, comp = _play(OperatorConfig(select_at_s=1.0), [], t_end=8.0, subject_until=3.0)
    assert len(comp.calls) == 1  # lost at 3 s, but no re-selection configured
    cfg = OperatorConfig(select_at_s=1.0, reselect_after_loss_s=2.0)
    op, comp = _play(cfg, [], t_end=8.0, subject_until=3.0)
    assert [round(t, 1) for t, _, _ in op.taps] == [1.0, 5.0, 7.1]  # lost again each time


def test_the_operator_block_is_validated_and_the_look_alike_scenes_have_one():
    with pytest.raises(ConfigError, match="pixel_sigma_px"):
        load(OperatorConfig, {"select_at_s": 5, "pixel_sigma_px": -1})
    for name in ("crowd", "trees", "bike", "sdd-roundabout", "sdd-gates"):
        assert load_scenario(name).operator.select_at_s >= 0, name
    assert load_scenario("walk").operator.select_at_s == -1
