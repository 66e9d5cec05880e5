"""Identity metrics from truth: which actor's pixels a track's detections were."""

import math

import numpy as np

from chasecam.bench.identity import CLUTTER, IdentityScorer, box_identity
from chasecam.msgs import Track, TrackSet
from chasecam.msgs.truth import FrameTruth, PixelTruth

SUBJ, OTHER = 1, 2


def _ft(t, subj_box=(100, 100, 40, 80), other_box=(300, 100, 40, 80), other_vis=1.0):
    actors = (
        PixelTruth(SUBJ, True, np.array([120.0, 140]), True, True, np.array(subj_box, float)),
        PixelTruth(
            OTHER, False, np.array([320.0, 140]), True, True, np.array(other_box, float), other_vis
        ),
    )
    return FrameTruth(t, int(t * 10), 640, 480, actors)


def _ts(t, chased, boxes):
    """Tracks 1 and 2 (and more) with the given boxes (None: coasting); ``chased`` is_subject."""
    tracks = tuple(
        Track(t, tid, np.zeros(6), np.eye(6), "confirmed", tid == chased, box)
        for tid, box in boxes.items()
    )
    return TrackSet(t, tracks)


ON_SUBJ = np.array([105.0, 110, 20, 30])  # a shirt-sized box inside the subject
ON_OTHER = np.array([305.0, 110, 20, 30])


def test_a_box_belongs_to_the_actor_holding_it_and_a_hidden_actor_loses_it():
    assert box_identity(ON_SUBJ, _ft(0)) == SUBJ
    assert box_identity(ON_OTHER, _ft(0)) == OTHER
    assert box_identity(np.array([500.0, 400, 10, 10]), _ft(0)) == CLUTTER
    # the other actor stands in front of the subject, which is mostly hidden
    ft = _ft(0, other_box=(100, 100, 40, 80), other_vis=1.0)
    ft = FrameTruth(
        0,
        0,
        640,
        480,
        (
            ft.actors[0].__class__(
                SUBJ, True, np.array([120.0, 140]), True, True, np.array([100.0, 100, 40, 80]), 0.2
            ),
            ft.actors[1],
        ),
    )
    assert box_identity(ON_SUBJ, ft) == OTHER


def _run(chase_plan, warmup=0.0):
    """chase_plan: per frame (chased track id or None, box of track 1, box of track 2)."""
    sc = IdentityScorer(warmup)
    for k, (chased, b1, b2) in enumerate(chase_plan):
        t = k / 10
        sc.on_frame(_ft(t))
        sc.on_tracks(_ts(t, chased, {1: b1, 2: b2}))
    return sc.result()


def test_a_chase_of_the_subject_is_right_and_a_switch_is_timed_until_corrected():
    right = [(1, ON_SUBJ, ON_OTHER)] * 10
    r = _run(right)
    assert r.wrong_subject_pct == 0.0 and r.subject_id_switches == 0
    assert math.isnan(r.time_to_correct_s)
    # chases track 2 (the other actor) for 5 frames, coasting for 2 of them, then back
    plan = right[:5] + [(2, ON_SUBJ, ON_OTHER)] * 3 + [(2, ON_SUBJ, None)] * 2 + right[:10]
    r = _run(plan)
    assert r.wrong_subject_pct == 25.0 and r.subject_id_switches == 1
    assert abs(r.time_to_correct_s - 0.5) < 1e-9
    assert r.no_subject_pct == 0.0


def test_identity_is_by_pixels_not_by_track_id_and_never_tracked_is_a_failure():
    # track 1 sits on the other actor all along: chasing it is wrong, never right
    r = _run([(1, ON_OTHER, ON_SUBJ)] * 10)
    assert r.wrong_subject_pct == 100.0 and r.subject_id_switches == 2
    assert abs(r.time_to_correct_s - 0.9) < 1e-9  # never corrected: until the last frame
    # nothing chased at all: no wrong chase, but never tracked counts as a switch
    r = _run([(None, ON_SUBJ, ON_OTHER)] * 10)
    assert r.no_subject_pct == 100.0 and r.wrong_subject_pct == 0.0
    assert r.subject_id_switches == 1


def test_frames_before_the_warm_up_are_not_scored_but_teach_identities():
    plan = [(None, ON_SUBJ, ON_OTHER)] * 5 + [(1, None, None)] * 5  # coasts after warm-up
    r = _run(plan, warmup=0.45)
    assert r.wrong_subject_pct == 0.0 and r.no_subject_pct == 0.0


def test_the_time_to_find_runs_from_the_phones_first_fix_to_the_first_right_chase():
    from chasecam.msgs.truth import BeaconSent

    sc = IdentityScorer(warmup_s=0.5)  # the warm-up does not hide the finding
    plan = [(None, ON_SUBJ, ON_OTHER)] * 3 + [(2, ON_SUBJ, ON_OTHER)] * 2 + [(1, ON_SUBJ, None)] * 5
    for k, (chased, b1, b2) in enumerate(plan):
        t = k / 10
        if k in (1, 2):
            sc.on_beacon_sent(BeaconSent(t))  # the second fix does not restart it
        sc.on_frame(_ft(t))
        sc.on_tracks(_ts(t, chased, {1: b1, 2: b2}))
    assert abs(sc.result().time_to_find_s - 0.4) < 1e-9  # fix at 0.1, right at 0.5
    # no phone: from the start; never found: until the last frame
    assert abs(_run([(1, ON_SUBJ, None)] * 3 + [(2, ON_SUBJ, ON_OTHER)]).time_to_find_s) < 1e-9
    assert abs(_run([(2, ON_SUBJ, ON_OTHER)] * 10).time_to_find_s - 0.9) < 1e-9
