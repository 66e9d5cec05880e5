"""The tracker's output messages: built for the whole stack at once, checked as strictly
as one constructor call per track."""

import numpy as np
import pytest

from chasecam.msgs import Track
from chasecam.tracking import MultiTargetTracker


def _stack(rng: np.random.Generator, n: int):  # type: ignore[no-untyped-def]
    A = rng.normal(size=(n, 6, 6))
    P = A @ A.swapaxes(1, 2)
    return rng.normal(size=(n, 6)), 0.5 * (P + P.swapaxes(1, 2))


def test_many_tracks_equal_the_tracks_built_one_by_one() -> None:
    x, P = _stack(np.random.default_rng(0), 4)
    ids, status, subj = (
        [3, 5, 8, 9],
        ["tentative", "confirmed", "coasting", "confirmed"],
        [
            False,
            True,
            False,
            False,
        ],
    )
    many = Track.many(2.5, ids, x, P, status, subj)
    for k, t in enumerate(many):
        one = Track(2.5, ids[k], x[k], P[k], status[k], is_subject=subj[k])
        assert (t.stamp_s, t.track_id, t.status, t.is_subject) == (
            one.stamp_s,
            one.track_id,
            one.status,
            one.is_subject,
        )
        np.testing.assert_array_equal(t.state, one.state)
        np.testing.assert_array_equal(t.cov, one.cov)
        assert not t.state.flags.writeable and not t.cov.flags.writeable
    x[0, 0] = 99.0  # the messages hold copies
    assert many[0].state[0] != 99.0


def test_many_tracks_reject_what_the_constructor_rejects() -> None:
    x, P = _stack(np.random.default_rng(1), 3)
    args = ([1, 2, 3], ["confirmed"] * 3, [False] * 3)
    bad_x = x.copy()
    bad_x[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"state\[1\]: contains a non-finite value"):
        Track.many(0.0, args[0], bad_x, P, *args[1:])
    bad_p = P.copy()
    bad_p[2, 0, 5] += 1.0
    with pytest.raises(ValueError, match=r"cov\[2\]: matrix is not symmetric"):
        Track.many(0.0, args[0], x, bad_p, *args[1:])
    with pytest.raises(ValueError, match="expected shape"):
        Track.many(0.0, args[0], x[:, :5], P, *args[1:])
    with pytest.raises(ValueError, match="give N of each"):
        Track.many(0.0, [1, 2], x, P, *args[1:])
    # round-off asymmetry passes, as it does for one Track
    ok_p = P.copy()
    ok_p[0, 0, 1] *= 1 + 1e-13
    assert len(Track.many(0.0, args[0], x, ok_p, *args[1:])) == 3


def test_the_track_set_reports_every_live_track_with_its_status() -> None:
    trk = MultiTargetTracker()
    R = np.broadcast_to(np.eye(3) * 0.09, (2, 3, 3))
    for k in range(4):
        trk.step_arrays(k / 10, np.array([[k / 10, 0, 0], [20, 20 + k / 10, 0]]), R)
    trk.step_arrays(0.4, np.array([[0.4, 0, 0], [-30.0, 0, 0]]), R[:2])
    ts = trk.track_set()
    T = trk.tracks
    assert [t.track_id for t in ts.tracks] == T.ids.tolist()
    assert [t.status for t in ts.tracks] == ["confirmed", "coasting", "tentative"]
    assert [t.is_subject for t in ts.tracks] == [True, False, False]
    np.testing.assert_array_equal(np.array([t.state for t in ts.tracks]), T.x[:, :6])
    np.testing.assert_array_equal(np.array([t.cov for t in ts.tracks]), T.P[:, :6, :6])
    assert ts.subject() is ts.tracks[0] and ts.stamp_s == 0.4


def test_tracks_carry_the_box_of_the_detection_that_updated_them_and_record_it():
    from chasecam.msgs import TrackSet
    from chasecam.record.encode import from_plain, to_plain
    from chasecam.tracking import MultiTargetTracker

    trk = MultiTargetTracker()
    z = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    R = np.broadcast_to(np.eye(3) * 0.09, (2, 3, 3))
    box = np.array([[100.0, 100, 20, 40], [300.0, 100, 20, 40]])
    for k in range(4):
        trk.step_arrays(k / 10, z, R, None, box)
    ts = trk.track_set()
    assert [t.box_xywh_px.tolist() for t in ts.tracks] == box.tolist()
    trk.step_arrays(0.4, z[:1], R[:1], None, box[:1])  # the second is missed: it coasts
    ts = trk.track_set()
    assert ts.tracks[0].box_xywh_px is not None and ts.tracks[1].box_xywh_px is None
    back = from_plain(TrackSet, to_plain(ts))
    assert back.tracks[0].box_xywh_px.tolist() == box[0].tolist()
    assert back.tracks[1].box_xywh_px is None
    old = to_plain(ts)  # a recording made before the field existed still reads
    for t in old["tracks"]:
        del t["box_xywh_px"]
    assert from_plain(TrackSet, old).tracks[0].box_xywh_px is None
