"""Counting the subject's occlusions and same-id re-acquisitions against truth."""

import dataclasses

import numpy as np

from chasecam.bench.mot import Hypotheses
from chasecam.bench.reacquire import reacquisitions
from chasecam.bench.recorder import synthetic_recording

RATE_HZ = 10.0


def _hidden(steps, spans):
    """The subject's visible fraction 0.1 inside each (start, end) span, else 1."""
    out = []
    for s in steps:
        vf = np.ones(len(s.truth_ids))
        if any(a <= s.stamp_s < b for a, b in spans):
            vf[0] = 0.1
        out.append(dataclasses.replace(s, truth_vis_frac=vf))
    return out


def _hyps(steps, ids_at, coast_spans=()):
    """Hypotheses on the truth; the subject's track id is ids_at(t), not updated in spans."""
    out = []
    for s in steps:
        sid = ids_at(s.stamp_s)
        ids = np.array([sid, 1000], dtype=np.int64)
        st = np.hstack([s.truth_pos_m, s.truth_vel_m_s])
        upd = np.array([not any(a <= s.stamp_s < b for a, b in coast_spans), True])
        out.append(Hypotheses(ids, st, np.tile(np.eye(6), (2, 1, 1)), sid, upd))
    return out


def _steps():
    return synthetic_recording(2, 200, np.random.default_rng(3), rate_hz=RATE_HZ)


def test_an_occlusion_ended_with_the_same_id_counts_as_reacquired():
    steps = _hidden(_steps(), [(5.0, 6.5), (10.0, 11.0)])
    res = reacquisitions(steps, _hyps(steps, lambda t: 7, [(5.0, 6.5), (10.0, 11.0)]))
    assert res.n == 2 and res.reacquired == 2 and res.censored == 0
    assert all(o.delay_s == 0.0 and o.id_before == 7 for o in res.occlusions)


def test_a_new_id_after_the_occlusion_is_not_reacquired():
    steps = _hidden(_steps(), [(5.0, 6.5)])
    res = reacquisitions(steps, _hyps(steps, lambda t: 7 if t < 6.0 else 8))
    assert res.n == 1 and res.reacquired == 0
    assert res.occlusions[0].id_before == 7 and res.occlusions[0].id_after == 8


def test_the_same_id_coming_back_only_after_the_window_is_not_reacquired():
    steps = _hidden(_steps(), [(5.0, 6.0)])
    hyps = _hyps(steps, lambda t: 7, coast_spans=[(5.0, 9.0)])  # no update until 9 s
    assert reacquisitions(steps, hyps, within_s=2.0).reacquired == 0
    assert reacquisitions(steps, hyps, within_s=4.0).reacquired == 1


def test_flickers_are_ignored_and_an_occlusion_at_the_end_is_censored():
    steps = _hidden(_steps(), [(5.0, 5.1), (19.0, 30.0)])  # 0.1 s flicker; hidden at the end
    res = reacquisitions(steps, _hyps(steps, lambda t: 7))
    assert res.n == 0 and res.censored == 1


def test_an_occlusion_of_a_subject_nobody_tracked_before_is_counted_apart():
    steps = _hidden(_steps(), [(5.0, 6.0)])
    hyps = _hyps(steps, lambda t: 7)
    hyps = [
        dataclasses.replace(h, subject_id=None) if s.stamp_s < 5.0 else h
        for s, h in zip(steps, hyps, strict=True)
    ]
    res = reacquisitions(steps, hyps)
    assert res.n == 0 and res.untracked_before == 1
