"""Size consistency: a box far smaller than the tracked object does not update its track."""

import numpy as np
import pytest

from chasecam.tracking import MultiTargetTracker, TrackerConfig

R_PERSON = np.eye(3) * 0.04
R_SPECK = np.eye(3) * 0.01  # a small box's σ: the detector's shrinks with the box


def _walk(trk, t_end, extent_m=0.8):
    """A person walking north at 1 m/s, seen at 10 Hz with a 0.8 m box."""
    for k in range(int(t_end * 10)):
        t = k / 10
        trk.step_arrays(
            t, np.array([[t, 0.0, -1.0]]), R_PERSON[None], extent_m=np.array([extent_m])
        )


@pytest.mark.parametrize(("ratio", "pulled"), [(0.4, False), (0.0, True)])
def test_a_speck_beside_a_hidden_person_neither_pulls_its_track_nor_births_one(ratio, pulled):
    trk = MultiTargetTracker(TrackerConfig(min_extent_ratio=ratio))
    _walk(trk, 3.0)
    (tid,) = trk.tracks.ids.tolist()
    # hidden for 0.5 s (coasting), then a 0.15 m speck 1.2 m to its side
    for k in range(30, 35):
        trk.step_arrays(k / 10, np.zeros((0, 3)), np.zeros((0, 3, 3)))
    trk.step_arrays(3.5, np.array([[3.5, 1.2, -1.0]]), R_SPECK[None], extent_m=np.array([0.15]))
    T = trk.tracks
    row = int(np.flatnonzero(T.ids == tid)[0])
    assert bool(abs(T.x[row, 1]) > 0.5) == pulled
    assert len(T) == 1  # the speck is near the track: no new track either way
    assert T.extent_m[row] == pytest.approx(0.8 if not pulled else 0.8 + 0.1 * (0.15 - 0.8))


def test_a_person_whose_box_shrinks_slowly_is_still_tracked():
    """Coming out from behind a low wall, or turning: 0.8 → 0.4 m over 4 s, updated on."""
    trk = MultiTargetTracker(TrackerConfig())
    _walk(trk, 2.0)
    for k in range(20, 60):
        t = k / 10
        e = 0.8 - 0.4 * (k - 20) / 40
        rep = trk.step_arrays(t, np.array([[t, 0.0, -1.0]]), R_PERSON[None], extent_m=[e])
        assert rep.assigned == 1, f"t {t:.1f} s, box {e:.2f} m"


def test_observations_of_unknown_size_are_assigned_as_before():
    trk = MultiTargetTracker(TrackerConfig())
    _walk(trk, 2.0, extent_m=np.nan)
    rep = trk.step_arrays(2.0, np.array([[2.0, 0.0, -1.0]]), R_PERSON[None])
    assert rep.assigned == 1 and np.isnan(trk.tracks.extent_m).all()
