"""Choosing the subject without an operator: the policy, said out loud, or ambiguity."""

import dataclasses

import numpy as np
import pytest

from chasecam.control import Supervisor
from chasecam.msgs import Track, TrackSet
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig
from chasecam.schema import ConfigError, load
from chasecam.tracking import MultiTargetTracker, TrackerConfig

R = np.eye(3) * 0.09


def _steps(trk, boxes, n=5, t0=0.0):
    pts = np.array([[10.0 * i, 0, 0] for i in range(len(boxes))])
    for k in range(n):
        trk.step_arrays(
            t0 + k / 10, pts, np.broadcast_to(R, (len(pts), 3, 3)), None, np.array(boxes, float)
        )


def _centre(**kw):
    trk = MultiTargetTracker(TrackerConfig(subject_policy="centre", **kw))
    trk.subject.image_centre_px = (320.0, 240.0)
    return trk


def test_the_centre_policy_takes_the_track_nearest_the_centre_and_says_why():
    trk = _centre()
    _steps(trk, [[20, 20, 20, 40], [300, 210, 20, 40], [500, 400, 20, 40]])
    k = trk.subject
    assert (k.subject_id, k.chosen_by, k.reason) == (
        2,
        "policy:centre",
        "nearest the centre at engage",
    )
    anns = k.take_announcements()
    assert [(a[1], a[3]) for a in anns] == [(2, "nearest the centre at engage")]


def test_two_tracks_equally_near_the_centre_are_ambiguous_and_said_so():
    trk = _centre()
    _steps(trk, [[260, 210, 20, 40], [360, 210, 20, 40]])  # 50 px each side of the centre
    k = trk.subject
    assert k.subject_id is None and k.ambiguous == [1, 2]
    (ann,) = k.take_announcements()
    assert ann[1] is None and ann[3].startswith("subject ambiguous: 2 candidates (tracks 1, 2)")
    # one walks off towards the edge: the other is clearly nearest, and is chosen
    _steps(trk, [[260, 210, 20, 40], [560, 210, 20, 40]], n=3, t0=0.5)
    assert k.subject_id == 1 and k.ambiguous == []


def test_the_oldest_policy_is_unchanged_and_the_phone_policy_waits_for_the_phone():
    trk = MultiTargetTracker()
    _steps(trk, [[260, 210, 20, 40], [360, 210, 20, 40]])
    assert trk.subject.subject_id == 1 and trk.subject.chosen_by == "auto"
    trk = MultiTargetTracker(TrackerConfig(subject_policy="phone"))
    _steps(trk, [[260, 210, 20, 40], [360, 210, 20, 40]])
    k = trk.subject
    assert k.subject_id is None
    assert [a[3] for a in k.take_announcements()] == [
        "waiting for the phone's fixes to pick the subject"
    ]
    assert k.switch_to(2, "phone", "the phone's fixes fit track 2")
    assert [t.track_id for t in trk.track_set().tracks if t.is_subject] == [2]


def test_an_unknown_policy_is_a_config_error_naming_the_key():
    with pytest.raises(ConfigError, match="subject_policy"):
        load(TrackerConfig, {"subject_policy": "nearest"})


def _track(tid, n, e):
    return Track(0.0, tid, np.array([n, e, -1.0, 0, 0, 0]), np.eye(6) * 0.1, "confirmed", False)


def test_the_supervisor_frames_the_group_of_ambiguous_candidates():
    sup = Supervisor(ChaseConfig(), Envelope(EnvelopeConfig()))
    a, b = _track(1, 20.0, -3.0), _track(2, 20.0, 3.0)
    sup.candidates = (a, b)
    sup.on_tracks(TrackSet(0.0, (a, b)), 0.0)
    g = sup.subject
    assert g is not None and g.track_id == 0
    assert np.allclose(g.pos_ned_m, [20.0, 0.0, -1.0])
    assert g.cov[1, 1] > 9.0  # the spread of the group is in its covariance
    assert sup._following() == "subject ambiguous: 2 candidates: framing the group"
    sup.candidates = ()
    sup.on_tracks(TrackSet(0.1, (dataclasses.replace(a, is_subject=True), b)), 0.1)
    sup.subject_why = "nearest the centre at engage"
    assert sup._following() == "following track 1 (nearest the centre at engage)"


def _two_lookalikes_side_by_side():
    """walk's subject and a look-alike in the same clothes 1.5 m to its east, walking the
    same straight line at the same speed; nobody chooses; the centre policy."""
    from chasecam.app.scenario import load_scenario
    from chasecam.sim.operator import OperatorConfig

    sc = load_scenario("walk")
    subj = dataclasses.replace(sc.actors[0], turn_max_deg=0.0, speed_spread_m_s=0.0)
    twin = dataclasses.replace(subj, start_e_m=subj.start_e_m + 1.5, is_subject=False)
    return dataclasses.replace(
        sc,
        name="two-look-alikes",
        actors=[subj, twin],
        operator=OperatorConfig(),
        tracker=dataclasses.replace(sc.tracker, subject_policy="centre"),
    )


@pytest.mark.slow
def test_two_look_alikes_with_no_operator_are_reported_ambiguous_and_framed_as_a_group():
    from chasecam.app.run_sim import run
    from chasecam.msgs import topics as T

    states = []

    def on_start(bus, companion):
        bus.subscribe(T.SUPERVISOR, states.append)

    metrics, companion, _ = run(_two_lookalikes_side_by_side(), 1, 30.0, on_start=on_start)
    said = [e.text for e in companion.events if e.kind == "subject"]
    assert any(t.startswith("subject ambiguous: 2 candidates") for t in said), said
    assert any(s.reason.startswith("subject ambiguous: 2 candidates") for s in states)
    # never a silent wrong chase: nothing is chased but the group, or the subject
    assert metrics.wrong_subject_pct == 0.0 and metrics.no_subject_pct > 50.0
    assert metrics.in_frame_pct > 90.0


def _lose_the_first_of_two(heard_s):
    """Tracks 1 and 2, 30 m apart, confirmed (the oldest policy takes 1); then only 2 is
    seen until 1 is deleted. ``heard_s``: when the phone's witness last heard a fix."""
    trk = MultiTargetTracker()
    R2 = np.broadcast_to(R, (2, 3, 3))
    for k in range(5):
        trk.step_arrays(k / 10, np.array([[0.0, 0, 0], [30.0, 0, 0]]), R2)
    assert trk.subject.subject_id == 1
    t = 0.5
    for _ in range(200):
        trk.subject.heard_phone(t + heard_s)
        trk.step_arrays(t, np.array([[30.0, 0, 0]]), R[None])
        t += 0.1
        if 1 not in set(trk.tracks.ids.tolist()):
            break
    assert 1 not in set(trk.tracks.ids.tolist())
    return trk.subject


def test_a_subject_lost_while_the_phone_speaks_is_not_guessed_but_waited_for():
    k = _lose_the_first_of_two(heard_s=-0.5)  # a fix half a second ago, every step
    assert k.subject_id is None  # no guess among the look-alikes: the witness will choose
    texts = [a[3] for a in k.take_announcements()]
    assert "track 1 lost" in texts
    assert "subject lost: waiting for the phone's fixes to find it again" in texts


def test_with_the_phone_silent_a_lost_subject_is_guessed_by_the_policy_again():
    k = _lose_the_first_of_two(heard_s=-100.0)
    assert k.subject_id == 2 and k.chosen_by == "auto"
