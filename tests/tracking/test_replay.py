"""A recorded run replayed through a fresh tracker gives the companion's tracks exactly."""

import numpy as np

from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.bench.recorder import Recorder, load, save
from chasecam.tracking import MultiTargetTracker


def test_a_closed_loop_recording_replays_to_the_companions_own_tracks(tmp_path):
    sc = load_scenario("walk")
    box = {}

    def on_start(bus, companion):
        box["rec"] = Recorder(bus)

    _, companion, _ = run(sc, 1, 12.0, on_start=on_start)
    steps = box["rec"].steps
    assert sum(len(s.z_m) for s in steps) > 100
    # the localiser's common-mode factors are recorded (vehicle position, attitude, height)
    assert all(s.common_m is not None for s in steps)
    assert max(float(np.abs(s.common_m).max()) for s in steps if len(s.z_m)) > 0.01
    save(steps, tmp_path / "walk.npz")
    back = load(tmp_path / "walk.npz")
    for a, b in zip(steps, back, strict=True):
        np.testing.assert_array_equal(a.common_m, b.common_m)
    trk = MultiTargetTracker(sc.tracker)
    for s in back:
        s.feed(trk)
    live, ref = trk.tracks, companion.tracker.tracks
    np.testing.assert_array_equal(live.ids, ref.ids)
    np.testing.assert_allclose(live.x, ref.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(live.P, ref.P, rtol=0, atol=1e-12)
    np.testing.assert_allclose(live.C, ref.C, rtol=0, atol=1e-12)


def test_a_replay_without_the_common_mode_factors_is_not_the_same_filter():
    sc = load_scenario("walk")
    box = {}
    _, companion, _ = run(sc, 2, 6.0, on_start=lambda bus, c: box.setdefault("rec", Recorder(bus)))
    trk = MultiTargetTracker(sc.tracker)
    for s in box["rec"].steps:
        trk.step_arrays(s.stamp_s, s.z_m, s.R_m2, s.desc, s.box_px)  # L dropped
    assert len(trk.tracks) and len(companion.tracker.tracks)
    assert not np.allclose(trk.tracks.P, companion.tracker.tracks.P, atol=1e-6)
