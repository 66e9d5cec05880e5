"""The phone as identity witness: two riders, one phone, fixes with a slow error."""

import math

import numpy as np
import pytest

from chasecam.tracking.phone import ArrivalAges, PhoneConfig, PhoneErrorFilter
from chasecam.tracking.witness import PhoneWitness

P_TRACK = np.diag([0.3, 0.3, 0.3, 0.2, 0.2, 0.2])  # a vision track's covariance, m², m²/s²


def two_riders(t_s, sep_m=10.0, speeds=(8.0, 6.0)):
    """Rider 1 (the phone's) and rider 2, ``sep_m`` apart across the road: ids, x, P."""
    x = np.zeros((2, 6))
    x[0, :2], x[0, 3:5] = (speeds[0] * t_s, 0.0), (speeds[0], 0.0)
    x[1, :2], x[1, 3:5] = (speeds[1] * t_s + 5.0, sep_m), (speeds[1], 0.0)
    return np.array([1, 2]), x, np.tile(P_TRACK, (2, 1, 1)), np.array([True, True])


class Phone:
    """Fixes of rider 1 with the sim's error: Gauss–Markov σ ``noise_m`` (20 s), a constant
    ``bias`` and a latency ``delay_s`` (the fix is where the rider was then)."""

    def __init__(self, seed, noise_m=3.0, bias=(0.0, 0.0), delay_s=0.0):
        self.rng = np.random.default_rng(seed)
        self.noise_m, self.bias, self.delay_s = noise_m, np.array(bias), delay_s
        self.err = self.rng.standard_normal(2) * noise_m

    def fix(self, x_rider):
        self.err = 0.95 * self.err + math.sqrt(1 - 0.95**2) * self.noise_m * (
            self.rng.standard_normal(2)
        )
        return x_rider[:2] - self.delay_s * x_rider[3:5] + self.err + self.bias


def fly(witness, phone, n, subject=None, chosen_by="", riders=two_riders, start_s=1.0):
    """Feed ``n`` fixes at 1 Hz; returns [(fix index, track chosen)] and the last verdict."""
    switches, v = [], None
    for k in range(n):
        t = start_s + k
        ids, x, P, conf = riders(t)
        v = witness.on_fix(
            t, phone.fix(x[0]), phone.noise_m, (ids, x, P, conf, t), subject, chosen_by
        )
        if v.switch_to is not None:
            subject, chosen_by = v.switch_to, "phone"
            switches.append((k + 1, v.switch_to))
    return switches, v


def test_the_witness_picks_the_right_rider_of_two_10_m_apart_within_eight_fixes():
    firsts = []
    for seed in range(40):
        switches, _ = fly(PhoneWitness(PhoneConfig(), 20.0), Phone(seed), 30)
        assert switches and switches[0][1] == 1, f"seed {seed}: {switches}"
        assert len(switches) == 1, f"seed {seed}: switched again {switches}"
        firsts.append(switches[0][0])
    assert max(firsts) <= 8 and np.median(firsts) <= 3


def test_the_switch_is_said_with_the_track_it_was():
    w = PhoneWitness(PhoneConfig(), 20.0)
    switches, _ = fly(w, Phone(3), 10, subject=2, chosen_by="auto")
    assert switches and switches[0][1] == 1
    w2 = PhoneWitness(PhoneConfig(), 20.0)
    phone = Phone(3)
    for k in range(10):
        t = 1.0 + k
        ids, x, P, conf = two_riders(t)
        v = w2.on_fix(t, phone.fix(x[0]), 3.0, (ids, x, P, conf, t), 2, "auto")
        if v.switch_to is not None:
            assert v.text == "phone says the subject is track 1 (was 2)"
            break
    else:
        pytest.fail("no switch")


def test_parallel_riders_are_not_guessed_between_when_the_phone_cannot_tell():
    """Same speed, 10 m apart, a 3 m slowly wandering error: the phone alone is weak
    evidence; whatever it decides must be right, and it must not flip."""
    wrong = flips = 0
    for seed in range(40):
        switches, _ = fly(
            PhoneWitness(PhoneConfig(), 20.0),
            Phone(seed),
            40,
            riders=lambda t: two_riders(t, speeds=(8.0, 8.0)),
        )
        wrong += bool(switches) and switches[0][1] != 1
        flips += max(0, len(switches) - 1)
    assert wrong == 0 and flips == 0


def test_a_glitch_fitting_no_track_is_refused_and_changes_no_evidence():
    w = PhoneWitness(PhoneConfig(), 20.0)
    phone = Phone(1)
    fly(w, phone, 5)
    before = w.evidence()
    ids, x, P, conf = two_riders(6.0)
    v = w.on_fix(
        6.0, phone.fix(x[0]) + np.array([500.0, 0.0]), 3.0, (ids, x, P, conf, 6.0), 1, "phone"
    )
    assert not v.accepted and "jumped 5" in v.reason
    assert w.evidence() == before and w.glitches == 1
    # the next good fix is believed again
    ids, x, P, conf = two_riders(7.0)
    assert w.on_fix(7.0, phone.fix(x[0]), 3.0, (ids, x, P, conf, 7.0), 1, "phone").accepted


def test_a_biased_phone_keeps_the_operators_subject():
    """The phone reads 4 m toward the other rider (10 m away, same speed): two minutes of
    fixes never overrule the operator's choice."""
    for seed in range(30):
        switches, v = fly(
            PhoneWitness(PhoneConfig(), 20.0),
            Phone(seed, bias=(0.0, 4.0)),
            120,
            subject=1,
            chosen_by="operator",
            riders=lambda t: two_riders(t, speeds=(8.0, 8.0)),
        )
        assert switches == [], f"seed {seed}: {switches}"


def test_a_biased_phone_still_finds_a_subject_that_moves_differently():
    for seed in range(20):
        switches, _ = fly(PhoneWitness(PhoneConfig(), 20.0), Phone(seed, bias=(3.0, 3.0)), 20)
        assert switches and switches[0][1] == 1 and len(switches) == 1, f"seed {seed}"


def weaving_riders(t_s):
    """Two riders 10 m apart weaving down a trail (the heading swings ±40° every 20 s)."""
    ids, x, P, conf = two_riders(t_s)
    for i, (speed, off) in enumerate(((8.0, 0.0), (6.0, 10.0))):
        w = 2 * math.pi / 20.0
        a = 0.7 * speed / w  # lateral amplitude: heading swings ±atan(0.7)
        x[i, :2] = (speed * t_s, off + a * math.sin(w * t_s))
        x[i, 3:5] = (speed, a * w * math.cos(w * t_s))
    return ids, x, P, conf


def test_a_late_phone_is_allowed_for_and_its_latency_learnt_where_the_path_turns():
    """Fixes 1 s old at 8 m/s land 8 m behind the rider: the latency state explains it
    (on a straight road latency and an along-track offset are the same thing; on a
    weaving trail they are not, and the filter learns the latency)."""
    firsts, lats = [], []
    for seed in range(20):
        w = PhoneWitness(PhoneConfig(), 20.0)
        switches, _ = fly(w, Phone(seed, delay_s=1.0), 40, riders=weaving_riders)
        assert switches and switches[0][1] == 1 and len(switches) == 1, f"seed {seed}"
        firsts.append(switches[0][0])
        lats.append(w.filter_of(1).latency_s)
    assert max(firsts) <= 8
    assert np.median(lats) == pytest.approx(1.0, abs=0.2) and min(lats) > 0.5


def test_a_dropout_costs_no_switch_and_the_fix_after_it_is_no_glitch():
    w = PhoneWitness(PhoneConfig(), 20.0)
    phone = Phone(2)
    switches, _ = fly(w, phone, 10)
    assert switches == [(switches[0][0], 1)]
    # 30 s without fixes; the riders went on at 8 and 6 m/s
    switches2, v = fly(w, phone, 10, subject=1, chosen_by="phone", start_s=41.0)
    assert switches2 == [] and v.accepted and v.supported == 1


def test_arrival_ages_are_the_excess_over_the_freshest_fix():
    ages = ArrivalAges()
    assert ages.extra_s(10.0, 1000.0) == 0.0  # phone clock offset 990 s − any age
    assert ages.extra_s(11.3, 1001.0) == pytest.approx(0.3)
    assert ages.extra_s(12.0, 1002.0) == pytest.approx(0.0)
    assert ages.extra_s(13.0, math.nan) == 0.0


def test_the_error_filter_learns_a_constant_offset_from_a_known_track():
    cfg = PhoneConfig()
    f = PhoneErrorFilter(cfg, 3.0, 0.0)
    rng = np.random.default_rng(5)
    for k in range(1, 40):
        p, v = np.array([2.0 * k, 0.0]), np.array([2.0, 0.0])
        z = p + np.array([4.0, -2.0]) + 0.5 * rng.standard_normal(2)
        f.predict(float(k), 3.0)
        r, S, H = f.innovation(z, p, v, 0.01 * np.eye(2), 3.0)
        f.update(r, S, H)
    assert f.bias_ne_m == pytest.approx([4.0, -2.0], abs=1.0)


def _fly_with_velocity(seed, n, riders, track_rows=slice(None), vel_noise=0.3):
    """As ``fly`` with the phone also reporting its velocity (Doppler, ``vel_noise`` σ)
    and only ``track_rows`` of the riders tracked; returns (fix index, track) or None."""
    w, phone = PhoneWitness(PhoneConfig(), 20.0), Phone(seed)
    rng = np.random.default_rng(seed + 1000)
    subject, chosen_by = None, ""
    for k in range(n):
        t = 1.0 + k
        ids, x, P, conf = riders(t)
        z, vel = phone.fix(x[0]), x[0, 3:5] + vel_noise * rng.standard_normal(2)
        tracks = (ids[track_rows], x[track_rows], P[track_rows], conf[track_rows], t)
        v = w.on_fix(t, z, phone.noise_m, tracks, subject, chosen_by, 0.0, vel)
        if v.switch_to is not None:
            return k + 1, v.switch_to
    return None


def test_the_phones_velocity_tells_two_riders_apart_sooner():
    # position alone (the test above): median 3 fixes, up to 6-8; with the velocity: 2
    firsts = []
    for seed in range(40):
        got = _fly_with_velocity(seed, 30, two_riders)
        assert got is not None and got[1] == 1, f"seed {seed}: {got}"
        firsts.append(got[0])
    assert max(firsts) <= 3 and np.median(firsts) <= 2


def test_the_phones_velocity_adds_no_confidence_between_riders_that_move_alike():
    wrong = 0
    for seed in range(40):
        got = _fly_with_velocity(seed, 40, lambda t: two_riders(t, speeds=(8.0, 8.0)))
        wrong += got is not None and got[1] != 1
    assert wrong == 0


@pytest.mark.xfail(
    strict=True,
    reason="known: with the subject untracked (hidden) the phone is given to a look-alike "
    "11 m off in 36-37 of 40 runs, with or without its velocity: the phone-error filter "
    "absorbs the offset as the phone's slow error and 'on none of them' is too weak",
)
def test_a_phone_whose_rider_is_not_tracked_is_not_given_to_a_look_alike():
    chosen = [
        _fly_with_velocity(seed, 40, two_riders, track_rows=slice(1, 2)) for seed in range(40)
    ]
    assert sum(c is not None for c in chosen) <= 2
