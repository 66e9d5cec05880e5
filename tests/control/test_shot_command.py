"""The operator's ``shot`` command: validated, no consent needed, applied in flight."""

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.companion import Companion
from chasecam.companion.config import DeploymentConfig
from chasecam.companion.operator import Operator
from chasecam.geometry import PinholeCamera
from chasecam.msgs import topics as T


def _operator():
    bus, clock = Bus(), SimClock()
    cam = PinholeCamera.from_hfov(640, 480, 70.0)
    comp = Companion(bus, clock, cam, DeploymentConfig())  # consent: nothing allowed
    events = []
    bus.subscribe(T.EVENT, events.append)
    return Operator(comp, cam), comp, events


def test_the_shot_command_changes_the_shot_and_says_so_without_consent():
    op, comp, events = _operator()
    res = op.run("shot", {"shot": "orbit", "orbit_rate_deg_s": 12.0, "orbit_direction": "ccw"})
    assert res == {"ok": True, "text": "shot: orbit (orbit_rate_deg_s 12.0, orbit_direction ccw)"}
    c = comp.supervisor.chase
    assert (c.shot, c.orbit_rate_deg_s, c.orbit_direction) == ("orbit", 12.0, "ccw")
    assert comp.supervisor.shots.cfg is c and comp.supervisor.endings.chase is c
    assert c.altitude_m == DeploymentConfig().chase.altitude_m  # the rest is kept
    assert events[-1].text == "operator: shot: orbit (orbit_rate_deg_s 12.0, orbit_direction ccw)"
    assert op.run("shot", {"framing": "thirds"})["ok"]
    assert comp.supervisor.image_point.mode == "thirds"


def test_a_bad_shot_command_is_refused_naming_the_key_and_changes_nothing():
    op, comp, _ = _operator()
    before = comp.supervisor.chase
    for args, text in [
        ({"shot": "dolly"}, "shot.shot: 'dolly' is not one of"),
        ({"shot": "side", "shot_side": "up"}, "shot.shot_side: 'up' is not one of left, right"),
        ({"orbit_radius_m": -3.0}, "shot.orbit_radius_m: -3.0 (m) is out of range"),
        ({"lost_action": "land"}, "shot.lost_action: not a shot key"),
    ]:
        res = op.run("shot", args)
        assert not res["ok"] and text in res["text"]
    assert comp.supervisor.chase is before
