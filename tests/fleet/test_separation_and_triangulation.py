"""Keeping apart from peers (planning/separation.py) and triangulating the subject with a
peer's bearing (localisation/peer_triangulate.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from builders import flying
from hypothesis import given, settings
from hypothesis import strategies as st

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.localisation.peer_triangulate import sighting, with_peer
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.msgs import Detection, Observation
from chasecam.msgs.fleet import PeerState
from chasecam.planning.separation import Separation, SeparationConfig

CAM = PinholeCamera.from_hfov(640, 480, 70.0)


def peer(name: str, pos, stamp_s: float = 10.0, vel=(0.0, 0.0, 0.0), sigma: float = 0.5):
    return PeerState(name, stamp_s, np.array(pos, float), np.array(vel, float), sigma, "FOLLOW")


def test_a_target_next_to_a_peer_is_moved_out_of_its_keep_out() -> None:
    sep = Separation(SeparationConfig(min_separation_m=5.0))
    sep.on_peer(peer("b", [10.0, 0.0, -12.0]))
    me = flying(10.0, alt=12.0, pos_ne=(0.0, 0.0))
    r = sep.radius_m(sep.peers["b"], 0.0, 10.0)  # own σ: the builder's covariance is I
    target, vel = sep.apply(np.array([8.0, 0.0, -12.0]), np.array([2.0, 0.0, 0.0]), me, 10.0)
    assert np.hypot(target[0] - 10.0, target[1]) >= r - 1e-9 > 5.0
    assert vel is not None and vel[0] <= 1e-9  # no feed-forward towards the peer
    far, _ = sep.apply(np.array([-30.0, 0.0, -12.0]), None, me, 10.0)
    assert far.tolist() == [-30.0, 0.0, -12.0]  # far away: untouched


def test_a_cone_vantage_near_a_peers_bearing_turns_away_until_the_rays_meet_at_90_deg():
    subject = np.array([0.0, 0.0, -1.0])
    sep = Separation(SeparationConfig(spread_deg=90.0, spread_step_deg=20.0), "a")
    sep.on_peer(peer("b", [10.0, 0.0, -12.0]))  # north of the subject
    v = np.array([10.0 * np.cos(0.5), 10.0 * np.sin(0.5), -12.0])  # 28.6° east of it
    bearings = []
    for _ in range(8):  # the vehicle goes where it is sent; the cone keeps its bearing
        v = sep.spread(v, subject, 10.0)
        bearings.append(np.degrees(np.arctan2(v[1], v[0])))
        assert abs(np.hypot(v[0], v[1]) - 10.0) < 1e-9 and v[2] == -12.0  # radius, height kept
    assert np.all(np.diff(bearings[:3]) == pytest.approx(20.0))  # at most 20° a step, away
    assert bearings[-1] == pytest.approx(90.0)  # then held at the spread, not beyond
    far = np.array([-10.0, 0.0, -12.0])  # opposite the peer: left alone
    assert sep.spread(far, subject, 10.0).tolist() == far.tolist()
    assert sep.spread(v, subject, 30.0).tolist() == v.tolist()  # stale news: none


def test_two_on_one_bearing_part_by_name_in_opposite_directions():
    subject = np.zeros(3)
    here = np.array([10.0, 0.0, -12.0])
    a = Separation(SeparationConfig(), "alpha")
    b = Separation(SeparationConfig(), "bravo")
    a.on_peer(peer("bravo", here))
    b.on_peer(peer("alpha", here))
    ya, yb = a.spread(here, subject, 10.0)[1], b.spread(here, subject, 10.0)[1]
    assert ya > 0 > yb


def test_stale_news_does_not_count_and_a_moving_peer_is_predicted() -> None:
    sep = Separation(SeparationConfig(min_separation_m=5.0, stale_s=2.0))
    sep.on_peer(peer("b", [0.0, 0.0, -12.0], stamp_s=0.0, vel=(3.0, 0.0, 0.0)))
    t = np.array([3.0, 0.0, -12.0])
    moved, _ = sep.apply(t, None, None, 1.0)  # the peer is predicted at (3, 0) now
    assert np.hypot(*(moved[:2] - [3.0, 0.0])) >= 5.0
    same, _ = sep.apply(t, None, None, 5.0)  # 5 s old news: ignored
    assert same.tolist() == t.tolist()


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-40, 40),
    st.floats(-40, 40),
    st.floats(-40, 40),
    st.floats(-40, 40),
    st.floats(0.0, 3.0),
    st.floats(1.0, 20.0),
)
def test_no_target_ever_lies_inside_a_fresh_peers_keep_out(tn, te, pn, pe, sigma, min_sep):
    sep = Separation(SeparationConfig(min_separation_m=min_sep))
    sep.on_peer(peer("b", [pn, pe, -12.0], sigma=sigma))
    out, _ = sep.apply(np.array([tn, te, -12.0]), None, None, 10.0)
    r = sep.radius_m(sep.peers["b"], 0.0, 10.0)
    assert np.hypot(out[0] - pn, out[1] - pe) >= r - 1e-6


def pose_at(pos, look_at) -> CameraPose:
    """A camera at ``pos`` looking straight at ``look_at`` (σ 0.1° pointing, 0.1 m)."""
    d = np.asarray(look_at, float) - np.asarray(pos, float)
    yaw = float(np.arctan2(d[1], d[0]))
    pitch = -float(np.arctan2(d[2], np.hypot(d[0], d[1])))  # down is negative
    s = np.radians(0.1)
    return CameraPose(1.0, np.asarray(pos, float), 0.01 * np.eye(3), yaw, pitch, 0.0, s, s, s)


def detection_of(point, pose: CameraPose) -> Detection:
    """The detection a camera at ``pose`` makes of ``point`` (exact pixel, 2 px σ)."""
    R = R_NC_from_gimbal(pose.yaw_rad, pose.pitch_rad, pose.roll_rad)
    uv, ok = CAM.project((R.T @ (np.asarray(point, float) - pose.pos_ned_m))[None])
    assert ok[0]
    u, v = uv[0]
    return Detection(1.0, 1, uv[0], 4.0 * np.eye(2), np.array([u - 5, v - 10, 10, 20]), 0.9, "t")


def test_two_bearings_triangulate_the_subject_without_its_height() -> None:
    subject = np.array([20.0, 5.0, -1.15])
    me, them = pose_at([0.0, 0.0, -12.0], subject), pose_at([20.0, 25.0, -12.0], subject)
    mine = detection_of(subject, me)
    peer_sight = sighting(them, detection_of(subject, them), CAM)
    wrong_height = Observation(1.0, subject + [3.0, 1.0, 0.5], np.eye(3), "ground", mine)
    hit = with_peer([wrong_height], me, CAM, peer_sight, np.zeros(3), np.zeros((3, 3)))
    assert hit is not None
    i, tri = hit
    assert i == 0 and tri.source == "triangulation"
    assert np.linalg.norm(tri.pos_ned_m - subject) < 0.1
    assert np.all(np.linalg.eigvalsh(tri.cov_ned_m2) > 0)  # full rank: no height assumed


def test_a_peer_bearing_to_someone_else_is_not_used() -> None:
    subject, other = np.array([20.0, 5.0, -1.15]), np.array([23.0, 0.0, -1.15])
    me, them = pose_at([0.0, 0.0, -12.0], subject), pose_at([20.0, 25.0, -12.0], other)
    peer_sight = sighting(them, detection_of(other, them), CAM)
    obs = Observation(1.0, subject, np.eye(3), "ground", detection_of(subject, me))
    assert with_peer([obs], me, CAM, peer_sight, np.zeros(3), np.zeros((3, 3))) is None
    # the same peer bearing, late by 0.2 s while the subject walks at 1.5 m/s: carried along
    late = sighting(them, detection_of(subject - [0.3, 0.0, 0.0], them), CAM)
    late = dataclasses.replace(late, stamp_s=0.8)
    v = np.array([1.5, 0.0, 0.0])
    hit = with_peer([obs], me, CAM, late, v, 0.01 * np.eye(3))
    assert hit is not None and np.linalg.norm(hit[1].pos_ned_m - subject) < 0.1
