"""ARDUPILOT.md "Seen on ArduPilot Copter 4.5.7's own SITL": GUIDED step responses.

Each test flies the figure through the MAVLink interface as the ground-station script
that measured ArduPilot did (NAV_TAKEOFF, SET_POSITION_TARGET_LOCAL_NED, timings read from
GLOBAL_POSITION_INT), in process on the simulated clock, and asserts our vehicle is
within 10 % of ArduPilot's number. ArduPilot's SITL GPS is noise-free by default
(SIM_GPS1_NOISE 0), so these runs use the same.
"""

from __future__ import annotations

import pytest
from step_rig import StepRig

AP_SITL = {"SIM_GPS1_NOISE": 0.0}


def within_10_pct(ours: float, ardupilot: float) -> bool:
    return abs(ours - ardupilot) <= 0.10 * ardupilot


@pytest.fixture
def hovering() -> StepRig:
    rig = StepRig(AP_SITL)
    rig.airborne(10.0)
    return rig


@pytest.mark.xfail(
    strict=True,
    reason="ours 7.5 s: spool 0.5 s + throttle ramp 0.74 s + the shaped climb (PSC_JERK_Z, "
    "WPNAV_ACCEL_Z, braking at half of it) 5.8 s + lag; ArduPilot's sources give no further "
    "2 s, so the remaining gap is unexplained (docs/sitl.md)",
)
def test_nav_takeoff_to_10_m_reaches_9_5_m_in_ardupilots_9_3_s():
    t = StepRig(AP_SITL).takeoff_time(10.0)
    assert within_10_pct(t, 9.3), t


def test_a_5_m_s_velocity_step_reaches_4_5_m_s_in_2_36_s_and_peaks_at_5_08():
    rig = StepRig(AP_SITL)
    rig.airborne(10.0)
    t, peak = rig.velocity_step(5.0)
    assert within_10_pct(t, 2.36), t
    assert within_10_pct(peak, 5.08), peak


def test_a_position_target_at_the_current_point_stops_5_m_s_in_2_25_s(hovering):
    hovering.velocity_step(5.0)
    t = hovering.brake_time()
    assert within_10_pct(t, 2.25), t


def test_a_30_m_position_step_is_at_27_m_in_6_25_s_and_within_1_m_for_good_in_6_9(hovering):
    t90, settled, overshoot = hovering.position_step(30.0)
    assert within_10_pct(t90, 6.25), t90
    assert within_10_pct(settled, 6.90), settled
    assert overshoot < 1.0, overshoot  # ArduPilot: 0.69 m


def test_nav_takeoff_spools_up_and_ramps_the_throttle_before_lifting_off():
    rig = StepRig(AP_SITL)
    rig.ready()
    assert rig.command(22, 0, 0, 0, 0, 0, 0, 10.0) == 0
    # MOT_SPOOL_TIME 0.5 s, then TKOFF_SLEW_TIME's ramp to just above MOT_THST_HOVER
    rig.run(1.0)
    assert rig.vehicle.body.on_ground and rig.vehicle.body.taking_off
    rig.run(0.5)
    assert not rig.vehicle.body.on_ground and rig.gpi.vz < 0  # climbing


def test_a_takeoff_disarmed_before_lift_off_is_forgotten():
    rig = StepRig(AP_SITL)
    rig.ready()
    assert rig.command(22, 0, 0, 0, 0, 0, 0, 10.0) == 0
    rig.run(0.3)
    assert rig.command(400, 0) == 0
    assert rig.command(400, 1) == 0
    rig.run(3.0)
    assert rig.vehicle.body.on_ground and not rig.vehicle.body.taking_off


def test_a_landed_vehicle_is_not_lifted_by_its_estimates_noise():
    rig = StepRig(seed=3)  # our default GPS noise: the estimate's velocity is never zero
    rig.run(30.0)
    assert rig.vehicle.body.on_ground
    rig.ready()  # armed in GUIDED, no take-off
    rig.run(5.0)
    assert rig.vehicle.body.on_ground and rig.gpi.relative_alt < 2000


def test_a_guided_take_off_reports_landed_state_takeoff_until_it_nears_its_altitude():
    """GCS_MAVLINK_Copter::landed_state(): TAKEOFF while the flight mode is taking off, so a
    companion waiting for the pilot's take-off to finish can tell (ArduPilot 4.5)."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from chasecam.sim.vehicle.telemetry import extended_sys_state

    rig = StepRig()
    rig.ready()
    rig.gcs.command_long_send(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 10.0)
    seen = []
    rig.run(
        20.0,
        lambda: seen.append(
            (-float(rig.vehicle.estimate()[0][2]), extended_sys_state(rig.vehicle).landed_state)
        ),
    )
    climbing = {s for alt, s in seen if 1.0 < alt < 9.0}
    assert climbing == {mavlink.MAV_LANDED_STATE_TAKEOFF}
    assert seen[-1][1] == mavlink.MAV_LANDED_STATE_IN_AIR
