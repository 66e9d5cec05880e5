"""The simulated phone's faults: dropouts, a bias, a delay (and nothing changes without them)."""

import dataclasses
import math

import numpy as np
import pymap3d
import pytest

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.link import MavLinkCore
from chasecam.msgs import topics as T
from chasecam.schema import ConfigError, load
from chasecam.sim.config import ActorConfig, BeaconConfig, HomeConfig, WorldConfig
from chasecam.sim.phone import PHONE_SYSID, Phone
from chasecam.sim.world import World

HOME = HomeConfig(-31.98, 115.82, 20.0)
DT = 0.01


def fly_phone(beacon, seconds=20.0, seed=3, phone_seed=1):
    """(fixes the companion received, phone, the subject's true (n, e) at each fix time)."""
    world = World(
        [ActorConfig(start_n_m=30.0, speed_m_s=1.5, heading_deg=90.0)],
        np.random.default_rng(seed),
        WorldConfig(beacon=beacon),
    )
    phone = Phone(world, HOME, beacon, seed=phone_seed)
    bus, clock = Bus(), SimClock()
    link = MavLinkCore(bus, clock, beacon_sysid=PHONE_SYSID)
    fixes, truth = [], {}
    bus.subscribe(T.BEACON, fixes.append)
    for k in range(1, int(seconds / DT) + 1):
        t = k * DT
        world.step(DT)
        clock.set(t)
        truth[round(t, 2)] = world.subject.pos_ne_m.copy()
        link.receive(b"".join(phone.step(t)))
    return fixes, phone, truth


def ne(fix):
    n, e, _ = pymap3d.geodetic2ned(
        fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m
    )
    return np.array([n, e])


def test_without_faults_the_phone_sends_exactly_the_worlds_fixes():
    beacon = BeaconConfig(enabled=True, noise_m=3.0)
    fixes, phone, _ = fly_phone(beacon)
    assert len(fixes) == 20 and phone.dropped == 0
    taken = [f for _, _, f in phone.fixes]
    # the world's own noise process, drawn the same way as before the phone had faults
    world = World(
        [ActorConfig(start_n_m=30.0, speed_m_s=1.5, heading_deg=90.0)],
        np.random.default_rng(3),
        WorldConfig(beacon=beacon),
    )
    expect = []
    for k in range(1, 2001):
        world.step(DT)
        if k % 100 == 0:
            expect.append(world.beacon_fix_ne_m())
    assert np.array_equal(np.array(taken), np.array(expect))
    for f, z in zip(fixes, taken, strict=True):
        assert ne(f) == pytest.approx(z, abs=0.02)


def test_no_fix_is_sent_in_a_dropout_and_the_subject_moves_the_same():
    on = BeaconConfig(enabled=True, noise_m=3.0, dropouts_s=[(5.0, 4.0)])
    fixes, phone, truth = fly_phone(on)
    _, _, truth0 = fly_phone(dataclasses.replace(on, dropouts_s=[]))
    got = sorted(round(f.stamp_s) for f in fixes)
    assert got == [t for t in range(1, 21) if not 5 <= t < 9]
    assert phone.dropped == 4
    assert all(np.array_equal(truth[t], truth0[t]) for t in truth)


def test_a_constant_bias_offsets_every_fix():
    fixes, _, truth = fly_phone(BeaconConfig(enabled=True, bias_n_m=4.0, bias_e_m=-3.0))
    for f in fixes:
        assert ne(f) - truth[round(f.stamp_s, 2)] == pytest.approx([4.0, -3.0], abs=0.02)


def test_a_wandering_bias_is_slow_seeded_and_has_its_sigma():
    b = BeaconConfig(enabled=True, rate_hz=5.0, bias_wander_m=2.0, bias_wander_tau_s=20.0)
    fixes, phone, truth = fly_phone(b, seconds=200.0)
    err = np.array([ne(f) - truth[round(f.stamp_s, 2)] for f in fixes])
    assert 1.0 < err.std() < 3.0
    # 0.2 s apart a step has σ 0.28 m: it wanders, it does not jump
    assert np.abs(np.diff(err, axis=0)).max() < 1.4
    again, _, _ = fly_phone(b, seconds=200.0)
    assert [ne(f).tolist() for f in again] == [ne(f).tolist() for f in fixes]
    other, _, _ = fly_phone(b, seconds=200.0, phone_seed=2)
    assert not np.allclose([ne(f) for f in other], [ne(f) for f in fixes])


def test_a_delayed_fix_arrives_late_stamped_with_when_it_was_taken():
    fixes, _, truth = fly_phone(BeaconConfig(enabled=True, delay_s=0.7))
    assert len(fixes) == 19  # the 20 s fix is still on its way
    for f in fixes:
        taken = f.device_time_s
        assert f.stamp_s - taken == pytest.approx(0.7, abs=DT + 1e-6)
        assert ne(f) == pytest.approx(truth[round(taken, 2)], abs=0.02)  # where it was then


def test_jitter_spreads_the_delay_within_its_bound():
    fixes, _, _ = fly_phone(BeaconConfig(enabled=True, delay_s=0.2, delay_jitter_s=0.5))
    ages = np.array([f.stamp_s - f.device_time_s for f in fixes])
    assert ages.min() >= 0.2 - 1e-9 and ages.max() <= 0.7 + DT and ages.std() > 0.05


def test_a_dropout_of_no_duration_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"dropouts_s\[0\].*positive"):
        load(BeaconConfig, {"enabled": True, "dropouts_s": [[5.0, 0.0]]}, "world.beacon")


def test_the_phones_fix_stamps_reach_the_fix_message():
    fixes, _, _ = fly_phone(BeaconConfig(enabled=True), seconds=3.0)
    assert [f.device_time_s for f in fixes] == pytest.approx([1.0, 2.0, 3.0])
    assert all(math.isfinite(f.stamp_s) for f in fixes)
