"""ARDUPILOT.md "Identity and heartbeat", against ``chasecam sitl`` over UDP."""

from __future__ import annotations


def test_heartbeat_says_ardupilot_quadrotor_from_sysid_1_compid_1_disarmed_stabilize(sitl):
    hb = sitl.gcs.wait("HEARTBEAT")
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == 2 and hb.autopilot == 3
    assert hb.custom_mode == 0
    assert hb.base_mode == 81
    assert hb.system_status == 3  # STANDBY on the ground


def test_heartbeat_comes_at_one_hertz_of_simulated_time(sitl):
    g = sitl.gcs
    assert g.interval(2, 50) == 0  # SYSTEM_TIME as a clock
    stamps = []
    while len(stamps) < 4:
        g.wait("HEARTBEAT")
        stamps.append(g.wait("SYSTEM_TIME").time_boot_ms)
    gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert all(900 <= gap <= 1100 for gap in gaps), gaps


def test_armed_guided_heartbeat_is_217_and_active_in_flight(sitl):
    g = sitl.gcs
    g.takeoff(5)
    hb = g.wait("HEARTBEAT")
    assert hb.custom_mode == 4 and hb.base_mode == 217
    assert hb.system_status == 4  # ACTIVE


def test_companion_and_ground_station_are_both_answered_and_acks_go_to_the_sender(sitl):
    assert sitl.comp.command(511, 30, 100000) == 0
    assert sitl.gcs.command(511, 33, 100000) == 0
    # command() waits for an ACK addressed to that very client (sysid, compid)


def test_broadcast_target_component_zero_is_accepted(sitl):
    assert sitl.gcs.command(511, 30, 100000, target_component=0) == 0


def test_command_addressed_to_another_system_is_ignored(sitl):
    g = sitl.gcs
    g.conn.mav.command_long_send(7, 1, 511, 0, 30, 100000, 0, 0, 0, 0, 0)
    g.none_within("COMMAND_ACK", timeout=1.0)
