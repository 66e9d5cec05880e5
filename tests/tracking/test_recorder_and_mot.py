"""The recorder's export format and the motmetrics evaluation, on known answers."""

import dataclasses

import numpy as np
import pytest

from chasecam.bench.mot import Hypotheses, evaluate, ospa
from chasecam.bench.recorder import load, save, synthetic_recording


def _hyps(steps, swap_at=None, offset=0.0):
    out = []
    for i, s in enumerate(steps):
        ids = s.truth_ids.copy()
        if swap_at is not None and i >= swap_at:
            ids = ids[::-1].copy()
        st = np.hstack([s.truth_pos_m + offset, s.truth_vel_m_s])
        cov = np.tile(np.eye(6), (len(ids), 1, 1))
        out.append(Hypotheses(ids, st, cov, int(ids[0])))
    return out


def test_a_recording_survives_the_round_trip_through_its_file(tmp_path):
    steps = synthetic_recording(3, 20, np.random.default_rng(0), p_detect=0.7, clutter_per_step=1)
    save(steps, tmp_path / "r.npz")
    back = load(tmp_path / "r.npz")
    assert len(back) == 20
    for a, b in zip(steps, back, strict=True):
        assert a.stamp_s == b.stamp_s and a.subject_id == b.subject_id
        np.testing.assert_array_equal(a.z_m, b.z_m)
        np.testing.assert_array_equal(a.R_m2, b.R_m2)
        np.testing.assert_array_equal(a.truth_ids, b.truth_ids)
        np.testing.assert_array_equal(a.truth_pos_m, b.truth_pos_m)
        assert b.truth_vis_frac is None  # not recorded: read back as absent
        np.testing.assert_array_equal(b.visible_fraction(), a.truth_visible.astype(float))


def test_recorded_visible_fractions_survive_the_round_trip(tmp_path):
    steps = synthetic_recording(2, 5, np.random.default_rng(0))
    steps = [
        dataclasses.replace(s, truth_vis_frac=np.array([0.25 * i % 1, 0.5]))
        for i, s in enumerate(steps)
    ]
    save(steps, tmp_path / "r.npz")
    for a, b in zip(steps, load(tmp_path / "r.npz"), strict=True):
        np.testing.assert_array_equal(a.truth_vis_frac, b.truth_vis_frac)


def test_loading_a_file_that_is_not_a_recording_names_what_is_missing(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(2))
    with pytest.raises(ValueError, match="not a chasecam recording"):
        load(tmp_path / "x.npz")


def test_truth_as_hypotheses_scores_perfectly_and_a_swap_counts_two_switches():
    steps = synthetic_recording(2, 30, np.random.default_rng(1), spacing_m=1.0)
    perfect = evaluate(steps, _hyps(steps))
    assert perfect.mota == 1.0 and perfect.idf1 == 1.0 and perfect.id_switches == 0
    assert perfect.subject_flag_correct_pct == 100.0 and perfect.subject_vel_rmse_m_s == 0.0
    swapped = evaluate(steps, _hyps(steps, swap_at=15))
    assert swapped.id_switches == 2 and swapped.subject_id_switches == 1
    assert swapped.subject_flag_correct_pct == 100.0  # flag follows hypothesis id, not object
    far = evaluate(steps, _hyps(steps, offset=50.0))
    assert far.mota == -1.0  # every truth missed, every hypothesis false


def test_ospa_is_zero_for_equal_sets_and_the_cutoff_for_a_missing_set():
    a = np.array([[0.0, 0, 0], [5, 5, 0]])
    assert ospa(a, a) == 0.0
    assert ospa(a, np.zeros((0, 3)), cutoff_m=5.0) == 5.0
    assert ospa(a, a[:1], cutoff_m=4.0) == pytest.approx(np.sqrt(16 / 2))
