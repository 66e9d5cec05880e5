"""The supervisor's state machine, driven with exact inputs."""

import math

import numpy as np
from builders import vehicle

from chasecam.control import ConsentConfig, Supervisor
from chasecam.msgs import (
    CommandRequest,
    CommandResult,
    Setpoint,
    Track,
    TrackSet,
)
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig


def _state(t, mode=4, alt=0.0, armed=False, landed=True, status=3):
    return vehicle(t, mode=mode, alt=alt, armed=armed, landed=landed, status=status)


def _sup():
    return Supervisor(
        ChaseConfig(altitude_m=12.0),
        Envelope(EnvelopeConfig()),
        consent=ConsentConfig(takeoff=True),
    )


def _accept(sup, out, t):
    for m in out:
        if isinstance(m, CommandRequest):
            sup.on_command_result(CommandResult(t, m.kind, True, 0))


def test_preflight_asks_for_guided_then_arm_then_takeoff_in_order():
    sup, asked, t = _sup(), [], 0.0
    for _ in range(10):
        sup.on_vehicle(_state(t, mode=0 if not asked else 4), t)
        out = sup.tick(t)
        asked += [m.kind for m in out if isinstance(m, CommandRequest)]
        _accept(sup, out, t)
        t += 0.1
    assert asked[:3] == ["set_mode", "arm", "takeoff"]
    assert sup.state == "TAKEOFF"


def _flying(sup, t=0.0):
    for _ in range(10):
        sup.on_vehicle(_state(t, alt=12.0, armed=True, landed=False), t)
        _accept(sup, sup.tick(t), t)
        t += 0.1
    return t


def test_follow_sends_setpoints_inside_the_envelope_and_yields_when_the_pilot_changes_mode():
    sup = _sup()
    t = _flying(sup)
    assert sup.state == "ACQUIRE"
    track = Track(t, 1, np.array([20.0, 0, -1.15, 1.5, 0, 0]), np.eye(6) * 0.1, "confirmed", True)
    sup.on_tracks(TrackSet(t, (track,)), t)
    sup.on_vehicle(_state(t, alt=12.0, armed=True, landed=False), t)
    out = sup.tick(t)
    sps = [m for m in out if isinstance(m, Setpoint)]
    assert sup.state == "FOLLOW" and len(sps) == 1
    assert -sps[0].pos_ned_m[2] == 12.0 and sps[0].pos_ned_m[0] < 20.0
    # The pilot switches to LOITER: stop commanding, say so.
    sup.on_vehicle(_state(t + 0.1, mode=5, alt=12.0, armed=True, landed=False), t + 0.1)
    out = sup.tick(t + 0.1)
    assert sup.state == "YIELD" and not any(isinstance(m, Setpoint) for m in out)
    assert not any(isinstance(m, Setpoint) for m in sup.tick(t + 0.2))


def test_a_failsafe_on_the_flight_controller_makes_the_supervisor_yield():
    sup = _sup()
    t = _flying(sup)
    sup.on_vehicle(_state(t, alt=12.0, armed=True, landed=False, status=5), t)
    sup.tick(t)
    assert sup.state == "YIELD"


def test_losing_the_subject_holds_then_searches():
    sup = _sup()
    t = _flying(sup)
    track = Track(t, 1, np.array([20.0, 0, -1.15, 0, 0, 0]), np.eye(6) * 0.1, "confirmed", True)
    sup.on_tracks(TrackSet(t, (track,)), t)
    sup.on_vehicle(_state(t, alt=12.0, armed=True, landed=False), t)
    sup.tick(t)
    states = []
    for k in range(1, 60):
        tk = t + 0.1 * k
        sup.on_vehicle(_state(tk, alt=12.0, armed=True, landed=False), tk)
        sup.tick(tk)
        states.append(sup.state)
    assert "LOST" in states and states[-1] == "ACQUIRE"


def test_telemetry_loss_stops_setpoints():
    sup = _sup()
    t = _flying(sup)
    out = sup.tick(t + 5.0)
    assert sup.state == "WAIT_LINK" and not any(isinstance(m, Setpoint) for m in out)
    assert math.isfinite(sup.vehicle_rx_s)


def test_a_chase_begun_during_the_climb_stops_saying_climbing_once_at_altitude():
    sup, t = _sup(), 0.0
    track = Track(t, 1, np.array([20.0, 0, -1.15, 1.5, 0, 0]), np.eye(6) * 0.1, "confirmed", True)
    for alt in [0.0] * 5 + [7.0] * 5:  # preflight on the ground, then at 7 of 12 m
        sup.on_tracks(TrackSet(t, (track,)), t)
        sup.on_vehicle(_state(t, alt=alt, armed=alt > 0, landed=alt == 0), t)
        _accept(sup, sup.tick(t), t)
        t += 0.1
    assert (sup.state, sup.reason) == ("FOLLOW", "following track 1 while climbing")
    for _ in range(3):
        sup.on_tracks(TrackSet(t, (track,)), t)
        sup.on_vehicle(_state(t, alt=11.5, armed=True, landed=False), t)
        sup.tick(t)
        t += 0.1
    assert (sup.state, sup.reason) == ("FOLLOW", "following track 1")
