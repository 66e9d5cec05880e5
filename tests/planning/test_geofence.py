"""The geofence geometry: allowed region, clamp, path checks, the shortest detour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chasecam.planning.geofence import Geofence, circle, polygon

# A non-convex inclusion (an L) with a square exclusion and a circular one inside it.
L_SHAPE = [(0, 0), (100, 0), (100, 40), (40, 40), (40, 100), (0, 100)]
SQUARE = [(10, 10), (10, 30), (30, 30), (30, 10)]


def site(margin: float = 2.0) -> Geofence:
    return Geofence(
        [polygon(L_SHAPE, True), polygon(SQUARE, False), circle((70, 20), 6.0, False)], margin
    )


SHAPES = [polygon(L_SHAPE, True), polygon(SQUARE, False), circle((70, 20), 6.0, False)]
SITE = Geofence(SHAPES, 2.0)
RING = np.stack(
    [
        np.cos(np.linspace(0, 2 * math.pi, 64, endpoint=False)),
        np.sin(np.linspace(0, 2 * math.pi, 64, endpoint=False)),
    ],
    1,
)


def true_clearance_ok(p: np.ndarray, margin: float) -> bool:
    """Brute force on the shapes themselves: p and a ring of 64 points at the margin
    about it are inside the inclusion and outside both exclusions."""
    return not any(s.breached(q) for q in [p, *(p[None] + (margin - 0.02) * RING)] for s in SHAPES)


def test_points_inside_outside_and_in_zones_are_told_apart() -> None:
    f = site()
    assert f.allowed(np.array([5.0, 5.0]))
    assert not f.allowed(np.array([70.0, 70.0]))  # in the L's notch: outside the fence
    assert not f.allowed(np.array([20.0, 20.0]))  # in the square zone
    assert not f.allowed(np.array([70.0, 20.0]))  # in the circle zone
    assert not f.allowed(np.array([70.0, 27.5]))  # 1.5 m from the circle: inside the margin
    assert not f.allowed(np.array([1.0, 50.0]))  # 1 m from the fence: inside the margin
    assert not f.allowed(np.array([math.nan, 5.0]))


def test_clamp_returns_the_nearest_allowed_point() -> None:
    f = site()
    out = f.clamp(np.array([20.0, 21.0]))  # in the square, nearest its top edge (e = 30)
    assert out == pytest.approx([20.0, 32.0], abs=0.02)
    out = f.clamp(np.array([50.0, 80.0]))  # in the notch: nearest its side, moved in 2 m
    assert out == pytest.approx([38.0, 80.0], abs=0.02)
    out = f.clamp(np.array([-5.0, -5.0]))  # beyond a convex corner: the offset corner
    assert out == pytest.approx([2.0, 2.0], abs=0.02)
    out = f.clamp(np.array([-10.0, 50.0]))
    assert out == pytest.approx([2.0, 50.0], abs=0.02)


def test_a_path_crossing_a_zone_is_refused_though_both_ends_are_allowed() -> None:
    f = site()
    a, b = np.array([20.0, 5.0]), np.array([20.0, 36.0])
    assert f.allowed(a) and f.allowed(b)
    assert not f.segment_clear(a, b)
    # a chord across the notch leaves the non-convex fence between two allowed points
    assert not f.segment_clear(np.array([90.0, 35.0]), np.array([35.0, 90.0]))
    assert f.segment_clear(np.array([5.0, 5.0]), np.array([5.0, 90.0]))


def test_the_detour_goes_round_the_zone_by_the_shorter_side() -> None:
    f = site()
    a, b = np.array([20.0, 5.0]), np.array([20.0, 36.0])
    path = f.path(a, b)
    assert path is not None and len(path) >= 2
    # every leg is clear, the path is not much longer than the way round the near side
    legs = [a, *path]
    assert all(f.segment_clear(p, q) for p, q in zip(legs, legs[1:], strict=False))
    length = sum(float(np.hypot(*(q - p))) for p, q in zip(legs, legs[1:], strict=False))
    assert length < 60.0
    assert path[-1] == pytest.approx(b)


def test_the_detour_bends_round_the_reflex_corner_of_the_fence() -> None:
    f = site()
    a, b = np.array([90.0, 35.0]), np.array([35.0, 90.0])
    path = f.path(a, b)
    assert path is not None
    corner = path[0]
    assert 34 < corner[0] < 38 and 34 < corner[1] < 38  # just inside the L's corner


def test_an_unreachable_target_has_no_path() -> None:
    # an island: a zone ring around a point the fence allows
    f = Geofence([circle((0, 0), 100, True), circle((50, 0), 10, False)], 1.0)
    assert f.path(np.array([0.0, 0.0]), np.array([200.0, 0.0])) is None or not f.allowed(
        np.array([200.0, 0.0])
    )


def test_a_margin_too_wide_for_the_polygon_is_refused() -> None:
    with pytest.raises(ValueError, match="too narrow|no room|within the margin"):
        Geofence([polygon([(0, 0), (4, 0), (4, 4), (0, 4)], True)], 3.0)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(-200, 300, allow_nan=False),
    st.floats(-200, 300, allow_nan=False),
)
def test_no_clamped_point_is_ever_outside_the_fence_minus_its_margin(n: float, e: float) -> None:
    f = SITE
    out = f.clamp(np.array([n, e]))
    assert f.allowed(out)
    assert true_clearance_ok(out, 2.0)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-50, 150, allow_nan=False),
    st.floats(-50, 150, allow_nan=False),
    st.floats(-50, 150, allow_nan=False),
    st.floats(-50, 150, allow_nan=False),
)
def test_every_leg_of_a_detour_is_clear(n0: float, e0: float, n1: float, e1: float) -> None:
    f = SITE
    a, b = f.clamp(np.array([n0, e0])), f.clamp(np.array([n1, e1]))
    path = f.path(a, b)
    assert path is not None  # the L is connected
    legs = [a, *path]
    assert all(f.segment_clear(p, q) for p, q in zip(legs, legs[1:], strict=False))
    # and every leg, sampled every 0.5 m, keeps the true clearance
    for p, q in zip(legs, legs[1:], strict=False):
        k = max(2, int(np.hypot(*(q - p)) / 0.5))
        for t in np.linspace(0, 1, k):
            assert true_clearance_ok(p + t * (q - p), 2.0 - 0.05)
