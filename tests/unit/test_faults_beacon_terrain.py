"""The pieces of the fault scenarios, exactly: fault schedule, phone → link, terrain map,
terrain-aware envelope and vantage, the supervisor's NAV_HOLD."""

import math

import numpy as np
import pymap3d
import pytest

from chasecam.app.scenario import load_scenario
from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.control import ConsentConfig, Supervisor
from chasecam.link import MavLinkCore
from chasecam.localisation.terrain_map import TerrainMap, write_terrain_map
from chasecam.msgs import Setpoint, Track, TrackSet, VehicleState
from chasecam.msgs import topics as T
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig, cone_vantage
from chasecam.schema import ConfigError
from chasecam.sim.config import ActorConfig, BeaconConfig, HomeConfig, WorldConfig
from chasecam.sim.phone import PHONE_SYSID, Phone
from chasecam.sim.sitl import Fault, FaultSchedule
from chasecam.sim.vehicle import Home, SimVehicle
from chasecam.sim.world import World

HOME = HomeConfig(-31.98, 115.82, 20.0)


# ------------------------------------------------------------------ fault schedule
@pytest.mark.parametrize(
    ("faults", "message"),
    [
        (
            "[{at_s: 10, param: SIM_GPS1_GLITCH_X, value: 1}]",
            r"faults\[0\].param: 'SIM_GPS1_GLITCH_X' is not a parameter",
        ),
        (
            "[{at_s: 95, param: SIM_GPS1_GLTCH_X, value: 0.0001}]",
            r"faults\[0\].at_s: 95.0 s is after the end",
        ),
        (
            "[{at_s: 10, param: SIM_GPS1_GLTCH_X, value: 20}]",
            r"faults\[0\].value: SIM_GPS1_GLTCH_X is in degrees",
        ),
        (
            "[{at_s: -1, param: SIM_GPS1_GLTCH_X, value: 0}]",
            r"faults\[0\].at_s: -1.0 \(s\) is out of range",
        ),
        ("[{at_s: 10, value: 0}]", r"faults\[0\].param: required key is missing"),
    ],
)
def test_bad_fault_schedules_fail_naming_the_entry(tmp_path, faults, message):
    p = tmp_path / "f.yaml"
    p.write_text(f"name: f\nduration_s: 90\nfaults: {faults}\n")
    with pytest.raises(ConfigError, match=message):
        load_scenario(str(p))


def test_a_scheduled_fault_reaches_the_vehicle_as_a_param_set_at_its_time():
    v = SimVehicle(Home(HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m), np.random.default_rng(0))
    sched = FaultSchedule([Fault(0.5, "SIM_GPS1_GLTCH_X", 0.0002), Fault(0.2, "SIM_WIND_SPD", 4)])
    first: dict[str, float] = {}
    for _ in range(100):
        v.step(0.01)
        sched.apply(v)
        for name in ("SIM_WIND_SPD", "SIM_GPS1_GLTCH_X"):
            if v.params[name] != 0.0:
                first.setdefault(name, round(v.t_s, 2))
    assert first == {"SIM_WIND_SPD": 0.2, "SIM_GPS1_GLTCH_X": 0.5}
    assert v.params["SIM_GPS1_GLTCH_X"] == pytest.approx(0.0002)  # float32 on the wire
    assert [f.param for f in sched.applied] == ["SIM_WIND_SPD", "SIM_GPS1_GLTCH_X"]


# ---------------------------------------------------------------- phone → link
def test_the_phones_follow_target_becomes_a_beacon_fix_on_the_companion():
    world = World(
        [ActorConfig(start_n_m=30.0, speed_m_s=0.0)],
        np.random.default_rng(3),
        WorldConfig(beacon=BeaconConfig(enabled=True, noise_m=0.0)),
    )
    phone = Phone(world, HOME, world.cfg.beacon)
    bus, clock = Bus(), SimClock()
    link = MavLinkCore(bus, clock, beacon_sysid=PHONE_SYSID)
    fixes = []
    bus.subscribe(T.BEACON, fixes.append)
    for k in range(1, 301):
        clock.set(k * 0.01)
        link.receive(b"".join(phone.step(clock.now_s())))
    assert len(fixes) == 3 and phone.sent == 3
    n, e, d = pymap3d.geodetic2ned(
        fixes[-1].lat_deg,
        fixes[-1].lon_deg,
        fixes[-1].alt_amsl_m,
        HOME.lat_deg,
        HOME.lon_deg,
        HOME.alt_amsl_m,
    )
    truth = world.subject.pos_ne_m
    assert math.hypot(n - truth[0], e - truth[1]) < 0.02 and d == pytest.approx(-1.0, abs=0.01)
    assert fixes[-1].h_acc_m == pytest.approx(0.5) and fixes[-1].source == f"beacon:{PHONE_SYSID}"


def test_the_link_ignores_a_beacon_from_another_system_id():
    world = World(
        [ActorConfig()], np.random.default_rng(3), WorldConfig(beacon=BeaconConfig(enabled=True))
    )
    phone = Phone(world, HOME, world.cfg.beacon, sysid=77)
    bus, clock = Bus(), SimClock()
    link = MavLinkCore(bus, clock, beacon_sysid=PHONE_SYSID)
    fixes = []
    bus.subscribe(T.BEACON, fixes.append)
    clock.set(1.0)
    link.receive(b"".join(phone.step(1.0)))
    assert fixes == [] and phone.sent == 1


# ----------------------------------------------------------------- terrain map
def _slope_map(tmp_path, tan=0.5):
    ax = -100.0 + 5.0 * np.arange(41)
    nn, _ = np.meshgrid(ax, ax, indexing="ij")
    lat0, lon0, _ = pymap3d.ned2geodetic(-100.0, -100.0, 0.0, HOME.lat_deg, HOME.lon_deg, 20.0)
    path = write_terrain_map(tmp_path / "t.npz", 20.0 - tan * nn, lat0, lon0, 5.0)
    tm = TerrainMap.load(path)
    tm.set_home(HOME.lat_deg, HOME.lon_deg, 20.0)
    return tm


def test_a_terrain_map_file_round_trips_and_interpolates_a_plane_exactly(tmp_path):
    tm = _slope_map(tmp_path)
    n = np.array([0.0, 12.3, -47.5, 99.0])
    e = np.array([0.0, -3.0, 61.2, 7.0])
    assert tm.height_m(n, e) == pytest.approx(-0.5 * n, abs=0.01)
    assert tm.height_at(500.0, 0.0) == pytest.approx(-50.0, abs=0.01)  # the edge continues


def test_a_bad_terrain_map_file_fails_with_what_is_wrong(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        TerrainMap.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "bad.npz", height_amsl_m=np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="missing origin_lat_deg, origin_lon_deg, spacing_m"):
        TerrainMap.load(tmp_path / "bad.npz")
    h = np.zeros((3, 3))
    h[1, 1] = np.nan
    p = write_terrain_map(tmp_path / "nan.npz", h, 0.0, 0.0, 5.0)
    with pytest.raises(ConfigError, match="non-finite"):
        TerrainMap.load(p)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ConfigError, match="not a readable .npz"):
        TerrainMap.load(tmp_path / "junk.npz")


def test_the_terrain_envelope_keeps_setpoints_above_the_ground_under_them(tmp_path):
    tm = _slope_map(tmp_path)
    env = Envelope(EnvelopeConfig(300.0, 5.0, 6.0, 60.0, "terrain"), tm.height_at)
    low = env.clamp(np.array([80.0, 0.0, 50.0]))  # 50 m below home, ground at -40
    assert -low[2] == pytest.approx(-40.0 + 6.0, abs=0.01) and env.contains(low)
    high = env.clamp(np.array([-80.0, 0.0, -200.0]))  # ground at +40
    assert -high[2] == pytest.approx(100.0, abs=0.01)
    with pytest.raises(ValueError, match="terrain map"):
        Envelope(EnvelopeConfig(alt_reference="terrain"))


def test_the_vantage_over_terrain_is_at_the_chase_height_above_the_ground_under_it(tmp_path):
    tm = _slope_map(tmp_path, tan=math.tan(math.radians(20)))
    chase = ChaseConfig(altitude_m=15.0, elevation_deg=35.0)
    g = tm.height_at
    subj = np.array([50.0, 0.0, -(g(50.0, 0.0) + 1.0)])
    vp = cone_vantage(subj, np.array([0.0, 0.0, -15.0]), chase, g)
    assert -vp[2] - g(vp[0], vp[1]) == pytest.approx(15.0, abs=0.01)
    # on the cone: elevation from the subject is 35°
    el = math.degrees(math.atan2(-vp[2] + subj[2], math.hypot(*(vp[:2] - subj[:2]))))
    assert el == pytest.approx(35.0, abs=0.1)
    flat = cone_vantage(subj, np.array([0.0, 0.0, -15.0]), chase, lambda n, e: 0.0)
    assert flat == pytest.approx(cone_vantage(subj, np.array([0.0, 0.0, -15.0]), chase))


# ------------------------------------------------------------------- NAV_HOLD
def _v(t, pos, flags, var=0.1):
    return VehicleState(
        t,
        t,
        t,
        0.0,
        0.0,
        32.0,
        np.array(pos, float),
        np.zeros(3),
        np.eye(3),
        0.0,
        0.0,
        0.0,
        0.01,
        4,
        True,
        False,
        3,
        ekf_flags=flags,
        ekf_pos_var=var,
    )


def _following_supervisor():
    sup = Supervisor(
        ChaseConfig(nav_resume_s=2.0),
        Envelope(EnvelopeConfig()),
        consent=ConsentConfig(takeoff=True),
    )
    sup.state, sup._we_set_guided, sup._seen_guided, sup._step = (
        "FOLLOW",
        True,
        True,
        "climbing_done",
    )
    return sup


def _track(t, n):
    x = np.array([n, 0.0, -1.0, 1.0, 0.0, 0.0])
    return TrackSet(t, (Track(t, 1, x, np.eye(6) * 0.1, "confirmed", is_subject=True),))


GOOD = 1 | 2 | 4 | 8 | 16 | 32
GLITCH = GOOD | 32768


def test_a_gps_glitch_holds_position_framing_the_subject_until_the_ekf_is_good_again():
    sup = _following_supervisor()
    held, states = [], []
    for k in range(80):
        t = k * 0.1
        flags = GLITCH if 1.0 <= t < 3.0 else GOOD
        sup.on_vehicle(_v(t, [0.0, 0.0, -12.0], flags), t)
        sup.on_tracks(_track(t, 20.0 + t), t)
        out = sup.tick(t)
        states.append((round(t, 1), sup.state))
        held += [(round(t, 1), m.pos_ned_m.copy()) for m in out if isinstance(m, Setpoint)]
    assert (0.9, "FOLLOW") in states and (1.0, "NAV_HOLD") in states
    assert (4.9, "NAV_HOLD") in states and (5.0, "FOLLOW") in states  # 2 s of good EKF
    during = [p for t, p in held if 1.0 <= t < 5.0]
    assert during and all(np.allclose(p, [0.0, 0.0, -12.0]) for p in during)
    after = [p for t, p in held if t >= 5.0]
    assert after and after[-1][0] > 5.0  # chasing again


def test_a_high_position_variance_alone_also_holds_and_a_reset_moves_the_hold():
    sup = _following_supervisor()
    sup.on_vehicle(_v(0.0, [0.0, 0.0, -12.0], GOOD, var=1.5), 0.0)
    sup.on_tracks(_track(0.0, 20.0), 0.0)
    sup.tick(0.0)
    assert sup.state == "NAV_HOLD"
    sup.shift(np.array([20.0, 0.0, 0.0]))
    sup.on_vehicle(_v(0.1, [20.0, 0.0, -12.0], GOOD, var=1.5), 0.1)
    out = sup.tick(0.1)
    sp = [m for m in out if isinstance(m, Setpoint)]
    assert sp and np.allclose(sp[0].pos_ned_m, [20.0, 0.0, -12.0])


def test_a_reset_moves_the_remembered_subject_tracks_with_the_frame():
    sup = _following_supervisor()
    sup.on_vehicle(_v(0.0, [0.0, 0.0, -12.0], GOOD), 0.0)
    sup.on_tracks(_track(0.0, 20.0), 0.0)
    before = sup.subject.state.copy()
    sup.shift(np.array([20.0, -5.0, 0.0]))
    assert np.allclose(sup.subject.state[:3], before[:3] + [20.0, -5.0, 0.0])
    assert np.allclose(sup.subject.state[3:], before[3:])
    assert np.allclose(sup._last_seen.state[:3], before[:3] + [20.0, -5.0, 0.0])


def test_acquire_without_a_track_flies_to_a_checked_beacon_fix_and_looks_at_it():
    sup = _following_supervisor()
    sup.state = "ACQUIRE"
    sps = []
    for k in range(40):  # the phone's fixes at 1 Hz, the vehicle where it is
        t = round(0.1 * k, 6)
        sup.on_vehicle(_v(t, [0.0, 0.0, -12.0], GOOD), t)
        if k % 10 == 0:
            sup.on_beacon_fix(np.array([40.0, 30.0, -1.0]), t)
        sps += [m for m in sup.tick(t) if isinstance(m, Setpoint)]
    # the cone vantage of the fix, on the line from the fix toward the vehicle, reached
    # from where the vehicle is at join_speed_m_s (planning/join.py)
    r = (12.0 - 1.0) / math.tan(math.radians(35.0))
    want = np.array([40.0 - 0.8 * r, 30.0 - 0.6 * r, -12.0])
    assert np.allclose(sps[-1].pos_ned_m, want, atol=1e-6)
    for sp in sps:
        n, e = sp.pos_ned_m[:2]
        assert abs(0.6 * n - 0.8 * e) < 1e-6 and 0.0 <= n <= want[0] + 1e-6  # on the line
        assert sp.yaw_rad == pytest.approx(math.atan2(30.0, 40.0))
    steps = np.linalg.norm(np.diff([sp.pos_ned_m for sp in sps], axis=0), axis=1)
    assert steps.max() <= 1.0 + 1e-6
    sup.on_vehicle(_v(7.0, [0.0, 0.0, -12.0], GOOD), 7.0)
    stale = sup.tick(7.0)  # beacon_fresh_s 2.5: back to turning on the spot
    sp2 = next(m for m in stale if isinstance(m, Setpoint))
    assert np.allclose(sp2.pos_ned_m, [0.0, 0.0, -12.0])
