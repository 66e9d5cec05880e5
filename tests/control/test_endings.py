"""How a chase ends: the lost subject's final action at its time, and the low battery."""

import dataclasses

import pytest
from builders import GUIDED, flying, subject_tracks, supervisor

from chasecam.control import ConsentConfig
from chasecam.msgs import CommandRequest, Event, Setpoint

RTL, LAND = 6, 9
DT = 0.1


def _step(sup, t, mode=GUIDED, seen=False, battery_pct=80.0, volt=12.3):
    v = dataclasses.replace(
        flying(t, mode=mode), battery_remaining_pct=battery_pct, battery_voltage_v=volt
    )
    sup.on_vehicle(v, t)
    sup.on_frame(t)
    if seen:
        sup.on_tracks(subject_tracks(t, n=20.0), t)
    return sup.tick(t)


def _chase_then_lose(sup, lost_at_s=5.0, until_s=30.0, **kw):
    """Follow a subject until ``lost_at_s``, then never see it again. Returns
    [(t, state, outputs)]."""
    log, t = [], 0.0
    while t < until_s:
        out = _step(sup, t, seen=t < lost_at_s, **kw)
        log.append((t, sup.state, out))
        t = round(t + DT, 6)
    return log


def _first(log, state):
    return next(t for t, s, _ in log if s == state)


def test_a_lost_subject_ends_the_chase_with_a_hold_at_its_time_and_is_followed_when_seen_again():
    sup = supervisor(lost_action="hold", lost_action_s=10.0)
    log = _chase_then_lose(sup)
    assert "FOLLOW" in [s for _, s, _ in log] and "ACQUIRE" in [s for _, s, _ in log]
    last_seen = 4.9
    assert _first(log, "ENDED") == pytest.approx(last_seen + 10.0, abs=DT + 1e-9)
    assert "chase ended, holding" in sup.reason
    ended = [out for _, s, out in log if s == "ENDED"]
    holds = [m.pos_ned_m for out in ended for m in out if isinstance(m, Setpoint)]
    assert len(holds) > 50 and all((h == holds[0]).all() for h in holds)  # no more searching
    assert not [m for out in ended for m in out if isinstance(m, CommandRequest)]
    events = [m for out in ended for m in out if isinstance(m, Event)]
    assert [e.kind for e in events] == ["chase_ended_lost"]
    _step(sup, 30.0, seen=True)
    assert sup.state == "FOLLOW"


def test_the_lost_action_rtl_asks_for_rtl_with_consent_and_yields_to_it():
    sup = supervisor(ConsentConfig(mode_changes=True), lost_action="rtl", lost_action_s=8.0)
    log = _chase_then_lose(sup, until_s=20.0)
    t_end = _first(log, "ENDED")
    assert t_end == pytest.approx(4.9 + 8.0, abs=DT + 1e-9)
    asked = [(t, m) for t, _, out in log for m in out if isinstance(m, CommandRequest)]
    assert [(m.kind, m.value) for _, m in asked] == [("set_mode", float(RTL))]
    assert asked[0][0] == t_end
    _step(sup, 20.0, mode=RTL)
    assert sup.state == "YIELD"
    assert sup.reason == "RTL: subject lost for 8 s"


def test_without_consent_the_lost_action_rtl_holds_and_says_why():
    sup = supervisor(lost_action="rtl", lost_action_s=8.0)
    log = _chase_then_lose(sup, until_s=20.0)
    assert _first(log, "ENDED") == pytest.approx(12.9, abs=DT + 1e-9)
    assert "holding (RTL needs consent.mode_changes)" in sup.reason
    assert not [m for _, _, out in log for m in out if isinstance(m, CommandRequest)]


def test_lost_action_s_zero_searches_for_ever():
    sup = supervisor(lost_action_s=0.0)
    log = _chase_then_lose(sup, until_s=200.0)
    assert "ENDED" not in [s for _, s, _ in log]


def _battery_run(sup, level, until_s=20.0, t0=0.0):
    log, t = [], t0
    while t < until_s:
        pct, volt = level(t)
        out = _step(sup, t, seen=True, battery_pct=pct, volt=volt)
        log.append((t, sup.state, out))
        t = round(t + DT, 6)
    return log


def test_a_low_battery_percentage_ends_the_chase_with_land_and_it_does_not_resume():
    sup = supervisor(
        ConsentConfig(mode_changes=True),
        battery_action="land",
        battery_end_pct=25.0,
        battery_end_s=3.0,
    )
    log = _battery_run(sup, lambda t: (30.0 if t < 6.0 else 24.0, 11.5))
    t_end = _first(log, "ENDED")
    assert t_end == pytest.approx(9.0, abs=DT + 1e-9)
    assert "battery low (24 % left)" in sup.reason
    asked = [m for _, _, out in log for m in out if isinstance(m, CommandRequest)]
    assert [(m.kind, m.value) for m in asked] == [("set_mode", float(LAND))]
    assert [s for t, s, _ in log if t > t_end] == ["ENDED"] * len(
        [t for t, _, _ in log if t > t_end]
    )


def test_a_voltage_below_battery_end_volt_ends_the_chase_but_a_short_sag_does_not():
    sup = supervisor(battery_action="hold", battery_end_volt=10.9, battery_end_s=2.0)
    sag = _battery_run(sup, lambda t: (60.0, 10.7 if 5.0 <= t < 6.5 else 11.4))
    assert "ENDED" not in [s for _, s, _ in sag]
    sup = supervisor(battery_action="rtl", battery_end_volt=10.9, battery_end_s=2.0)
    log = _battery_run(sup, lambda t: (60.0, 10.7 if t >= 5.0 else 11.4))
    assert _first(log, "ENDED") == pytest.approx(7.0, abs=DT + 1e-9)
    assert (
        "battery low (10.70 V): chase ended, holding (RTL needs consent.mode_changes)" in sup.reason
    )


def test_after_our_rtl_a_pilot_who_re_engages_is_not_sent_home_again_at_once():
    sup = supervisor(ConsentConfig(mode_changes=True), lost_action="rtl", lost_action_s=8.0)
    _chase_then_lose(sup, until_s=14.0)
    _step(sup, 14.0, mode=RTL)
    _step(sup, 14.5, mode=RTL)
    assert sup.state == "YIELD"
    asked, t = [], 15.0
    while t < 30.0:  # the pilot switches back to GUIDED: a new search of 8 s first
        out = _step(sup, t)
        asked += [(t, m.value) for m in out if isinstance(m, CommandRequest)]
        t = round(t + DT, 6)
    assert sup.state == "ENDED"
    assert [v for _, v in asked] == [float(RTL)] and asked[0][0] == pytest.approx(23.0, abs=0.15)


def test_a_battery_ending_asks_for_its_mode_once_then_holds_when_re_engaged():
    sup = supervisor(ConsentConfig(mode_changes=True), battery_action="rtl", battery_end_s=0.0)
    log = _battery_run(sup, lambda t: (20.0, 11.0), until_s=2.0)
    asked = [m for _, _, out in log for m in out if isinstance(m, CommandRequest)]
    assert len(asked) == 1
    _step(sup, 2.0, mode=RTL, seen=True, battery_pct=20.0)
    _step(sup, 2.05, mode=RTL, seen=True, battery_pct=20.0)
    assert sup.state == "YIELD"
    log = _battery_run(sup, lambda t: (20.0, 11.0), until_s=5.0, t0=2.1)  # GUIDED again
    assert sup.state == "ENDED" and "holding" in sup.reason
    assert not [m for _, _, out in log for m in out if isinstance(m, CommandRequest)]
