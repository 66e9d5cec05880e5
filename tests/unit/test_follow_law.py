"""chasecam.follow_law: ArduPilot 4.5's AP_Follow estimate and ModeFollow command."""

import math

import numpy as np

from chasecam.follow_law import (
    OFS_NED,
    OFS_RELATIVE,
    YAW_DIR_OF_FLIGHT,
    YAW_FACE_LEAD,
    YAW_SAME_AS_LEAD,
    FollowParams,
    LeadTracker,
    capture_offset,
    follow_velocity,
    follow_yaw,
    offset_ned,
    project,
)


def test_the_lead_is_projected_by_its_velocity_until_the_report_is_3_s_old():
    p, v = np.array([10.0, 0, 0]), np.array([0, 2.0, 0])
    np.testing.assert_allclose(project(p, v, 1.5), [10, 3, 0])
    assert project(p, v, 3.01) is None


def test_offsets_captured_in_ned_or_relative_to_the_leads_heading():
    dist = np.array([15.0, 0.0, 10.0])  # lead 15 m north of us, 10 m below
    ofs, kind = capture_offset(dist, OFS_NED, math.radians(90))
    np.testing.assert_allclose(ofs, [-15, 0, -10])
    assert kind == OFS_NED
    ofs, kind = capture_offset(dist, OFS_RELATIVE, math.radians(90))  # lead heading east
    assert kind == OFS_RELATIVE
    np.testing.assert_allclose(ofs, [0, 15, -10], atol=1e-9)  # 15 m to its right
    # the lead turns north: the relative offset turns with it
    np.testing.assert_allclose(offset_ned(ofs, kind, 0.0), [0, 15, -10], atol=1e-9)
    np.testing.assert_allclose(offset_ned(ofs, kind, math.radians(90)), [-15, 0, -10], atol=1e-9)
    assert offset_ned(ofs, kind, None) is None  # relative without a heading: no estimate


def test_the_command_is_the_leads_velocity_plus_pos_p_times_the_error():
    p = FollowParams()
    vel = follow_velocity(np.array([2.0, -1.0, 0.0]), np.array([3.0, 0, 0]), p, 0.0025)
    np.testing.assert_allclose(vel, [3.2, -0.1, 0.0])  # no slow-down of the lead's velocity
    # far behind a fast lead: limited to WPNAV_SPEED
    vel = follow_velocity(np.array([80.0, 0, 0]), np.array([9.0, 0, 0]), p, 0.0025)
    assert abs(math.hypot(vel[0], vel[1]) - p.speed_xy_m_s) < 1e-9
    # vertically within the climb limit
    vel = follow_velocity(np.array([0, 0, -90.0]), np.zeros(3), p, 0.0025)
    assert vel[2] == -p.speed_up_m_s


def test_yaw_behaviours():
    d = np.array([0.0, 5.0, 0.0])
    assert abs(follow_yaw(YAW_FACE_LEAD, d, np.zeros(3), None) - math.pi / 2) < 1e-12
    assert follow_yaw(YAW_FACE_LEAD, np.array([0.5, 0, 0]), np.zeros(3), None) is None
    assert follow_yaw(YAW_SAME_AS_LEAD, d, np.zeros(3), 1.0) == 1.0
    assert follow_yaw(YAW_DIR_OF_FLIGHT, d, np.array([-2.0, 0, 0]), None) == math.pi


def test_the_tracker_captures_on_entry_and_refuses_a_lead_beyond_dist_max():
    lt = LeadTracker(FollowParams())
    assert lt.command(0.0, np.zeros(3), 0.0025) is None  # nothing heard
    lt.on_report(0.0, np.array([15.0, 0, 0]), np.zeros(3), None)
    vel, yaw, _ = lt.command(0.1, np.zeros(3), 0.0025)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)  # captured: already where it should be
    assert abs(yaw) < 1e-12  # facing the lead, north
    lt.on_report(1.0, np.array([150.0, 0, 0]), np.zeros(3), None)  # a glitch 150 m away
    assert lt.command(1.1, np.zeros(3), 0.0025) is None
