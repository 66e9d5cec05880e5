"""PARAM_SET from the companion, each write checked against the vehicle's PARAM_VALUE echo."""

from link_rig import Rig

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.link import MavLinkCore
from chasecam.msgs import CommandRequest
from chasecam.msgs import topics as T


def _write(rig, name, value, seconds=0.5):
    n = len(rig.results)
    rig.bus.publish(T.COMMAND_REQUEST, CommandRequest(rig.clock.now_s(), "set_param", value, name))
    rig.run(seconds)
    return rig.results[n:]


def test_a_parameter_write_is_done_when_the_vehicle_echoes_the_value():
    rig = Rig()
    rig.run(1.0)
    (r,) = _write(rig, "FOLL_OFS_X", -15.7)
    assert r.kind == "set_param" and r.accepted and r.text == "FOLL_OFS_X"
    assert abs(rig.vehicle.params["FOLL_OFS_X"] + 15.7) < 1e-4
    (r,) = _write(rig, "FOLL_SYSID", 42)
    assert r.accepted and rig.vehicle.params["FOLL_SYSID"] == 42


def test_an_unknown_parameter_is_given_up_after_the_retries():
    rig = Rig()
    rig.run(1.0)
    out = _write(rig, "FOLL_NOPE", 1.0, seconds=6.0)
    assert len(out) == 1 and not out[0].accepted and "no PARAM_VALUE" in out[0].text


def test_an_echo_with_another_value_is_a_refusal():
    rig = Rig()
    rig.run(1.0)
    real = rig.vehicle.set_param

    def clamp(name, value):
        real(name, min(value, 10.0))  # as a flight controller that clamps to its range

    rig.vehicle.set_param = clamp
    (r,) = _write(rig, "FOLL_OFS_X", 50.0)
    assert not r.accepted and "echoed 10" in r.text


def test_without_consent_nothing_is_written():
    bus, clock = Bus(), SimClock()
    link = MavLinkCore(bus, clock, allowed=frozenset({"set_mode", "arm", "takeoff"}))
    out = []
    bus.subscribe(T.COMMAND_RESULT, out.append)
    bus.publish(T.COMMAND_REQUEST, CommandRequest(0.0, "set_param", 1.0, "FOLL_ENABLE"))
    assert not out[0].accepted and "consent.mode_changes" in out[0].text
    assert link.drain() == b""
