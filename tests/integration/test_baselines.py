"""The GPS follow-me baselines closed-loop on walk, with a phone sending GLOBAL_POSITION_INT.

fc-follow: chasecam writes FOLL_*, the simulated flight controller flies its own FOLLOW
with the mount on the lead (FOLL_OPTIONS bit 0) and chasecam sends nothing more. beacon:
the companion flies AP_Follow's law as GUIDED velocity targets. Scored from truth.
"""

import dataclasses

import pytest

from chasecam.app.cli import _with_phone
from chasecam.app.run_sim import run
from chasecam.app.scenario import ScoringConfig, load_scenario
from chasecam.schema import ConfigError

DURATION_S = 35.0


def _walk(mode, phone=True):
    sc = load_scenario("walk")
    sc = dataclasses.replace(
        sc,
        companion=dataclasses.replace(sc.companion, mode=mode),
        scoring=ScoringConfig(warmup_s=15.0),
    )
    return _with_phone(sc, 3.0) if phone else sc


@pytest.fixture(scope="module")
def fc_run():
    sent = []

    def on_start(bus, companion):
        from chasecam.msgs import topics as T

        bus.subscribe(T.SETPOINT, lambda sp: sent.append(sp.stamp_s))

    m, comp, sim = run(_walk("fc-follow"), 1, DURATION_S, on_start=on_start)
    return m, comp, sim, sent


def test_fc_follow_hands_the_flight_to_the_flight_controllers_follow(fc_run):
    m, comp, sim, sent = fc_run
    v = sim.vehicle
    assert v.mode == 23 and v.params["FOLL_ENABLE"] == 1 and v.params["FOLL_OPTIONS"] == 1
    assert comp.supervisor.state == "FOLLOW" and "watching" in comp.supervisor.reason
    assert comp.supervisor.follow_mode.written[-1] == "FOLL_OPTIONS"
    # chasecam stops sending setpoints once FOLLOW flies
    assert sent and max(sent) < 15.0
    # the mount follows the lead: the subject stays in the frame, near the centre
    assert v.follow.mount_target_ned_m is not None
    assert m.in_frame_pct >= 95.0 and m.framing_error_median < 0.2
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0


def test_beacon_follows_the_phone_with_velocity_targets():
    m, comp, sim = run(_walk("beacon"), 1, DURATION_S)
    assert comp.supervisor.state == "FOLLOW"
    assert comp.supervisor.follow_mode.fixes >= 25
    assert sim.vehicle.mode == 4
    assert m.in_frame_pct >= 95.0 and m.standoff_error_rms_m < 8.0
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0


def test_a_baseline_without_a_phone_says_so():
    with pytest.raises(ConfigError, match="world.beacon.enabled: false"):
        run(_walk("beacon", phone=False), 1, 1.0)
