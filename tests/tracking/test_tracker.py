"""The multi-target tracker: identities, M-of-N, deletion, merging, and bad input."""

import numpy as np

from chasecam.msgs import Detection, Observation, ObservationSet
from chasecam.tracking import MultiTargetTracker, TrackerConfig

R = np.eye(3) * 0.09


def _feed(trk, t, pts, rng=None, sigma=0.0):
    pts = np.asarray(pts, float).reshape(-1, 3)
    if rng is not None:
        pts = pts + rng.normal(0, sigma, pts.shape)
    return trk.step_arrays(t, pts, np.broadcast_to(R, (len(pts), 3, 3)))


def _id_near(trk, p):
    T = trk.tracks
    return int(T.ids[np.argmin(np.linalg.norm(T.x[:, :2] - np.asarray(p)[:2], axis=1))])


def test_two_walkers_crossing_keep_their_identities():
    rng = np.random.default_rng(0)
    trk = MultiTargetTracker()
    ids0 = None
    for k in range(120):
        t = k / 10
        a = [t * 1.5 - 9, 0.0, -1.0]  # walks north through the origin at t = 6 s
        b = [0.0, t * 1.2 - 7.2, -1.0]  # walks east through the origin at t = 6 s
        _feed(trk, t, [a, b], rng, 0.3)
        if k == 20:
            ids0 = (_id_near(trk, a), _id_near(trk, b))
    assert ids0 is not None and len(trk.tracks) == 2
    assert (_id_near(trk, a), _id_near(trk, b)) == ids0


def test_a_track_is_confirmed_after_m_of_n_hits_and_a_lone_false_alarm_dies():
    trk = MultiTargetTracker(TrackerConfig(confirm_hits=3, confirm_window=5))
    _feed(trk, 0.0, [[0, 0, 0], [50, 50, 0]])
    _feed(trk, 0.1, [[0.1, 0, 0]])
    assert not trk.tracks.confirmed.any()
    _feed(trk, 0.2, [[0.2, 0, 0]])
    statuses = {t.track_id: t.status for t in trk.track_set().tracks}
    assert statuses[1] == "confirmed" and statuses[2] == "tentative"
    for k in range(3, 6):
        _feed(trk, k / 10, [[k / 10, 0, 0]])
    assert trk.tracks.ids.tolist() == [1]


def test_an_uncovered_track_coasts_then_is_deleted_after_max_coast():
    trk = MultiTargetTracker(TrackerConfig(max_coast_s=1.0, auto_subject=False))
    for k in range(5):
        _feed(trk, k / 10, [[k / 10, 0, 0]])
    _feed(trk, 0.9, [])
    assert trk.track_set().tracks[0].status == "coasting"
    rep = _feed(trk, 1.6, [])
    assert rep.deleted == 1 and len(trk.tracks) == 0


def test_a_track_whose_uncertainty_grows_past_the_bound_is_deleted():
    trk = MultiTargetTracker(
        TrackerConfig(max_pos_sigma_m=2.0, max_coast_s=100.0, auto_subject=False)
    )
    for k in range(5):
        _feed(trk, k / 10, [[0, 0, 0]])
    _feed(trk, 1.0, [])
    assert len(trk.tracks) == 1
    _feed(trk, 5.0, [])
    assert len(trk.tracks) == 0


def test_empty_frames_from_the_start_give_no_tracks_and_no_error():
    trk = MultiTargetTracker()
    for k in range(3):
        rep = trk.step_arrays(k * 0.1, np.zeros((0, 3)), np.zeros((0, 3, 3)))
        assert rep.observations_in == 0
    assert trk.track_set().tracks == ()


def test_thousands_of_spurious_detections_are_capped_and_reported():
    rng = np.random.default_rng(2)
    trk = MultiTargetTracker(TrackerConfig(max_observations=64, max_tracks=100))
    for k in range(5):
        _feed(trk, k / 10, [[0, 0, 0]])
    junk = np.vstack([[[0.5, 0, 0]], rng.uniform(-500, 500, (5000, 3))])
    rep = _feed(trk, 0.5, junk)
    assert rep.dropped_cap == 5001 - 64 and "cap" in rep.notes[0]
    assert trk.tracks.x[trk.tracks.ids == 1, 0] > 0.1  # the real one was kept and used
    assert len(trk.tracks) <= 100
    assert trk.totals.dropped_cap == rep.dropped_cap


def test_observations_with_singular_or_non_finite_matrices_are_dropped_and_counted():
    trk = MultiTargetTracker()
    z = np.array([[0, 0, 0], [5, 0, 0], [np.nan, 0, 0], [9, 9, 0.0]])
    Rs = np.array([R, np.diag([1.0, 1.0, 0.0]), R, np.full((3, 3), np.inf)])
    rep = trk.step_arrays(0.0, z, Rs)
    assert rep.invalid == 3 and rep.births == 1 and "singular" in rep.notes[0]
    rep = trk.step_arrays(0.1, np.zeros((2, 3)), np.zeros((3, 3, 3)))  # shape mismatch
    assert rep.invalid == 2


def test_time_going_backwards_is_ignored_and_reported():
    trk = MultiTargetTracker()
    for k in range(4):
        _feed(trk, 1 + k / 10, [[k / 10, 0, 0]])
    x_before = trk.tracks.x.copy()
    rep = _feed(trk, 0.5, [[9, 9, 0]])
    assert rep.stale and "backwards" in rep.notes[0]
    np.testing.assert_array_equal(trk.tracks.x, x_before)
    rep = trk.step_arrays(float("nan"), np.zeros((0, 3)), np.zeros((0, 3, 3)))
    assert rep.stale


def test_a_duplicate_young_track_is_fused_into_the_older_one():
    trk = MultiTargetTracker(TrackerConfig(birth_exclusion_prob=0.0, merge_prob=0.9))
    for k in range(5):
        _feed(trk, k / 10, [[0, 0, 0]])
    _feed(trk, 0.5, [[0.0, 0, 0], [0.1, 0, 0]])  # split blob: a second track is born
    assert len(trk.tracks) == 2
    rep = _feed(trk, 0.6, [[0.0, 0, 0], [0.1, 0, 0]])
    assert rep.merged == 1 and trk.tracks.ids.tolist() == [1]


def test_step_on_messages_returns_six_state_tracks_with_full_covariance_for_ca_too():
    trk = MultiTargetTracker(TrackerConfig(motion_model="ca", accel_sigma_m_s2=0.5))
    det = Detection(
        0.0,
        0,
        np.array([10.0, 20]),
        np.eye(2),
        np.array([5.0, 10, 10, 20]),
        1.0,
        "colour",
        np.array([1.0, 0, 0, 0, 0, 0, 0, 0]),
    )
    for k in range(4):
        o = Observation(k / 10, np.array([k / 10, 0, -1]), R, "colour", det)
        ts = trk.step(ObservationSet(k / 10, (o,)))
    (t,) = ts.tracks
    assert t.state.shape == (6,) and t.cov.shape == (6, 6) and t.status == "confirmed"
    assert t.is_subject and t.vel_ned_m_s[0] > 0.3
