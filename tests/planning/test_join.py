"""planning/join.py: a step in the targets flown at a bounded speed, a push let go as fast."""

from __future__ import annotations

import numpy as np
import pytest

from chasecam.planning.join import Join, StepBound


def _steps(bound: StepBound, targets, vels, dt=0.1, free=()):  # noqa: ANN001, ANN202
    out = []
    for k, (p, v) in enumerate(zip(targets, vels, strict=True)):
        sent, _ = bound.apply(np.asarray(p, float), np.asarray(v, float), k * dt, k in free)
        out.append(sent)
    return np.array(out)


def test_a_moving_target_is_never_held_back():
    # a car's vantage at 20 m/s, accelerating: carried by its own velocity, never bound
    t = np.arange(100) * 0.1
    pos = np.stack([20.0 * t + 0.5 * 3.0 * t**2, 5.0 * np.sin(0.3 * t), -12.0 + 0 * t], axis=1)
    vel = np.stack([20.0 + 3.0 * t, 1.5 * np.cos(0.3 * t), 0 * t], axis=1)
    b = StepBound(10.0)
    sent = _steps(b, pos, vel)
    assert b.bound == 0
    assert np.allclose(sent, pos)


def test_a_step_is_flown_at_the_bound_and_then_the_target_is_followed_exactly():
    # a walker's vantage at 1.5 m/s; at 2 s the target steps 9 m sideways (a restarted
    # companion's hold given up for the vantage)
    t = np.arange(80) * 0.1
    pos = np.stack([1.5 * t, 0 * t, -12.0 + 0 * t], axis=1)
    pos[t >= 2.0, 1] += 9.0
    vel = np.tile([1.5, 0.0, 0.0], (len(t), 1))
    b = StepBound(10.0)
    sent = _steps(b, pos, vel)
    step = np.linalg.norm(np.diff(sent[:, :2], axis=0), axis=1)
    # the target's own motion, and at most the bound's speed plus the target's beyond it
    assert step.max() <= 1.5 * 0.1 + (10.0 + 1.5) * 0.1 + 1e-9
    assert 7 <= b.bound <= 8  # 9 m at 10 + 1.5 m/s beyond the target: 1.15 m a step
    assert np.allclose(sent[-30:], pos[-30:])  # then on the target, not behind it
    assert np.all(sent[:, 2] == -12.0)  # the vertical is the flight controller's


def test_a_hold_is_sent_as_it_is_and_carried_on_from():
    b = StepBound(10.0)
    targets = [[0.0, 0.0, -12.0], [30.0, 0.0, -12.0], [30.2, 0.0, -12.0]]
    sent = _steps(b, targets, [[0, 0, 0]] * 3, free={1})
    assert np.allclose(sent[1], targets[1]) and np.allclose(sent[2], targets[2])


def test_a_gap_in_time_starts_afresh_and_nan_passes_through_to_the_planner():
    b = StepBound(10.0, max_gap_s=1.0)
    b.apply(np.array([0.0, 0.0, -12.0]), None, 0.0)
    far, moved = b.apply(np.array([50.0, 0.0, -12.0]), None, 5.0)
    assert far[0] == 50.0 and moved is None
    bad, _ = b.apply(np.array([np.nan, 0.0, -12.0]), None, 5.1)
    assert np.isnan(bad[0])  # the planner's non-finite check says so and holds
    with pytest.raises(ValueError, match="positive"):
        StepBound(0.0)


def test_an_offset_closes_at_its_speed_and_then_is_gone():
    j = Join(10.0)
    j.hold(np.array([6.0, 0.0, 0.0]), 0.0)
    assert np.allclose(j.current(0.3), [3.0, 0.0, 0.0])
    assert np.allclose(j.apply(np.array([1.0, 1.0, -12.0]), 0.4), [3.0, 1.0, -12.0])
    assert j.current(0.7) is None and not j.active
    with pytest.raises(ValueError):
        Join(float("nan"))
