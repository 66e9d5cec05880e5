"""The envelope fed deliberately bad setpoints: each one is caught."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chasecam.msgs.fence import (
    POLYGON_VERTEX_EXCLUSION,
    POLYGON_VERTEX_INCLUSION,
    FcFence,
    FenceItem,
)
from chasecam.planning.envelope import Envelope, EnvelopeConfig, ZoneConfig
from chasecam.planning.fence_shapes import fence_item_shapes
from chasecam.schema import ConfigError, load

HOME = (-31.9804, 115.8175, 20.0)
ZONE = ZoneConfig(kind="polygon", vertices=[(40, -10), (40, 10), (60, 10), (60, -10)])


def env(**kw: object) -> Envelope:
    cfg = EnvelopeConfig(
        fence_radius_m=100,
        fence_margin_m=3,
        exclusions=[ZONE],
        fc_fence="ignore",
        speed_max_h_m_s=40,
        speed_max_up_m_s=10,
        speed_max_down_m_s=10,
        accel_max_h_m_s2=30,
        accel_max_v_m_s2=20,
    )
    for k, v in kw.items():
        cfg = load(EnvelopeConfig, {**_as_dict(cfg), k: v})
    return Envelope(cfg)


def _as_dict(cfg: EnvelopeConfig) -> dict[str, object]:
    import dataclasses

    d = dataclasses.asdict(cfg)
    d["exclusions"] = [dataclasses.asdict(z) for z in cfg.exclusions]
    return d


def ned(n: float, e: float, up: float = 12.0) -> np.ndarray:
    return np.array([n, e, -up])


def test_a_target_outside_the_fence_is_pulled_inside_its_margin() -> None:
    e = env()
    out = e.plan(ned(150, 0), None, ned(0, 0), 0.0)
    assert out is not None and "clamped" in out.notes
    assert math.hypot(*out.pos_ned_m[:2]) <= 97.01


def test_a_nan_target_gives_nothing_to_send() -> None:
    e = env()
    assert e.plan(np.array([math.nan, 0, -12]), None, ned(0, 0), 0.0) is None
    assert e.clamp(np.array([0, math.inf, -12])) is None


def test_a_nan_velocity_is_never_sent() -> None:
    e = env()
    out = e.plan(ned(1, 0), np.array([math.nan, 0, 0]), ned(0, 0), 0.0)
    assert out is not None and out.vel_ned_m_s is None


def test_a_target_inside_a_zone_is_moved_out_of_it() -> None:
    e = env()
    out = e.plan(ned(45, 0), None, ned(30, 0), 0.0)
    assert out is not None
    assert e.contains(out.pos_ned_m)
    assert out.pos_ned_m[0] <= 37.01  # the zone's near side, minus the margin


def test_a_path_crossing_a_zone_is_replaced_by_the_detour_corner() -> None:
    e = env()
    vehicle, target = ned(30, 0), ned(70, 0)
    assert e.contains(target) and not e.path_clear(vehicle, target)
    for k in range(30):  # the setpoint walks from the vehicle to the corner (the limits)
        out = e.plan(target, None, vehicle, 0.1 * k)
        assert out is not None and "detour" in out.notes
        assert e.path_clear(vehicle, out.pos_ned_m)
        assert out.vel_ned_m_s is None  # no feed-forward that would carry it on
    assert abs(out.pos_ned_m[1]) > 10.0  # round a side of the zone, not through it
    assert 34.0 < out.pos_ned_m[0] < 40.0


def test_a_target_that_jumps_is_walked_there_within_the_limits() -> None:
    e = env(speed_max_h_m_s=5.0, accel_max_h_m_s2=2.0)
    veh = ned(0, 0)
    out = e.plan(ned(0, 0), None, veh, 0.0)
    assert out is not None
    prev = out.pos_ned_m
    speeds = []
    for k in range(1, 200):
        out = e.plan(ned(-60, 0), None, veh, 0.1 * k)
        assert out is not None
        speeds.append(float(np.hypot(*(out.pos_ned_m - prev)[:2])) / 0.1)
        prev = out.pos_ned_m
    assert max(speeds) <= 5.0 + 1e-6
    assert np.all(np.abs(np.diff(speeds)) <= 2.0 * 0.1 + 1e-6)
    assert prev[0] == pytest.approx(-60.0, abs=0.5)  # it gets there, without overshoot
    assert prev[0] >= -60.0 - 0.01


def test_without_limits_a_jump_passes_at_once() -> None:
    e = env(
        speed_max_h_m_s=0.0,
        accel_max_h_m_s2=0.0,
        speed_max_up_m_s=0.0,
        speed_max_down_m_s=0.0,
        accel_max_v_m_s2=0.0,
    )
    out = e.plan(ned(-60, 0), None, ned(0, 0), 0.0)
    assert out is not None and out.pos_ned_m == pytest.approx(ned(-60, 0))


def test_a_target_moving_within_the_limits_passes_unchanged_with_its_velocity() -> None:
    e = env()
    vel = np.array([1.5, 0.0, 0.0])
    for k in range(20):
        wish = ned(0.15 * k, 0)
        out = e.plan(wish, vel, ned(0.1 * k, 0), 0.1 * k)
        assert out is not None
        assert out.pos_ned_m == pytest.approx(wish)
    assert out.vel_ned_m_s == pytest.approx(vel)


def test_a_feedforward_that_would_carry_it_into_a_zone_is_dropped() -> None:
    e = env()
    out = e.plan(ned(30, 0), np.array([5.0, 0, 0]), ned(29, 0), 0.0)
    assert out is not None and out.vel_ned_m_s is None  # 2 s at 5 m/s: into the zone


def test_a_target_too_close_to_the_subject_is_pushed_out() -> None:
    e = env(subject_distance_min_m=6.0)
    subject = np.array([0.0, 0.0, -1.0])
    out = e.plan(np.array([1.0, 0.0, -4.0]), None, ned(-5, 0), 0.0, subject_ned_m=subject)
    assert out is not None and "kept away from the subject" in out.notes
    assert float(np.linalg.norm(out.pos_ned_m - subject)) >= 6.0


def test_altitudes_outside_the_band_are_clamped() -> None:
    e = env()
    assert -e.clamp(ned(0, 0, 500))[2] == pytest.approx(100.0)
    assert -e.clamp(ned(0, 0, -3))[2] == pytest.approx(4.0)


def test_the_path_over_a_hill_is_raised_to_clear_it() -> None:
    def hill(n: float, e: float) -> float:
        return 20.0 * math.exp(-((n - 30.0) ** 2) / 50.0)

    e = Envelope(EnvelopeConfig(fc_fence="ignore", alt_min_m=4.0), hill)
    vehicle, target = ned(0, 0, 10), ned(60, 0, 10)
    assert not e.path_clear(vehicle, target)
    out = e.plan(target, None, vehicle, 0.0)
    assert out is not None and "raised over the terrain" in out.notes
    assert e.path_clear(vehicle, out.pos_ned_m)


def test_a_polygon_too_small_for_its_margin_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="envelope"):
        Envelope(EnvelopeConfig(polygon=[(0, 0), (5, 0), (5, 5), (0, 5)], fence_margin_m=3))


def test_a_latlon_fence_waits_for_home() -> None:
    cfg = EnvelopeConfig(
        polygon=[(-31.9800, 115.8170), (-31.9800, 115.8180), (-31.9810, 115.8175)],
        polygon_frame="latlon",
        fc_fence="ignore",
    )
    e = Envelope(cfg)
    assert "home" in e.not_ready()
    e.set_home(*HOME)
    assert e.not_ready() == ""
    assert not e.contains(ned(80, 0))  # 80 m north is beyond the polygon's top (44 m)


def _fc(items: list[FenceItem], **params: float) -> FcFence:
    p = {"FENCE_ENABLE": 1.0, "FENCE_TYPE": 4.0, "FENCE_MARGIN": 2.0, "FENCE_ALT_MAX": 100.0}
    p.update(params)
    return FcFence(0.0, p, tuple(items))


def _square_items(cmd: int, half_m: float) -> list[FenceItem]:
    import pymap3d

    pts = [(-half_m, -half_m), (-half_m, half_m), (half_m, half_m), (half_m, -half_m)]
    out = []
    for n, e in pts:
        lat, lon, _ = pymap3d.ned2geodetic(n, e, 0.0, *HOME)
        out.append(FenceItem(cmd, float(lat), float(lon), 4.0))
    return out


def test_engaging_is_refused_until_the_fc_fence_is_read_and_contains_ours() -> None:
    e = Envelope(EnvelopeConfig(fence_radius_m=100, fc_fence="check"))
    assert e.not_ready() == ""  # nobody reads the FC's fence: nothing to wait for
    e.fc_expected = True
    e.set_home(*HOME)
    assert "reading" in e.not_ready()
    e.set_fc_fence(_fc(_square_items(POLYGON_VERTEX_INCLUSION, 50.0)))
    assert "not inside the flight controller's" in e.not_ready()
    e.set_fc_fence(_fc(_square_items(POLYGON_VERTEX_INCLUSION, 150.0)))
    assert e.not_ready() == ""
    e.set_fc_fence(FcFence(0.0, {}, (), "no answer"))
    assert "could not read" in e.not_ready()


def test_an_fc_exclusion_zone_inside_our_fence_is_refused_unless_adopted() -> None:
    items = _square_items(POLYGON_VERTEX_EXCLUSION, 10.0)
    e = Envelope(EnvelopeConfig(fence_radius_m=100, fc_fence="check"))
    e.fc_expected = True
    e.set_home(*HOME)
    e.set_fc_fence(_fc(items))
    assert "exclusion" in e.not_ready()
    a = Envelope(EnvelopeConfig(fence_radius_m=100, fc_fence="adopt"))
    a.fc_expected = True
    a.set_home(*HOME)
    a.set_fc_fence(_fc(items))
    assert a.not_ready() == ""
    assert not a.contains(ned(0, 0)) and not a.contains(ned(11, 0))
    assert a.contains(ned(16, 0))  # 10 m zone + the larger margin (5 m)


def test_fc_polygons_are_read_as_arducopter_stores_them() -> None:
    shapes = fence_item_shapes(_square_items(POLYGON_VERTEX_INCLUSION, 30.0), HOME)
    assert len(shapes) == 1 and shapes[0].inclusion
    with pytest.raises(ValueError, match="malformed"):
        fence_item_shapes(_square_items(POLYGON_VERTEX_INCLUSION, 30.0)[:3], HOME)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-300, 300, allow_nan=False),
    st.floats(-300, 300, allow_nan=False),
    st.floats(-50, 300, allow_nan=False),
    st.floats(-90, 90, allow_nan=False),
    st.floats(-90, 90, allow_nan=False),
)
def test_no_planned_setpoint_is_ever_outside_the_envelope(
    n: float, e_: float, up: float, vn: float, ve: float
) -> None:
    e = ENV
    vehicle = ned(0, -30)
    out = e.plan(ned(n, e_, up), np.array([vn, ve, 0.0]), vehicle, 0.0)
    assert out is not None
    assert e.contains(out.pos_ned_m)
    assert e.path_clear(vehicle, out.pos_ned_m)
    if out.vel_ned_m_s is not None:
        assert e.path_clear(out.pos_ned_m, out.pos_ned_m + 2.0 * out.vel_ned_m_s)


ENV = env()


def test_a_malformed_fc_fence_refuses_the_chase_and_keeps_our_fence() -> None:
    e = Envelope(EnvelopeConfig(fence_radius_m=100, fc_fence="adopt"))
    e.fc_expected = True
    e.set_home(*HOME)
    e.set_fc_fence(_fc(_square_items(POLYGON_VERTEX_INCLUSION, 30.0)[:3]))  # 3 of a 4-gon
    assert "cannot be used" in e.not_ready()
    assert e.contains(ned(50, 0))  # our own 100 m circle still stands
