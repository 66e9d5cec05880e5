"""What the world makes of a vehicle's telemetry (VehicleWatch, on made-up messages)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.geometry import R_NB_from_euler, quat_from_R
from chasecam.sim.vehicle_watch import HOME_WAIT_S, VehicleWatch

LAT, LON = -35.363261, 149.165230


def _mk(msg: mavlink.MAVLink_message, src: int = 1, comp: int = 1) -> mavlink.MAVLink_message:
    mav = mavlink.MAVLink(None, srcSystem=src, srcComponent=comp)
    return mavlink.MAVLink(None).parse_buffer(msg.pack(mav))[0]


def _hb() -> mavlink.MAVLink_message:
    return _mk(mavlink.MAVLink_heartbeat_message(2, 3, 81, 0, 3, 3))


def _gpi(t_ms: int, lat: float = LAT, lon: float = LON, rel_m: float = 0.0):
    return _mk(
        mavlink.MAVLink_global_position_int_message(
            t_ms,
            int(lat * 1e7),
            int(lon * 1e7),
            int((584 + rel_m) * 1e3),
            int(rel_m * 1e3),
            0,
            0,
            0,
            0,
        )
    )


def _att(t_ms: int, roll=0.0, pitch=0.0, yaw=0.0):
    return _mk(mavlink.MAVLink_attitude_message(t_ms, roll, pitch, yaw, 0, 0, 0))


def test_without_home_position_the_world_is_placed_at_the_first_position_after_a_wait():
    w = VehicleWatch()
    w.handle(_hb(), 0.0)
    w.handle(_gpi(1000, rel_m=5.0), 0.0)
    w.handle(_att(1000), 0.0)
    assert w.origin is None
    w.handle(_gpi(1000 + int(HOME_WAIT_S * 1000), rel_m=5.0), HOME_WAIT_S)
    assert w.origin_source == "first_position"
    assert w.origin == pytest.approx((LAT, LON, 584.0))  # home's altitude: alt − relative_alt
    p = w.pose(w.clock.world_s(HOME_WAIT_S), HOME_WAIT_S)
    assert p is not None and p.pos_ned_m == pytest.approx([0, 0, -5.0], abs=0.01)
    assert p.gimbal is None and not p.true_source


def test_world_time_follows_the_vehicles_clock_at_its_speedup():
    w = VehicleWatch()
    w.handle(_hb(), 0.0)
    for k in range(31):  # a vehicle at ×10: 100 ms of its time per 10 ms of ours
        w.handle(_att(5000 + 100 * k), 0.01 * k)
    assert w.clock.world_s(0.30) == pytest.approx(3.0)
    assert w.clock.rate == pytest.approx(10.0, rel=0.05)
    assert w.clock.world_s(0.35) == pytest.approx(3.5, abs=0.05)  # extrapolated at ×10
    assert w.clock.world_s(5.0) == pytest.approx(3.0 + 10.0 * 0.5, abs=0.1)  # then it stops


def test_gimbal_yaw_is_in_the_vehicle_frame_with_flag_32_and_earth_frame_with_flag_64():
    w = VehicleWatch()
    w.handle(_hb(), 0.0)
    w.handle(
        _mk(
            mavlink.MAVLink_home_position_message(
                int(LAT * 1e7), int(LON * 1e7), 584000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0
            )
        ),
        0.0,
    )
    w.handle(_gpi(1000), 0.0)
    w.handle(
        _mk(
            mavlink.MAVLink_simstate_message(
                0, 0, 1.0, 0, 0, -9.8, 0, 0, 0, int(LAT * 1e7), int(LON * 1e7)
            )
        ),
        0.0,
    )
    q = [float(x) for x in quat_from_R(R_NB_from_euler(0.0, math.radians(-40), 0.3))]
    for flags, want_yaw in [(4 | 8 | 32, 1.3), (4 | 8 | 64, 0.3)]:
        w.handle(
            _mk(
                mavlink.MAVLink_gimbal_device_attitude_status_message(
                    0, 0, 1000, flags, q, 0, 0, 0, 0, 0, 0, 0
                )
            ),
            0.0,
        )
        p = w.pose(0.0, 0.0)
        assert p is not None and p.true_source and p.yaw_rad == pytest.approx(1.0)
        assert p.gimbal.pitch_rad == pytest.approx(math.radians(-40))
        assert p.gimbal.yaw_ned_rad == pytest.approx(want_yaw)


def test_messages_from_other_systems_and_components_are_ignored():
    w = VehicleWatch()
    w.handle(_mk(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), src=255), 0.0)  # a GCS
    assert w.sysid is None
    w.handle(_hb(), 0.0)
    w.handle(_att(1000, yaw=0.5), 0.0)
    w.handle(_mk(mavlink.MAVLink_attitude_message(1010, 0, 0, 2.0, 0, 0, 0), src=1, comp=191), 0.0)
    w.handle(_mk(mavlink.MAVLink_attitude_message(1020, 0, 0, 2.5, 0, 0, 0), src=7), 0.0)
    assert np.isclose(w._att.samples[-1][1][2], 0.5)


def test_simstate_keeps_the_pose_true_when_sim_state_stops():
    w = VehicleWatch()
    w.handle(_hb(), 0.0)
    w.handle(
        _mk(
            mavlink.MAVLink_home_position_message(
                int(LAT * 1e7), int(LON * 1e7), 584000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0
            )
        ),
        0.0,
    )
    w.handle(_gpi(1000, rel_m=3.0), 0.0)
    w.handle(
        _mk(
            mavlink.MAVLink_sim_state_message(
                1,
                0,
                0,
                0,
                0,
                0,
                0.2,
                0,
                0,
                -9.8,
                0,
                0,
                0,
                LAT,
                LON,
                590.0,
                0,
                0,
                0,
                0,
                0,
                int(LAT * 1e7),
                int(LON * 1e7),
            )
        ),
        0.0,
    )
    for k in range(1, 40):  # SIM_STATE has stopped; SIMSTATE and GLOBAL_POSITION_INT go on
        wall = 0.1 * k
        w.handle(_gpi(1000 + 100 * k, lat=LAT + 1e-5, rel_m=3.0), wall)
        w.handle(
            _mk(
                mavlink.MAVLink_simstate_message(
                    0, 0, 0.7, 0, 0, -9.8, 0, 0, 0, int((LAT + 2e-5) * 1e7), int(LON * 1e7)
                )
            ),
            wall,
        )
    p = w.pose(w.clock.world_s(3.9), 3.9)
    assert p is not None and p.true_source and p.yaw_rad == pytest.approx(0.7)
    assert p.pos_ned_m[0] == pytest.approx(2e-5 * 110900, rel=0.01)  # SIMSTATE's, not GPI's
