"""Two look-alikes seen as one blob: neither track takes it, both stay, identities survive."""

import numpy as np
import pytest

from chasecam.tracking import MultiTargetTracker, TrackerConfig

R = np.eye(3) * 0.04


def _step(trk, t, pts):
    pts = np.asarray(pts, float).reshape(-1, 3)
    boxes = np.array([[100.0 + 50 * i, 200.0, 10.0, 30.0] for i in range(len(pts))])
    return trk.step_arrays(t, pts, np.broadcast_to(R, (len(pts), 3, 3)), boxes_px=boxes)


def _pair(t, half_gap):
    """Two people walking north side by side at 1 m/s, ``half_gap`` m either side of e = 0."""
    return [[t, -half_gap, -1.0], [t, half_gap, -1.0]]


def _run(mode):
    trk = MultiTargetTracker(TrackerConfig(merged_blob=mode))
    for k in range(30):  # apart: two blobs
        _step(trk, k / 10, _pair(k / 10, 0.35))
    T = trk.tracks
    west, east = (int(i) for i in T.ids[np.argsort(T.x[:, 1])])
    during = []
    for k in range(30, 45):  # 1.5 s side by side as one blob at the pair's centre
        t = k / 10
        _step(trk, t, [[t, 0.0, -1.0]])
        during.append(trk.track_set())
    for k in range(45, 60):  # apart again
        _step(trk, k / 10, _pair(k / 10, 0.35))
    T = trk.tracks
    after_west, after_east = (int(i) for i in T.ids[np.argsort(T.x[:, 1])])
    return (west, east), (after_west, after_east), during, trk


def test_a_merged_blob_updates_neither_track_and_both_stay_seen():
    (west, east), after, during, _ = _run("hold")
    for ts in during:
        by_id = {t.track_id: t for t in ts.tracks}
        assert west in by_id and east in by_id
        assert by_id[west].status == by_id[east].status == "confirmed"
        # each holds its own side (prediction), not the blob's centre at e = 0
        assert by_id[west].state[1] < -0.25 and by_id[east].state[1] > 0.25
        assert by_id[west].state[3] == pytest.approx(1.0, abs=0.2)
        # the blob's box is neither's: a track that keeps its last box as if it were
        # this frame's is judged by it (the identity metric read a look-alike's place)
        assert by_id[west].box_xywh_px is None and by_id[east].box_xywh_px is None
    assert after == (west, east)


def test_the_widened_update_drags_the_assigned_track_towards_the_blob():
    (west, east), after, during, _ = _run("widen")
    last = {t.track_id: t for t in during[-1].tracks}
    pulled = [abs(t.state[1]) for t in last.values() if t.track_id in (west, east)]
    assert min(pulled) < 0.25  # the owner moved towards the centre


@pytest.mark.parametrize(("radius_m", "held"), [(2.0, False), (3.0, True)])
def test_only_a_twin_within_the_merge_radius_makes_a_blob_a_merge(radius_m, held):
    trk = MultiTargetTracker(TrackerConfig(merge_radius_m=radius_m))
    big = np.eye(3)  # σ 1 m: the far track's gate holds the near one's observation
    for k in range(30):
        t = k / 10
        trk.step_arrays(t, np.array([[t, 0.0, -1.0], [t, 2.6, -1.0]]), np.stack([big, big]))
    T = trk.tracks
    near = int(T.ids[np.argmin(np.abs(T.x[:, 1]))])
    pred = T.x[T.ids == near][0, :3] + 0.1 * T.x[T.ids == near][0, 3:6]
    # the far one vanishes (it left the image); the near one's observation is 0.3 m east
    trk.step_arrays(3.0, np.array([[3.0, 0.3, -1.0]]), big[None])
    T = trk.tracks
    x = T.x[T.ids == near][0, :3]
    assert np.allclose(x, pred, atol=1e-6) == held
    assert T.last_update_s[T.ids == near][0] == 3.0
