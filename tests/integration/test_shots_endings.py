"""Shots, thirds framing and endings in the closed loop, scored from ground truth.

Each shot's scenario (scenarios/walk-behind, bike-side, walk-orbit, walk-thirds, and the
cross pairs by a chase override) holds its figure from issue #16: behind and side their
angle to the subject's smoothed heading within 10° RMS on walk and bike, the orbit its
radius within 1 m RMS on walk, the thirds the subject within 0.03 of its third (median).
The endings: a subject lost (camera blacked out) ends the chase at lost_action_s with RTL
(consent) or a hold (no consent); a small battery ends it with RTL before the flight
controller's own battery failsafe.
"""

import dataclasses
import re

import numpy as np
import pytest

from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.control import ConsentConfig
from chasecam.msgs import topics as T

pytestmark = pytest.mark.slow
GUIDED, RTL = 4, 6


def _scenario(name, **chase):
    sc = load_scenario(name)
    if chase:
        sc = dataclasses.replace(sc, chase=dataclasses.replace(sc.chase, **chase))
    return sc


@pytest.mark.parametrize(
    ("name", "chase"),
    [
        ("walk-behind", {}),
        ("bike-side", {}),
        ("walk-behind", {"shot": "side"}),
        ("bike-side", {"shot": "behind"}),
    ],
)
def test_behind_and_side_hold_their_angle_to_the_heading_within_10_deg_rms(name, chase):
    m = run(_scenario(name, **chase), seed=1)[0]
    assert m.shot_angle_error_rms_deg <= 10.0
    assert m.in_frame_pct >= 99.5
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0


def test_the_orbit_holds_its_radius_within_1_m_rms_on_walk():
    m = run(_scenario("walk-orbit"), seed=1)[0]
    assert m.orbit_radius_error_rms_m <= 1.0
    assert m.in_frame_pct >= 99.5
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0


def test_thirds_framing_puts_the_subject_within_0_03_of_its_third():
    sc = _scenario("walk-thirds")
    off_centre = []

    def on_start(bus, comp):
        def frame(ft):
            a = next(a for a in ft.actors if a.is_subject)
            if ft.stamp_s >= sc.scoring.warmup_s and a.in_front:
                off_centre.append(abs(a.centre_px[0] / ft.width_px - 0.5))

        bus.subscribe(T.TRUTH_FRAME, frame)

    m = run(sc, seed=1, on_start=on_start)[0]
    assert m.framing_error_median <= 0.03
    assert m.in_frame_pct >= 99.5
    # … and that is a third, not the centre: 1/6 of the width off it
    assert np.median(off_centre) == pytest.approx(1 / 6, abs=0.03)


def _lost_run(run_probed, consent):
    sc = _scenario("walk", lost_action="rtl", lost_action_s=10.0)
    sc = dataclasses.replace(sc, consent=consent)
    m, comp, probe = run_probed(sc, seed=1, duration_s=50.0, blind=(25.0, 999.0))
    ended = [e for e in comp.events if e.kind == "chase_ended_lost"]
    return comp, probe, ended


def _last_seen_s(probe):
    return max(t for t, s in probe.states if s == "FOLLOW")


def test_a_lost_subject_ends_the_chase_with_rtl_at_its_time(run_probed):
    comp, probe, ended = _lost_run(run_probed, ConsentConfig(takeoff=True, mode_changes=True))
    assert len(ended) == 1
    # the camera went black at 25 s: the subject was last seen within a frame of it
    assert ended[0].stamp_s == pytest.approx(25.0 + 10.0, abs=0.3)
    assert comp.supervisor.state == "YIELD" and comp.supervisor.reason.startswith("RTL")
    assert comp.link.telemetry._custom_mode == RTL
    # the vehicle heads home: closer to it 10 s after the ending than at it
    t_end = ended[0].stamp_s
    at = lambda t: next(p for s, p, _ in probe.world if s >= t)  # noqa: E731
    assert np.hypot(*at(t_end + 10.0)[:2]) < np.hypot(*at(t_end)[:2]) - 5.0


def test_without_consent_a_lost_subject_ends_with_a_hold_where_it_is(run_probed):
    comp, probe, ended = _lost_run(run_probed, ConsentConfig(takeoff=True, mode_changes=False))
    assert len(ended) == 1 and ended[0].stamp_s == pytest.approx(35.0, abs=0.3)
    assert "RTL needs consent.mode_changes" in ended[0].text
    assert comp.supervisor.state == "ENDED" and comp.link.telemetry._custom_mode == GUIDED
    t_end = ended[0].stamp_s
    after = [p for s, p, _ in probe.world if s >= t_end + 3.0]
    drift = max(float(np.hypot(*(p[:2] - after[0][:2]))) for p in after)
    assert drift < 1.0


def test_a_low_battery_ends_the_chase_with_rtl_before_the_flight_controllers_failsafe():
    sc = load_scenario("walk-battery")
    texts = []

    def on_start(bus, comp):
        bus.subscribe(T.EVENT, lambda e: texts.append((e.stamp_s, e.kind, e.text)))

    m, comp, sim = run(sc, seed=1, on_start=on_start)
    ended = [(t, text) for t, kind, text in texts if kind == "chase_ended_battery"]
    assert len(ended) == 1
    t_end, text = ended[0]
    # 40 % reached, then battery_end_s (3 s at ~1 %/s) before it ends
    assert re.search(r"battery low \((3[6-9]|40) % left\): chase ended, asking for RTL", text)
    fc_low = [t for t, kind, text in texts if kind == "statustext" and "Battery 1 is low" in text]
    assert not fc_low or fc_low[0] > t_end
    assert sim.vehicle.mode == RTL
