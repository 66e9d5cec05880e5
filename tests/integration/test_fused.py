"""fused on beacon-glitch: the phone's fixes in the subject's track, with a biased, late
phone; the camera blinded for 14 s while the phone's fixes jump 500 m for 5 s of it.

The fixes must carry the chase while the camera is blind (corrected for the phone's
offset, learnt while the camera saw the subject), the jump must be refused, and the
camera must take the track back when it sees again. Scored from ground truth.
"""

import dataclasses

import numpy as np
import pytest

from chasecam.app.scenario import ScoringConfig, load_scenario, with_mode
from chasecam.msgs import topics as T

GLITCH_S = (20.0, 25.0)
BLIND_S = (18.0, 32.0)


@pytest.fixture(scope="module")
def fused_run(run_probed):
    sc = with_mode(load_scenario("beacon-glitch"), "fused")
    beacon = dataclasses.replace(
        sc.world.beacon, glitch_start_s=GLITCH_S[0], bias_n_m=3.0, bias_e_m=-2.0, delay_s=0.5
    )
    sc = dataclasses.replace(
        sc, world=dataclasses.replace(sc.world, beacon=beacon), scoring=ScoringConfig(10.0)
    )
    steps = []

    def watch(bus, comp):
        last = {}

        def on_tracks(ts):
            s = ts.subject()
            if s is not None and last.get("id") == s.track_id:
                steps.append((ts.stamp_s, float(np.linalg.norm(s.pos_ned_m[:2] - last["p"][:2]))))
            if s is not None:
                last.update(id=s.track_id, p=s.pos_ned_m.copy())

        bus.subscribe(T.TRACKS, on_tracks)

    m, comp, probe = run_probed(sc, seed=1, duration_s=45.0, blind=BLIND_S, on_start=watch)
    return m, comp, probe, steps


def test_the_fixes_enter_the_subjects_track_also_while_the_camera_sees(fused_run):
    _, comp, _, _ = fused_run
    assert comp.fuser is not None and comp.fuser.learnt >= 8
    assert comp.beacon_fused >= 30


def test_every_glitched_fix_is_refused(fused_run):
    _, comp, _, _ = fused_run
    refused = [
        e for e in comp.events if e.kind == "beacon_rejected" and GLITCH_S[0] <= e.stamp_s < 26.0
    ]
    assert len(refused) == 5


def test_the_phone_keeps_the_chase_while_the_camera_is_blind(fused_run):
    m, _, probe, _ = fused_run
    assert probe.max_setpoint_distance_m(GLITCH_S[0], GLITCH_S[1] + 2.0) < 30.0
    assert probe.max_vehicle_distance_m(*BLIND_S) < 28.0
    assert probe.in_frame_pct(BLIND_S[1], BLIND_S[1] + 10.0) >= 90.0
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0


def test_the_subject_estimate_does_not_jump_at_the_hand_overs(fused_run):
    """Frame-to-frame steps of the subject's estimate (a walker at ~1.5 m/s moves 5 cm a
    frame) around the camera's loss and return."""
    _, _, _, steps = fused_run
    around = [d for t, d in steps if abs(t - BLIND_S[0]) < 3.0 or abs(t - BLIND_S[1]) < 3.0]
    assert around and max(around) < 3.0
