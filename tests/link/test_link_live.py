"""The companion's link as ``chasecam fly`` runs it: finding the autopilot, consent on the
wire, TIMESYNC, signing, and telemetry that cannot be true."""

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.link import MavLinkCore
from chasecam.msgs import CommandRequest, Setpoint
from chasecam.msgs import topics as T
from chasecam.sim.vehicle import Home, SimVehicle

HOME = Home(-31.98, 115.82, 20.0)


class Sink:
    def __init__(self):
        self.data = []

    def write(self, b):
        self.data.append(bytes(b))


def _sender(sysid, compid=1):
    sink = Sink()
    return mavlink.MAVLink(sink, srcSystem=sysid, srcComponent=compid), sink


def _parse(data):
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    return [m for m in (rx.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]


class Pipe:
    """A vehicle and a link joined in memory, the vehicle's clock ``offset_s`` behind."""

    def __init__(self, allowed=None, timesync=False, sysid=1, params=None, key=None):
        self.bus, self.clock = Bus(), SimClock(100.0)
        self.vehicle = SimVehicle(
            HOME, np.random.default_rng(0), {"SYSID_THISMAV": sysid, **(params or {})}
        )
        self.link = MavLinkCore(
            self.bus, self.clock, 0, timesync=timesync, allowed=allowed, signing_key=key
        )
        self.to_vehicle = []
        self.results, self.states = [], []
        self.bus.subscribe(T.COMMAND_RESULT, self.results.append)
        self.bus.subscribe(T.VEHICLE_STATE, self.states.append)

    def run(self, seconds, dt=0.01):
        for _ in range(int(round(seconds / dt))):
            self.vehicle.step(dt)
            self.clock.advance(dt)
            self.link.receive(self.vehicle.drain())
            self.link.tick(self.clock.now_s())
            out = self.link.drain()
            self.to_vehicle.append(out)
            self.vehicle.receive(out)


def test_the_link_takes_the_first_autopilots_system_id_not_a_ground_stations():
    bus = Bus()
    link = MavLinkCore(bus, SimClock(), target_sysid=0)
    gcs, gs = _sender(255, 190)
    gcs.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    other, os_ = _sender(9, 191)
    other.heartbeat_send(
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
    )
    link.receive(b"".join(gs.data + os_.data))
    link.tick(0.0)
    assert link.sysid == 0 and link.drain() == b""  # says nothing before it knows whom to
    ap, aps = _sender(7, 1)
    ap.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 81, 0, 3)
    link.receive(b"".join(aps.data))
    link.tick(0.1)
    sent = _parse(link.drain())
    assert link.sysid == 7
    assert sent and all(m.get_srcSystem() == 7 and m.get_srcComponent() == 191 for m in sent)


def test_without_consent_no_arm_take_off_or_mode_command_reaches_the_wire():
    p = Pipe(allowed=frozenset())
    p.run(2.0)
    for kind, value in (("arm", 1.0), ("takeoff", 10.0), ("set_mode", 4.0), ("rtl", 0.0)):
        p.bus.publish(T.COMMAND_REQUEST, CommandRequest(p.clock.now_s(), kind, value))
        assert not p.results[-1].accepted and "not allowed" in p.results[-1].text
    p.run(1.0)
    wire = _parse(b"".join(p.to_vehicle))
    forbidden = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_DO_SET_MODE,
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    }
    assert not [
        m
        for m in wire
        if m.get_type() in ("COMMAND_LONG", "COMMAND_INT") and m.command in forbidden
    ]
    assert not [m for m in wire if m.get_type() == "SET_MODE"]
    assert not p.vehicle.armed


def test_with_consent_the_same_commands_go_out_and_are_acknowledged():
    p = Pipe(allowed=frozenset({"set_mode", "arm", "takeoff"}))
    p.run(45.0)  # the simulated EKF needs its start-up before GUIDED is allowed
    p.bus.publish(T.COMMAND_REQUEST, CommandRequest(p.clock.now_s(), "set_mode", 4.0))
    p.run(0.5)
    assert p.results[-1].kind == "set_mode" and p.results[-1].accepted


def test_timesync_maps_the_vehicles_boot_time_to_pipeline_time():
    p = Pipe(timesync=True)
    p.run(5.0)
    # The vehicle booted when the pipeline clock read 100 s; a message is seen one step late.
    assert p.link.sync.ts_offset_s is not None
    assert abs(p.link.sync.offset() - 100.0) < 0.011
    assert p.link.link_rtt_s is not None and p.link.link_rtt_s <= 0.021
    s = p.states[-1]
    assert abs(s.pos_stamp_s - p.clock.now_s()) < 0.2


def test_the_setpoint_carries_its_frames_capture_time_on_the_vehicles_clock():
    p = Pipe(timesync=True)
    p.run(3.0)
    sent_before = len(p.to_vehicle)
    capture = p.clock.now_s() - 0.05
    p.link.send_setpoint(Setpoint(p.clock.now_s(), np.array([1.0, 2.0, -10.0]), 0.0, None, capture))
    wire = _parse(p.link.drain())
    del sent_before
    sp = [m for m in wire if m.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"][0]
    assert abs(sp.time_boot_ms * 1e-3 - (capture - 100.0)) < 0.012


def test_signed_links_work_and_unsigned_packets_are_dropped():
    key = bytes(range(32))
    p = Pipe(key=key)
    # The vehicle learns the key as a ground station would set it up (SETUP_SIGNING).
    gcs, gs = _sender(255, 190)
    gcs.setup_signing_send(1, 1, key, 1)
    p.vehicle.receive(b"".join(gs.data))
    p.run(3.0)
    assert p.states, "signed telemetry is decoded"
    n = len(p.states)
    bad = p.link.rx_bad
    intruder, isink = _sender(1, 1)  # unsigned, claiming to be the vehicle
    intruder.global_position_int_send(1000, 0, 0, 0, 0, 0, 0, 0, 0)
    p.link.receive(b"".join(isink.data))
    assert len(p.states) == n
    assert p.link.rx_bad >= bad


def _flying_link():
    bus, clock = Bus(), SimClock(50.0)
    link = MavLinkCore(bus, clock, 1)
    states = []
    bus.subscribe(T.VEHICLE_STATE, states.append)
    ap, sink = _sender(1, 1)
    ap.heartbeat_send(2, 3, 217, 4, 4)
    ap.home_position_send(-319800000, 1158200000, 20000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)
    for k in range(10):
        ap.attitude_send(100_000 + 100 * k, 0.01, 0.02, 0.3, 0, 0, 0)
        ap.global_position_int_send(
            100_000 + 100 * k, -319800000, 1158200000, 30000, 10000, 0, 0, 0, 0
        )
    clock.advance(1.0)
    link.receive(b"".join(sink.data))
    sink.data.clear()
    return link, clock, states, ap, sink


def test_absurd_telemetry_is_dropped_and_never_becomes_a_vehicle_state():
    link, clock, states, ap, sink = _flying_link()
    n, bad = len(states), link.rx_bad
    ap.attitude_send(101_100, math.nan, 0.0, 0.0, 0, 0, 0)
    ap.attitude_send(101_100, 0.0, 1e9, 0.0, 0, 0, 0)
    ap.global_position_int_send(101_100, 2_100_000_000, 1158200000, 30000, 10000, 0, 0, 0, 0)
    ap.global_position_int_send(101_100, 0, 0, 30000, 10000, 0, 0, 0, 0)
    ap.global_position_int_send(10**9, -319800000, 1158200000, 30000, 10000, 0, 0, 0, 0)
    ap.home_position_send(-2_100_000_000, 0, 0, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)
    link.receive(b"".join(sink.data))
    assert len(states) == n
    assert link.rx_bad - bad == 6
    assert np.allclose(link.home, (-31.98, 115.82, 20.0))
    good = states[-1]
    assert abs(good.lat_deg + 31.98) < 1e-9 and abs(good.roll_rad - 0.01) < 1e-6


def test_time_running_backwards_is_refused_until_it_is_a_reboot():
    link, clock, states, ap, sink = _flying_link()
    n = len(states)
    for k in range(30):  # the vehicle rebooted: its boot clock starts again near zero
        clock.advance(0.1)
        ap.attitude_send(100 * k, 0.0, 0.0, 0.1, 0, 0, 0)
        ap.global_position_int_send(100 * k, -319800000, 1158200000, 30000, 10000, 0, 0, 0, 0)
        link.receive(b"".join(sink.data))
        sink.data.clear()
        if k < 9:
            assert len(states) == n  # a few samples of it: not believed
    assert len(states) > n  # twenty consistent samples: believed, re-synchronised
    assert abs(states[-1].stamp_s - clock.now_s()) < 0.01
