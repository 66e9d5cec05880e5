"""The fused mode's observation path: the phone's fixes in the subject's track, the
phone's offset and latency learnt while the camera sees, hand-overs without a jump."""

import math

import numpy as np
import pytest

from chasecam.msgs import Observation, ObservationSet
from chasecam.tracking import MultiTargetTracker
from chasecam.tracking.beacon_fusion import BeaconFuser
from chasecam.tracking.phone import PhoneConfig

FPS = 30
SEEDS = range(1, 6)
BLIND_S = (30.0, 40.0)
VISION_SIGMA_M = 0.15


def subject_at(t_s):
    """A rider weaving down a trail at 6 m/s (heading ±30° every 30 s): position,
    velocity (NED, m, m/s)."""
    w = 2 * math.pi / 30.0
    a = math.tan(math.radians(30)) * 6.0 / w
    p = np.array([6.0 * t_s, a * math.sin(w * t_s), -1.0])
    v = np.array([6.0, a * w * math.cos(w * t_s), 0.0])
    return p, v


def fly(correct=True, bias=(-2.0, 4.0), delay_s=0.8, noise_m=1.5, glitch_at_s=None, seed=1):
    """60 s of the rider seen by the camera (but blind over ``BLIND_S``) and by its phone
    (1 Hz, a constant ``bias``, ``delay_s`` old, a slowly wandering error of σ ``noise_m``).

    ``correct``: the fused mode's path (offset and latency); else the raw fix as it is.
    Returns (estimates [(t, pos)], fuser, refusals, the phone's last true error (n, e) m).
    """
    rng = np.random.default_rng(seed)
    tracker = MultiTargetTracker()
    fuser = BeaconFuser(PhoneConfig())
    err = rng.standard_normal(2) * noise_m
    est, refused, pending, vision_s = [], [], [], -math.inf
    for k in range(1, 60 * FPS + 1):
        t = k / FPS
        if k % FPS == 0:  # a fix arrives, taken ``delay_s`` ago
            err = 0.95 * err + math.sqrt(1 - 0.95**2) * noise_m * rng.standard_normal(2)
            p_then, _ = subject_at(t - delay_s)
            z = p_then.copy()
            z[:2] += err + np.array(bias)
            if glitch_at_s is not None and glitch_at_s <= t < glitch_at_s + 3:
                z[0] += 300.0
            pending.append((t, z))
        p, _ = subject_at(t)
        obs = []
        if not BLIND_S[0] <= t < BLIND_S[1]:
            z = p + VISION_SIGMA_M * rng.standard_normal(3)
            obs.append(Observation(t, z, VISION_SIGMA_M**2 * np.eye(3), "camera"))
        tracker.step(ObservationSet(t, tuple(obs)))
        sid = tracker.subject.subject_id
        if sid is None:
            pending = []
            continue
        T = tracker.tracks
        r = int(np.flatnonzero(T.ids == sid)[0])
        if T.updated[r]:
            vision_s = t
        if fuser.track_id != sid:
            fuser.start(sid, None)
        for arrival, z in pending:
            cov = np.diag([noise_m**2, noise_m**2, (1.5 * noise_m) ** 2])  # as reported
            if correct:
                ff = fuser.fix(t, z, cov, arrival, 0.0, T.x[r], T.P[r], t - vision_s <= 0.5)
                if ff.z_m is None:
                    refused.append((t, ff.reason))
                    continue
                tracker.observe(sid, ff.z_m, ff.R_m2, ff.floor_m2)
            else:
                tracker.observe(sid, z, cov)
        pending = []
        est.append((t, T.x[r, :3].copy()))
    return est, fuser, refused, err + np.array(bias)


def largest_step_m(est, t0, t1):
    """Largest frame-to-frame change of the estimate beyond the subject's own motion."""
    worst = 0.0
    for (ta, a), (tb, b) in zip(est, est[1:], strict=False):
        if t0 <= tb <= t1:
            moved = subject_at(tb)[0] - subject_at(ta)[0]
            worst = max(worst, float(np.linalg.norm((b - a - moved)[:2])))
    return worst


def error_m(est, t0, t1):
    return max(float(np.linalg.norm(e[:2] - subject_at(t)[0][:2])) for t, e in est if t0 <= t < t1)


@pytest.fixture(scope="module")
def runs():
    """(fused, raw) runs of seeds 1–5: a 4.5 m offset the phone does not report, fixes
    0.8 s old, a 1.5 m slowly wandering error."""
    return [(fly(correct=True, seed=s), fly(correct=False, seed=s)) for s in SEEDS]


def test_the_phones_offset_and_latency_are_learnt_while_the_camera_sees(runs):
    """Where the phone puts the rider (offset, minus latency × velocity) is learnt to a
    metre; the latency alone to 0.3 s (along the track the two trade off until it turns)."""
    v = subject_at(60.0)[1][:2]
    for (_, fuser, refused, true_err), _ in runs:
        assert refused == []
        f = fuser.filt
        assert f.bias_ne_m - f.latency_s * v == pytest.approx(true_err - 0.8 * v, abs=1.0)
        assert f.latency_s == pytest.approx(0.8, abs=0.3)


def test_vision_hands_the_track_to_the_phone_without_a_jump(runs):
    loss = [largest_step_m(f[0], BLIND_S[0] - 0.5, BLIND_S[0] + 3.0) for f, _ in runs]
    assert max(loss) < 1.5 and np.mean(loss) < 1.0


def test_the_phone_hands_the_track_back_to_vision_with_a_smaller_step_than_a_raw_fix(runs):
    """The step when the camera sees again is the error the phone-carried track had."""
    back = [largest_step_m(f[0], BLIND_S[1] - 0.5, BLIND_S[1] + 1.0) for f, _ in runs]
    raw = [largest_step_m(r[0], BLIND_S[1] - 0.5, BLIND_S[1] + 1.0) for _, r in runs]
    assert np.mean(back) < 0.5 * np.mean(raw) and max(back) < 5.0


def test_while_the_camera_is_blind_the_corrected_fixes_keep_the_track_nearer(runs):
    fused = [error_m(f[0], *BLIND_S) for f, _ in runs]
    raw = [error_m(r[0], *BLIND_S) for _, r in runs]
    assert np.mean(fused) < 0.5 * np.mean(raw) and max(fused) < 6.5


def test_while_the_camera_sees_the_fixes_do_not_move_the_track(runs):
    for (est, *_), _ in runs:
        assert error_m(est, 10.0, BLIND_S[0]) < 0.6


def test_a_glitch_is_refused_by_the_fused_gate():
    est, _, refused, _ = fly(glitch_at_s=33.0)
    assert len(refused) == 3 and all("m from the subject's track" in why for _, why in refused)
    assert error_m(est, *BLIND_S) < 6.5


def test_a_fix_too_old_is_not_fused():
    fuser = BeaconFuser(PhoneConfig(fuse_max_age_s=1.0))
    x, P = np.zeros(6), np.eye(6)
    ff = fuser.fix(10.0, np.zeros(3), np.eye(3) * 9, 8.5, 0.0, x, P, True)
    assert ff.z_m is None and "old" in ff.reason


def test_a_fix_alone_gives_the_track_no_detection_box():
    tracker = MultiTargetTracker()
    box = np.array([10.0, 20.0, 30.0, 40.0])
    for k in range(1, 10):
        t = k / FPS
        tracker.step_arrays(
            t, np.array([[0.0, 0.0, -1.0]]), 0.01 * np.eye(3)[None], None, box[None]
        )
    sid = int(tracker.tracks.ids[0])
    assert np.array_equal(tracker.track_set().tracks[0].box_xywh_px, box)
    tracker.step_arrays(10 / FPS, np.zeros((0, 3)), np.zeros((0, 3, 3)))
    assert tracker.observe(sid, np.array([0.5, 0.0, -1.0]), 4.0 * np.eye(3))
    trk = tracker.track_set().tracks[0]
    assert trk.status == "confirmed" and trk.box_xywh_px is None
