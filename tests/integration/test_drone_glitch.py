"""drone-glitch: the vehicle's GPS glitches 20 m in flight; the companion holds and recovers.

The scenario's fault schedule, moved 20 s earlier to keep the run short: the glitch is
set at 20 s and cleared at 35 s by a tester's PARAM_SET, with a 3 m height glitch
(SIM_GPS1_GLTCH_Z) alongside. The EKF refuses the glitched
fixes (GPS_GLITCHING), resets onto them 7 s later (a position jump), and back again 7 s
after the glitch ends. Everything is scored from ground truth.
"""

import dataclasses

import numpy as np
import pytest

from chasecam.app.scenario import FaultConfig, ScoringConfig, load_scenario

SHIFT_S = 20.0


@pytest.fixture(scope="module")
def glitch_run(run_probed):
    sc = load_scenario("drone-glitch")
    faults = [FaultConfig(f.at_s - SHIFT_S, f.param, f.value) for f in sc.faults]
    # and 3 m of height with it, so each reset also steps the estimate's height (the full
    # seed-1 run's resets carry 4.9 m and 0.8 m of GPS height noise)
    faults += [
        FaultConfig(20.0, "SIM_GPS1_GLTCH_Z", 3.0),
        FaultConfig(35.0, "SIM_GPS1_GLTCH_Z", 0.0),
    ]
    sc = dataclasses.replace(sc, faults=faults, scoring=ScoringConfig(warmup_s=10.0))
    events = []
    m, comp, probe = run_probed(sc, seed=1, duration_s=58.0)
    events = [(e.stamp_s, e.kind, e.text) for e in comp.events]
    return m, comp, probe, events


def test_the_scenario_schedules_a_20_m_glitch_and_its_end():
    sc = load_scenario("drone-glitch")
    assert [(f.at_s, f.param) for f in sc.faults] == [
        (40.0, "SIM_GPS1_GLTCH_X"),
        (55.0, "SIM_GPS1_GLTCH_X"),
    ]
    assert 15.0 < sc.faults[0].value * 111_000 < 25.0 and sc.faults[1].value == 0.0


def test_the_companion_sees_what_ardupilot_sends_on_a_glitch(glitch_run):
    _, comp, _, events = glitch_run
    texts = [(t, x) for t, k, x in events if k == "statustext"]
    glitch = [t for t, x in texts if x == "GPS Glitch or Compass error"]
    cleared = [t for t, x in texts if x == "Glitch cleared"]
    assert len(glitch) == 2 and 20.0 <= glitch[0] < 21.0 and 35.0 <= glitch[1] < 36.0
    assert len(cleared) == 2
    # two EKF resets (onto the glitch, and back), each a jump of about the glitch
    jumps = [float(np.hypot(*d[:2])) for _, d in comp.position_resets]
    assert len(jumps) == 2 and all(10.0 < j < 35.0 for j in jumps)
    t_reset = [t for t, _ in comp.position_resets]
    assert 26.0 < t_reset[0] < 29.0 and 41.0 < t_reset[1] < 44.0


def test_the_supervisor_holds_while_the_position_is_untrustworthy_and_resumes(glitch_run):
    _, _, probe, _ = glitch_run
    holds = probe.state_times("NAV_HOLD")
    assert len(holds) == 2 and 20.0 < holds[0] < 21.5 and 35.0 < holds[1] < 36.5
    resumes = [t for t in probe.state_times("FOLLOW") if t > holds[1]]
    assert resumes and resumes[0] < 47.0


def test_the_true_vehicle_stays_put_through_an_ekf_reset(glitch_run):
    # without moving the hold with the reset the vehicle flies the jump: 4.1 m in these
    # 2.3 s (position_jump_m 1000, same seed), then on toward the full ~17 m
    _, comp, probe, _ = glitch_run
    t_reset = comp.position_resets[0][0]
    assert probe.vehicle_travel_m(t_reset - 0.3, t_reset + 2.0) < 1.5


def test_no_fence_violation_nothing_nonfinite_and_the_subject_in_frame_after_recovery(
    glitch_run,
):
    m, _, probe, _ = glitch_run
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0
    resumed = [t for t in probe.state_times("FOLLOW") if t > 36.0][0]
    assert probe.in_frame_pct(resumed) >= 95.0
    assert probe.in_frame_pct(20.0, resumed) >= 80.0


def test_the_subject_keeps_its_track_across_both_resets(glitch_run):
    # Each reset moves the vehicle's estimate by ~20 m and its height by ~3 m (the
    # simulated EKF resets all three axes onto the GPS): the tracks slide along their rays
    # and keep their height, so the walker's next observation meets the same track. When
    # the tracks were translated by the whole step (main before s4-glitch, same run) the
    # subject's track missed at both resets, coasted and was re-identified twice.
    _, comp, _, _ = glitch_run
    steps = [float(d[2]) for _, d in comp.position_resets]
    assert len(steps) == 2 and all(2.0 < abs(z) < 5.0 for z in steps)
    assert comp.tracker.subject.subject_id == 1
    assert comp.tracker.totals.reidentified == 0
