"""Aiming at an image point, and the thirds' lead room."""

import math

import numpy as np
import pytest

from chasecam.control.pointing import ImagePoint, aim, lateral_speed_m_s
from chasecam.geometry import PinholeCamera
from chasecam.geometry.rotations import R_NC_from_gimbal
from chasecam.planning import framing


def _project(cam, camera_ned, yaw, pitch, p):
    R_NC = R_NC_from_gimbal(yaw, pitch, 0.0)
    pc = (np.asarray(p, float) - camera_ned) @ R_NC
    px, front = cam.project(pc[None])
    assert front[0]
    return px[0]


@pytest.mark.parametrize("u_frac", [1 / 3, 2 / 3, 0.5, 0.1])
@pytest.mark.parametrize("v_frac", [0.5, 1 / 3])
@pytest.mark.parametrize("subject", [(20.0, 5.0, -1.0), (-8.0, -3.0, 0.0), (2.0, 30.0, -1.0)])
def test_aim_puts_the_subject_on_the_image_point(u_frac, v_frac, subject):
    cam = PinholeCamera.from_hfov(640, 480, 70.0)
    c = np.array([0.0, 0.0, -12.0])
    W, H = cam.width_px, cam.height_px
    r = cam.pixel_to_ray(np.array([[u_frac * W, v_frac * H]]))[0]
    yaw, pitch = aim(c, np.array(subject), (r[0] / r[2], r[1] / r[2]))
    px = _project(cam, c, yaw, pitch, subject)
    np.testing.assert_allclose(px, [u_frac * W, v_frac * H], atol=1e-6)


def test_aim_at_the_centre_is_framing():
    c, s = np.array([1.0, 2.0, -12.0]), np.array([20.0, -4.0, -1.0])
    np.testing.assert_allclose(aim(c, s, (0.0, 0.0)), framing(c, s), atol=1e-9)


def test_thirds_give_lead_room_and_keep_their_side_when_the_subject_walks_straight():
    ip = ImagePoint("thirds", switch_m_s=0.4, move_s=2.0)
    assert ip.step(0.0, 0.0) == 0.5  # not yet moved across: the centre
    u = [ip.step(1.0, 0.1 * k) for k in range(1, 40)]  # moving right across the image
    assert u[-1] == pytest.approx(1 / 3)  # on the left third: room on the right
    assert max(abs(b - a) for a, b in zip(u, u[1:], strict=False)) <= (1 / 3) / 2.0 * 0.1 + 1e-12
    for k in range(40, 80):
        ip.step(0.2 * (-1) ** k, 0.1 * k)  # walking away, swaying: keeps its side
    assert ip.u_frac == pytest.approx(1 / 3)
    t = 8.0
    for k in range(1, 60):
        ip.step(-1.0, t + 0.1 * k)  # now moving left
    assert ip.u_frac == pytest.approx(2 / 3)
    assert ImagePoint("centre", 0.4, 2.0).step(5.0, 1.0) == 0.5


def test_lateral_speed_is_across_the_line_of_sight_to_the_right():
    c, s = np.zeros(3), np.array([10.0, 0.0, 0.0])  # looking north: right is east
    assert lateral_speed_m_s(c, s, np.array([0.0, 2.0])) == pytest.approx(2.0)
    assert lateral_speed_m_s(c, s, np.array([3.0, 0.0])) == pytest.approx(0.0)
    assert lateral_speed_m_s(c, s, np.array([0.0, -1.0])) == pytest.approx(-1.0)
    assert math.isfinite(lateral_speed_m_s(c, c, np.array([1.0, 1.0])))


def test_the_pitch_slew_limits_each_step_to_the_rate_and_then_arrives():
    from chasecam.control.pointing import PitchSlew

    s = PitchSlew(45.0)
    assert s.step(math.radians(-10.0), 0.0) == pytest.approx(math.radians(-10.0))  # first: as is
    out = [s.step(math.radians(-70.0), 0.1 * k) for k in range(1, 20)]
    steps = np.abs(np.diff([math.radians(-10.0), *out]))
    assert np.all(steps <= math.radians(4.5) + 1e-12)  # 45°/s × 0.1 s
    assert out[0] == pytest.approx(math.radians(-14.5))
    assert out[-1] == pytest.approx(math.radians(-70.0))  # 60° in 1.4 s, then held


def test_the_supervisor_slews_the_gimbal_when_the_subject_appears_below():
    """From the search pitch to a subject almost beneath the vehicle: the commanded pitch
    moves at the configured rate, never in one jump (frames taken during a jump localise
    with a stale angle: the module's docstring)."""
    from builders import vehicle

    from chasecam.control import ConsentConfig, Supervisor
    from chasecam.msgs import GimbalCommand, Track, TrackSet
    from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig

    rate = 30.0
    sup = Supervisor(
        ChaseConfig(altitude_m=12.0, gimbal_rate_max_deg_s=rate),
        Envelope(EnvelopeConfig()),
        consent=ConsentConfig(takeoff=True),
    )
    t, pitches = 0.0, []
    x, cov = np.array([3.0, 0, -1.15, 0, 0, 0]), np.eye(6) * 0.1
    for k in range(60):
        sup.on_vehicle(vehicle(t, mode=4, alt=12.0, armed=True, landed=False), t)
        if k >= 10:  # the subject appears 3 m ahead of a vehicle 12 m up
            sup.on_tracks(TrackSet(t, (Track(t, 1, x, cov, "confirmed", True),)), t)
        out = sup.tick(t)
        pitches += [(t, m.pitch_rad) for m in out if isinstance(m, GimbalCommand)]
        t += 0.1
    ts, ps = np.array(pitches).T
    rates = np.abs(np.diff(ps)) / np.maximum(np.diff(ts), 1e-9)
    assert np.degrees(rates.max()) <= rate + 1e-6
    assert np.degrees(ps.max() - ps.min()) > 20.0  # it did move a long way (to look down)
