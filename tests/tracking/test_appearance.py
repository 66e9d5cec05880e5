"""Appearance: one distance, part by part; the subject's template and re-identification."""

import numpy as np

from chasecam.tracking import MultiTargetTracker, TrackerConfig
from chasecam.tracking.appearance import (
    PART_BINS,
    blend,
    descriptor_rows,
    distance_matrix,
)

DIM = 3 * PART_BINS
R = np.eye(3) * 0.09


def _desc(head: int, shirt: int, legs: int) -> np.ndarray:
    """A body descriptor whose parts each sit in one bin (−1: the part not seen)."""
    d = np.zeros(DIM)
    for p, b in enumerate((head, shirt, legs)):
        if b >= 0:
            d[p * PART_BINS + b] = 1.0
    return d


SUBJ, LOOK = _desc(10, 0, 5), _desc(8, 0, 8)  # same shirt; other helmet and shorts


def test_the_distance_is_the_mean_over_the_parts_both_rows_have():
    rows = descriptor_rows(
        np.array([SUBJ, _desc(10, 0, 8), LOOK, _desc(-1, 0, 5), _desc(10, 3, 5)]), 5, DIM
    )
    D = distance_matrix(rows[:1], rows)[0]
    np.testing.assert_allclose(D, [0.0, 1 / 3, 2 / 3, 0.0, 1 / 3], atol=1e-12)


def test_rows_without_a_descriptor_are_no_evidence_and_parts_are_normalised():
    rows = descriptor_rows([2.0 * SUBJ, None, np.zeros(DIM), -SUBJ, np.ones(5)], 5, DIM)
    assert np.isfinite(rows[0]).all() and np.isnan(rows[1:, 0]).all()
    np.testing.assert_allclose(rows[0], SUBJ)
    assert distance_matrix(rows, rows[:1])[1:].tolist() == [[0.0]] * 4


def test_a_descriptor_of_another_length_is_one_part():
    a, b = np.array([[1.0, 0, 0, 0]]), np.array([[0.0, 0, 1.0, 0]])
    assert distance_matrix(a, b)[0, 0] == 1.0 and distance_matrix(a, a)[0, 0] == 0.0


def test_the_running_mean_keeps_a_part_the_observation_did_not_see():
    t = descriptor_rows(np.array([SUBJ]), 1, DIM)
    o = descriptor_rows(np.array([_desc(-1, 0, 8)]), 1, DIM)
    m = blend(t, o, 0.5)[0].reshape(3, PART_BINS)
    assert m[0, 10] == 1.0  # head: the track's (not seen now)
    assert m[2, 5] == 0.5 and m[2, 8] == 0.5  # trousers: mixed


def _step(trk, t, pts, descs):
    pts = np.asarray(pts, float).reshape(-1, 3)
    return trk.step_arrays(t, pts, np.broadcast_to(R, (len(pts), 3, 3)), list(descs))


def test_the_template_is_learnt_at_selection_and_not_while_a_look_alike_is_near():
    trk = MultiTargetTracker(TrackerConfig(appearance_rate=0.5))
    for k in range(6):  # the subject alone
        _step(trk, k / 10, [[k / 10, 0, -1]], [SUBJ])
    trk.select_subject(track_id=1)
    np.testing.assert_allclose(trk.subject.template, SUBJ)
    # a look-alike walks beside it (1 m): the subject's detections now look half like it
    # (a blob shared by both), but nothing is learnt while someone is that near
    mixed = 0.5 * SUBJ + 0.5 * LOOK
    for k in range(6, 20):
        _step(trk, k / 10, [[k / 10, 0, -1], [k / 10, 1.0, -1]], [mixed, LOOK])
    assert trk.tracks.confirmed.sum() == 2
    np.testing.assert_allclose(trk.subject.template, SUBJ)
    # the look-alike walks off (3 m/s sideways): once it is far, the template follows
    # what the subject looks like now
    for k in range(20, 40):
        away = [k / 10, 1.0 + 0.3 * (k - 20), -1]
        _step(trk, k / 10, [[k / 10, 0, -1], away], [mixed, LOOK])
    assert distance_matrix(trk.subject.template[None], SUBJ[None])[0, 0] > 0.01


def _occlusion(desc: np.ndarray, speed_m_s: float, hits: int = 3) -> tuple[int, int, list[int]]:
    """The subject walks at 1 m/s, is hidden for 2 s, and reappears 4.5 m short of its
    prediction (outside the association gate: a new track, confirmed after ``hits``)
    looking like ``desc`` and moving at ``speed_m_s``; (the subject's id, how many
    re-identifications, the live ids)."""
    trk = MultiTargetTracker(
        TrackerConfig(
            accel_sigma_m_s2=0.3,
            gate_prob=0.99,
            reid_gate_prob=0.9999999,
            confirm_hits=hits,
            confirm_window=max(5, hits),
        )
    )
    n0 = max(10, hits + 3)
    for k in range(n0):
        _step(trk, k / 10, [[k / 10, 0, -1]], [SUBJ])
    sid = trk.subject.subject_id
    for k in range(n0, n0 + 20):
        _step(trk, k / 10, [], [])
    back = (n0 + 19) / 10 - 4.5
    for k in range(n0 + 20, n0 + 25 + hits):
        _step(trk, k / 10, [[back + speed_m_s * (k - n0 - 20) / 10, 0.0, -1.0]], [desc])
    return sid, trk.totals.reidentified, trk.tracks.ids.tolist()


def test_re_identification_takes_the_subject_back_and_refuses_a_look_alike():
    sid, reids, ids = _occlusion(SUBJ, 0.5)
    assert reids == 1 and ids == [sid]  # the reappearing subject took back its id
    sid, reids, ids = _occlusion(LOOK, 0.5)
    assert reids == 0 and sid in ids  # other shorts and helmet: a different person
    # only another helmet (distance ⅓: inside the association's gate, 0.6, outside
    # re-identification's, 0.25): not taken for the subject either
    sid, reids, ids = _occlusion(_desc(8, 0, 5), 0.5)
    assert reids == 0 and sid in ids


def _candidate_at_the_prediction(vel_n_m_s: float) -> int:
    """Re-identifications when a confirmed candidate in the subject's clothes appears at
    the coasting subject's predicted position, its velocity known to ±0.2 m/s."""
    trk = MultiTargetTracker(TrackerConfig(accel_sigma_m_s2=0.3))
    for k in range(10):
        _step(trk, k / 10, [[k / 10, 0, -1]], [SUBJ])
    for k in range(10, 30):
        _step(trk, k / 10, [], [])
    T = trk.tracks
    x = T.x[:1].copy()
    x[0, 3:6] = [vel_n_m_s, 0.0, 0.0]
    P = np.diag([0.09, 0.09, 0.09, 0.04, 0.04, 0.04])[None]
    T.append(x, P, np.array([99]), 3.0, T.app[:1].copy(), np.full((1, 4), np.nan))
    T.confirmed[-1] = True
    return trk.subject.update(trk)


def test_re_identification_refuses_a_candidate_going_another_speed():
    assert _candidate_at_the_prediction(1.0) == 1  # as fast as the subject was going
    assert _candidate_at_the_prediction(-3.0) == 0  # the same place, coming the other way
