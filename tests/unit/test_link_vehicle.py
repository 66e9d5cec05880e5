"""The companion's link against the simulated vehicle, over MAVLink bytes in memory."""

import math

import numpy as np
from link_rig import Rig
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs import Event, GimbalCommand, Setpoint
from chasecam.msgs import topics as T


def test_link_sets_up_streams_and_publishes_vehicle_state_in_local_ned():
    rig = Rig()
    rig.run(2.0)
    assert rig.link.home is not None
    s = rig.states[-1]
    assert np.linalg.norm(s.pos_ned_m) < 2.0 and s.gps_fix_type == 3 and not s.armed
    assert math.isclose(math.sqrt(s.pos_cov_ned_m2[0, 0]), 0.3, rel_tol=0.01)


def test_guided_arm_takeoff_and_a_position_setpoint_fly_the_vehicle_there():
    rig = Rig()
    rig.run(1.0)
    assert rig.command("set_mode", 4).accepted
    assert rig.command("arm").accepted
    assert rig.command("takeoff", 10.0).accepted
    rig.run(8.0)
    # ArduPilot flies its estimate to the target; the truth differs by the GPS error
    # (SIM_GPS1_NOISE 0.3 m, vertical 1.5x that)
    assert abs(-rig.vehicle.sensors.est_pos_ned_m[2] - 10.0) < 0.5
    assert abs(-rig.vehicle.body.state.pos_ned_m[2] - 10.0) < 0.5 + 3 * 0.45
    target = np.array([20.0, -10.0, -15.0])
    for _ in range(150):  # 15 s of setpoints at 10 Hz
        rig.bus.publish(T.SETPOINT, Setpoint(rig.clock.now_s(), target, math.radians(90)))
        rig.run(0.1)
    assert np.linalg.norm(rig.vehicle.body.state.pos_ned_m - target) < 1.0
    assert abs(math.remainder(rig.vehicle.body.state.yaw_rad - math.pi / 2, 2 * math.pi)) < 0.05
    assert rig.received and all(r.finite for r in rig.received)
    assert np.allclose(rig.received[-1].pos_ned_m, target, atol=0.05)


def test_takeoff_before_arming_is_refused_as_ardupilot_does():
    rig = Rig()
    rig.run(1.0)
    rig.command("set_mode", 4)
    r = rig.command("takeoff", 10.0)
    assert not r.accepted and r.result == mavlink.MAV_RESULT_FAILED


def test_gimbal_command_moves_the_gimbal_within_its_limits():
    rig = Rig()
    rig.run(1.0)
    rig.bus.publish(T.GIMBAL_COMMAND, GimbalCommand(rig.clock.now_s(), math.radians(-120)))
    rig.run(2.0)
    assert math.isclose(math.degrees(rig.vehicle.gimbal.pitch_rad), -90.0, abs_tol=0.01)


def test_link_refuses_to_send_a_setpoint_it_cannot_range_check():
    rig = Rig()
    rig.run(1.0)
    rig.bus.publish(T.SETPOINT, Setpoint(rig.clock.now_s(), np.array([0.0, 0.0, -1e7]), 0.0))
    rig.run(0.2)
    assert rig.link.refused_setpoints == 1 and rig.received == []
    assert any(isinstance(e, Event) and e.kind == "setpoint_refused" for e in rig.events)


def test_link_survives_garbage_and_counts_it():
    rig = Rig()
    rig.run(0.5)
    rng = np.random.default_rng(5)
    for _ in range(200):
        rig.link.receive(rng.integers(0, 256, 64, dtype=np.uint8).tobytes())
        rig.vehicle.receive(rng.integers(0, 256, 64, dtype=np.uint8).tobytes())
    rig.run(1.5)
    assert rig.link.home is not None and rig.states  # still talking
    assert rig.vehicle.rx_bad + rig.link.rx_bad > 0


def test_position_target_with_nan_altitude_makes_the_vehicle_hold():
    rig = Rig()
    rig.run(1.0)
    rig.command("set_mode", 4)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    msg = mavlink.MAVLink_set_position_target_global_int_message(
        0, 1, 1, 6, 2552, int(-31.98 * 1e7), int(115.82 * 1e7), math.nan, 0, 0, 0, 0, 0, 0, 0, 0
    )
    rig.vehicle.receive(msg.pack(mav))
    assert rig.received[-1].finite is False and rig.received[-1].pos_ned_m is None
    # holding: ModeGuided::init, a zero velocity target (brake, then hold that point)
    tgt = rig.vehicle.target
    assert tgt.pos_ned_m is None and tgt.vel_ned_m_s is not None
    assert not tgt.vel_ned_m_s.any()


def test_link_keeps_asking_for_a_stream_whose_request_was_lost():
    rig = Rig()
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True

    def is_gimbal_request(packet):
        msgs = parser.parse_buffer(packet) or []
        return any(m.get_type() == "COMMAND_LONG" and int(m.param1) == 285 for m in msgs)

    # For the first 2 s every request for the gimbal stream is lost on the radio.
    for _ in range(200):
        rig.vehicle.step(0.01)
        rig.clock.advance(0.01)
        rig.link.receive(rig.vehicle.drain())
        rig.link.tick(rig.clock.now_s())
        rig.vehicle.receive(
            b"".join(p for p in rig.link.drain_packets() if not is_gimbal_request(p))
        )
    assert 285 not in rig.vehicle.intervals_s
    gimbal = []
    rig.bus.subscribe(T.GIMBAL_STATE, gimbal.append)
    rig.run(2.0)
    assert 285 in rig.vehicle.intervals_s and gimbal
