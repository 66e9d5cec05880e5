"""beacon-glitch: the subject's phone sends its GPS over the radio; a 500 m jump is refused.

One run of the scenario with its glitch moved to 20 s (short run) and the camera blinded
from 18 to 32 s, so the beacon is all the companion has while its fixes jump 500 m for
5 s: the gate must refuse the jump, and the good fixes must keep the chase on the
subject until the camera sees again. Scored from ground truth.
"""

import dataclasses

import pytest

from chasecam.app.scenario import ScoringConfig, load_scenario

GLITCH_S = (20.0, 25.0)
BLIND_S = (18.0, 32.0)


@pytest.fixture(scope="module")
def beacon_run(run_probed):
    sc = load_scenario("beacon-glitch")
    world = dataclasses.replace(
        sc.world, beacon=dataclasses.replace(sc.world.beacon, glitch_start_s=GLITCH_S[0])
    )
    sc = dataclasses.replace(sc, world=world, scoring=ScoringConfig(warmup_s=10.0))
    return run_probed(sc, seed=1, duration_s=45.0, blind=BLIND_S)


def test_the_phones_fixes_reach_the_companion_over_the_radio(beacon_run):
    _, comp, _ = beacon_run
    assert comp.link.beacon_fixes >= 40  # 1 Hz for 45 s
    assert comp.beacon_accepted >= 35


def test_every_glitched_fix_is_refused_by_the_gate(beacon_run):
    _, comp, _ = beacon_run
    refused = [
        e for e in comp.events if e.kind == "beacon_rejected" and GLITCH_S[0] <= e.stamp_s < 26.0
    ]
    assert len(refused) == 5 and all("m from the subject" in e.text for e in refused)


def test_the_drone_never_chases_the_jump(beacon_run):
    _, _, probe = beacon_run
    assert probe.max_setpoint_distance_m(GLITCH_S[0], GLITCH_S[1] + 2.0) < 30.0
    assert probe.max_vehicle_distance_m(GLITCH_S[0], GLITCH_S[1] + 2.0) < 30.0


def test_the_beacon_keeps_the_chase_while_the_camera_is_blind(beacon_run):
    m, comp, probe = beacon_run
    assert comp.beacon_fused >= 8  # fused into the subject's track while blind
    # without the beacon the drone falls ~36 m behind over this blindness (benchmark)
    assert probe.max_vehicle_distance_m(*BLIND_S) < 28.0
    assert probe.in_frame_pct(BLIND_S[1], BLIND_S[1] + 10.0) >= 90.0
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0
