"""The subject: operator choice by id or pixel, and re-identification after occlusion."""

import numpy as np

from chasecam.tracking import MultiTargetTracker, TrackerConfig

R = np.eye(3) * 0.09
RED = np.array([0.9, 0.1, 0, 0, 0, 0, 0, 0])


def _step(trk, t, pts, boxes=None):
    pts = np.asarray(pts, float).reshape(-1, 3)
    descs = [RED] * len(pts)
    return trk.step_arrays(t, pts, np.broadcast_to(R, (len(pts), 3, 3)), descs, boxes)


def _two(trk, n=5):
    for k in range(n):
        _step(
            trk,
            k / 10,
            [[0, 0, 0], [10, 0, 0]],
            np.array([[100, 100, 20, 40], [300, 100, 20, 40]], float),
        )


def test_the_operator_chooses_the_subject_by_track_id_and_an_unknown_id_is_refused():
    trk = MultiTargetTracker()
    _two(trk)
    assert trk.subject.subject_id == 1  # automatic first choice: the oldest
    assert trk.select_subject(track_id=2) == (2, "subject is track 2")
    sid, msg = trk.select_subject(track_id=99)
    assert sid is None and "no live track 99" in msg and trk.subject.subject_id == 2
    assert [t.track_id for t in trk.track_set().tracks if t.is_subject] == [2]


def test_the_operator_chooses_the_subject_by_a_pixel_of_the_video():
    trk = MultiTargetTracker()
    _two(trk)
    assert trk.select_subject(pixel_xy=(310, 130))[0] == 2  # inside the second box
    assert trk.select_subject(pixel_xy=(95, 95))[0] == 1  # near the first box
    sid, msg = trk.select_subject(pixel_xy=(600, 450))
    assert sid is None and "no track at the tap (600, 450)" in msg and trk.subject.subject_id == 1


def test_the_subject_keeps_its_id_after_an_occlusion_beside_a_look_alike():
    rng = np.random.default_rng(4)
    trk = MultiTargetTracker(TrackerConfig(max_coast_s=1.0))

    def subj(t):
        return [1.5 * t, 0.0, -1.0]

    def other(t):
        return [1.5 * t, 6.0 - 0.3 * t, -1.0]

    for k in range(100):  # 10 s; the subject is hidden from 4 s to 7 s
        t = k / 10
        pts = [other(t)] if 4.0 <= t < 7.0 else [subj(t), other(t)]
        _step(trk, t, np.array(pts) + rng.normal(0, 0.2, (len(pts), 3)))
        if k == 10:
            trk.select_subject(track_id=int(trk.tracks.ids[np.argmin(trk.tracks.x[:, 1])]))
            sid = trk.subject.subject_id
    (s,) = [t for t in trk.track_set().tracks if t.is_subject]
    assert s.track_id == sid and s.status == "confirmed"
    assert np.linalg.norm(s.pos_ned_m[:2] - np.array(subj(9.9))[:2]) < 1.0


def test_a_new_track_near_the_lost_subjects_prediction_takes_over_its_id():
    trk = MultiTargetTracker(
        TrackerConfig(accel_sigma_m_s2=0.3, gate_prob=0.99, reid_gate_prob=0.9999999)
    )
    for k in range(10):
        _step(trk, k / 10, [[k / 10, 0, -1]])
    sid = trk.subject.subject_id
    for k in range(10, 30):
        _step(trk, k / 10, [])
    # it reappears 4.5 m short of its prediction (it stopped): outside the gate, so a new
    # track is born; once confirmed it lies in the re-id region and looks the same
    reids = 0
    for k in range(30, 36):
        reids += _step(trk, k / 10, [[2.9 - 4.5 + (k - 30) * 0.05, 0.0, -1.0]]).reidentified
    assert reids == 1 and trk.tracks.ids.tolist() == [sid] and trk.subject.subject_id == sid
    assert abs(trk.tracks.x[0, 0] - (-1.35)) < 0.5  # the estimate follows the new sighting


def test_switch_to_takes_only_a_live_track_and_records_who_chose_and_why():
    trk = MultiTargetTracker()
    _two(trk)
    keeper = trk.subject
    assert keeper.candidates() == [1, 2]
    keeper.take_announcements()
    assert keeper.switch_to(2, "phone", "the phone's fixes support track 2")
    assert (keeper.subject_id, keeper.chosen_by) == (2, "phone")
    assert keeper.reason == "the phone's fixes support track 2"
    (ann,) = keeper.take_announcements()
    assert ann[1:] == (2, "phone", "the phone's fixes support track 2")
    assert not keeper.switch_to(7, "phone", "no such track")
    assert keeper.subject_id == 2 and keeper.take_announcements() == []
    assert [t.track_id for t in trk.track_set().tracks if t.is_subject] == [2]


def _cam_pose():
    from chasecam.geometry import PinholeCamera
    from chasecam.localisation.pose_buffer import CameraPose

    cam = PinholeCamera.from_hfov(640, 480, 75.0)
    # 14 m up at the origin looking north, 35° down
    pose = CameraPose(
        0.0,
        np.array([0.0, 0.0, -14.0]),
        np.eye(3) * 0.01,
        0.0,
        np.radians(-35.0),
        0.0,
        0.01,
        0.01,
        0.01,
    )
    return cam, pose


def _px(cam, pose, x):
    from chasecam.tracking.projection import projector

    return projector(cam, pose)(np.atleast_2d(x), np.zeros((1, 3, 3)))[0][0]


def test_a_tap_takes_only_a_track_at_the_tap_else_the_next_detection_there():
    from chasecam.tracking.projection import projector

    cam, pose = _cam_pose()
    proj = projector(cam, pose)
    trk = MultiTargetTracker()
    near, far = np.array([20.0, 0.0, -1.0]), np.array([20.0, 3.0, -1.0])
    for k in range(5):  # only the look-alike 3 m beside the subject is detected
        _step(trk, k / 10, [far], np.array([[*(_px(cam, pose, far) - [10, 20]), 20, 40]]))
    tap = _px(cam, pose, near)
    sid, msg = trk.select_subject(pixel_xy=tuple(tap), project=proj)
    assert sid is None and "will start from the next detection there" in msg
    assert trk.subject.subject_id == 1  # the automatic choice, unchanged
    # the subject comes into view at the tap: its new track is the subject
    box = np.array([[*(_px(cam, pose, far) - [10, 20]), 20, 40], [*(tap - [10, 20]), 20, 40]])
    _step(trk, 0.5, [far, near], box)
    assert trk.subject.subject_id == 2 and trk.subject.chosen_by == "operator"
    assert trk.subject.pending is None


def test_a_tap_on_a_coasting_track_takes_it_within_its_projected_uncertainty_only():
    from chasecam.tracking.projection import projector

    cam, pose = _cam_pose()
    proj = projector(cam, pose)
    trk = MultiTargetTracker()
    a, b = np.array([20.0, 0.0, -1.0]), np.array([20.0, 6.0, -1.0])
    for k in range(5):
        _step(trk, k / 10, [a, b])  # no boxes: only projection can place them
    assert trk.select_subject(pixel_xy=tuple(_px(cam, pose, b) + [4, -6]), project=proj)[0] == 2
    mid = (_px(cam, pose, a) + _px(cam, pose, b)) / 2  # between them, far from both
    sid, _ = trk.select_subject(pixel_xy=tuple(mid), project=proj)
    assert sid is None and trk.subject.subject_id == 2


def test_a_pending_tap_expires_and_says_so():
    trk = MultiTargetTracker()
    _two(trk)
    trk.subject.take_announcements()
    trk.select_subject(pixel_xy=(600, 450))
    for k in range(5, 40):
        _two_at(trk, k / 10)
    assert trk.subject.pending is None and trk.subject.subject_id == 1
    (ann,) = trk.subject.take_announcements()
    assert "expired" in ann[3]


def _two_at(trk, t):
    _step(
        trk, t, [[0, 0, 0], [10, 0, 0]], np.array([[100, 100, 20, 40], [300, 100, 20, 40]], float)
    )


def test_a_box_dragged_round_the_subject_takes_its_track():
    trk = MultiTargetTracker()
    _two(trk)
    assert trk.select_subject(box_xywh_px=(290, 90, 40, 60))[0] == 2
    sid, msg = trk.select_subject(box_xywh_px=(400, 300, 40, 60))
    assert sid is None and "no track at the box" in msg
