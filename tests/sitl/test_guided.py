"""ARDUPILOT.md "GUIDED mode": targets, type_mask, frames, GUID_TIMEOUT, fence rejection."""

from __future__ import annotations

import math

from sitl_harness import start_sitl

POS_YAW = 2552  # position + yaw (the companion's mask)
POS = 3576
VEL = 3527
FORCE_POS_VEL_ACC = 512 | 1024 | 2048  # position, velocity and acceleration used, FORCE set


def _speed(m) -> float:
    return math.hypot(m.vx, m.vy) / 100.0


def _global(g, lat, lon, alt, mask=POS_YAW, yaw=0.0, vx=0.0, vy=0.0, vz=0.0, frame=6):
    g.conn.mav.set_position_target_global_int_send(
        0, 1, 1, frame, mask, lat, lon, alt, vx, vy, vz, 0, 0, 0, yaw, 0
    )


def _local(g, x, y, z, mask=POS, frame=1, vx=0.0, vy=0.0, vz=0.0, yaw=0.0):
    g.conn.mav.set_position_target_local_ned_send(
        0, 1, 1, frame, mask, x, y, z, vx, vy, vz, 0, 0, 0, yaw, 0
    )


def test_global_relative_alt_position_target_is_flown_and_never_acked(sitl):
    c = sitl.comp  # the companion flies the vehicle, as chasecam's link does
    c.takeoff(10)
    h = c.wait("GLOBAL_POSITION_INT")
    lat = h.lat + 2700  # ~30 m north (1 degE7 ≈ 1.1 cm)
    _global(c, lat, h.lon, 15.0, yaw=math.pi / 2)
    c.none_within("COMMAND_ACK", timeout=0.5)
    c.wait(
        "GLOBAL_POSITION_INT",
        lambda m: (
            abs(m.lat - lat) < 90 and abs(m.relative_alt - 15000) < 500 and abs(m.hdg - 9000) < 300
        ),
        timeout=40,
    )


def test_velocity_target_expires_after_guid_timeout_and_the_vehicle_stops(sitl):
    g = sitl.gcs
    g.takeoff(8)
    _local(g, 0, 0, 0, mask=VEL, vx=3.0)
    g.wait("GLOBAL_POSITION_INT", lambda m: m.vx > 250, timeout=10)
    t_last = g.last["GLOBAL_POSITION_INT"].time_boot_ms
    # no more targets: after GUID_TIMEOUT (3 s) it decelerates to a hover, still in GUIDED
    m = g.wait("GLOBAL_POSITION_INT", lambda m: _speed(m) < 0.2, timeout=20)
    assert 3000 <= m.time_boot_ms - t_last <= 9000
    assert g.mode() == 4


def test_position_targets_never_expire(sitl):
    g = sitl.gcs
    g.takeoff(8)
    _local(g, 40, 0, -8)
    m = g.wait("GLOBAL_POSITION_INT", lambda m: m.vx > 300, timeout=20)
    t0 = m.time_boot_ms
    m = g.wait("GLOBAL_POSITION_INT", lambda m: m.time_boot_ms - t0 > 4000, timeout=20)
    assert m.vx > 100  # still flying toward the target well past GUID_TIMEOUT


def test_targets_outside_guided_are_silently_ignored(sitl):
    g = sitl.gcs
    g.takeoff(8)
    assert g.set_mode(5) == 0  # LOITER
    _local(g, 0, 0, 0, mask=VEL, vx=5.0)
    g.none_within("GLOBAL_POSITION_INT", lambda m: m.vx > 100, timeout=2.0)


def _brakes_at_once(g, send_bad) -> None:
    """Fly 4 m/s east on a fresh velocity target, then ``send_bad()``: the vehicle must
    hold at once. Judged on the vehicle's own clock (``time_boot_ms``): 2 s after the bad
    target it is below 2 m/s. A vehicle that ignored it instead would still fly the good
    target at 4 m/s then (its GUID_TIMEOUT runs 3 s from that target)."""
    _local(g, 0, 0, 0, mask=VEL, vy=4.0)
    g.wait("GLOBAL_POSITION_INT", lambda m: m.vy > 350, timeout=10)
    _local(g, 0, 0, 0, mask=VEL, vy=4.0)  # fresh: its timeout would end 3 s from now
    t0 = g.wait("GLOBAL_POSITION_INT").time_boot_ms
    send_bad()
    m = g.wait("GLOBAL_POSITION_INT", lambda m: m.time_boot_ms >= t0 + 2000, timeout=15)
    assert _speed(m) < 2.0, f"{_speed(m):.2f} m/s 2 s after the bad target"


def test_nan_velocity_holds_and_keeps_flying_safely(sitl):
    g = sitl.gcs
    g.takeoff(8)
    _brakes_at_once(g, lambda: _local(g, 0, 0, 0, mask=VEL, vy=float("nan")))
    g.wait("GLOBAL_POSITION_INT", lambda m: _speed(m) < 0.3, timeout=15)
    _local(g, 0, 0, 0, mask=VEL, vx=5000.0)  # |v| > 1000 m/s: hold as well
    # braking overshoot settles (< 1.5 m/s back), nothing like the 5000 m/s asked for
    g.none_within("GLOBAL_POSITION_INT", lambda m: _speed(m) > 1.5, timeout=1.5)


def test_body_offset_frame_rotates_by_yaw(sitl):
    g = sitl.gcs
    g.takeoff(8)
    assert g.command(115, 90, 0, 1, 0) == 0  # face east
    assert g.interval(30, 10) == 0
    g.wait("ATTITUDE", lambda m: abs(math.degrees(m.yaw) - 90) < 2, timeout=15)
    start = g.wait("GLOBAL_POSITION_INT")
    _local(g, 20, 0, 0, mask=POS_YAW, frame=9, yaw=math.pi / 2)  # 20 m forward = east
    m = g.wait("GLOBAL_POSITION_INT", lambda m: m.lon - start.lon > 1800, timeout=30)
    assert abs(m.lat - start.lat) < 200  # ~2 m


def test_unknown_frame_and_force_bit_hold_position(sitl):
    g = sitl.gcs
    g.takeoff(8)
    # MISSION frame: not allowed → hold
    _brakes_at_once(g, lambda: _local(g, 0, 0, 0, mask=VEL, vy=4.0, frame=2))
    # the FORCE bit (512) with the acceleration used: "force inputs are not supported",
    # ArduPilot stops (GCS_MAVLink_Copter.cpp); here a pos+vel+acc target 40 m on, east
    _brakes_at_once(g, lambda: _local(g, 0, 40, 0, mask=FORCE_POS_VEL_ACC, frame=7, vy=4.0))
    g.wait("GLOBAL_POSITION_INT", lambda m: _speed(m) < 0.3, timeout=15)


def test_the_force_bit_with_the_acceleration_ignored_changes_nothing(sitl):
    g = sitl.gcs
    g.takeoff(8)
    _local(g, 0, 0, 0, mask=VEL | 512, vy=4.0)  # ArduPilot flies it as a velocity target
    m = g.wait("GLOBAL_POSITION_INT", lambda m: m.vy > 350, timeout=10)
    m = g.wait("GLOBAL_POSITION_INT", lambda m, t=m.time_boot_ms: m.time_boot_ms > t + 1000)
    assert _speed(m) > 3.5


def test_position_target_outside_the_fence_is_rejected(tmp_path):
    params = {"FENCE_ENABLE": 1, "FENCE_RADIUS": 50, "FENCE_TYPE": 3}
    for s in start_sitl(tmp_path, params=params):
        g = s.gcs
        g.takeoff(8)
        lat0 = g.wait("GLOBAL_POSITION_INT").lat
        _global(g, lat0 + 9000, g.last["GLOBAL_POSITION_INT"].lon, 8.0)  # 100 m north
        g.none_within("GLOBAL_POSITION_INT", lambda m, a=lat0: m.lat - a > 300, timeout=2.0)


def test_velocity_without_yaw_turns_to_face_the_direction_of_travel(sitl):
    g = sitl.gcs
    g.takeoff(8)
    assert g.interval(30, 10) == 0
    _local(g, 0, 0, 0, mask=VEL | 1024, vy=3.0)  # east, no yaw
    g.wait("ATTITUDE", lambda m: abs(math.degrees(m.yaw) - 90) < 10, timeout=15)
