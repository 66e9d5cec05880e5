"""Losses of the subject from the frame and the time to frame it again (bench/losses.py)."""

import math

import numpy as np
import pytest

from chasecam.bench.losses import find_losses, time_to_reacquire_s

FPS = 30.0


def frames(pattern: list[tuple[bool, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Frames at 30 fps from (framed, seconds) pieces."""
    f = np.concatenate([np.full(int(round(s * FPS)), v) for v, s in pattern])
    return np.arange(len(f)) / FPS, f


def test_a_loss_lasts_from_the_first_unframed_frame_to_the_first_framed_one_again():
    t, f = frames([(True, 2.0), (False, 1.5), (True, 2.0)])
    (loss,) = find_losses(t, f)
    assert loss.recovered
    assert loss.start_s == pytest.approx(2.0)
    assert loss.duration_s == pytest.approx(1.5)
    assert time_to_reacquire_s([loss]) == pytest.approx(1.5)


def test_a_flicker_shorter_than_the_minimum_is_no_loss_and_no_losses_give_nan():
    t, f = frames([(True, 2.0), (False, 0.2), (True, 2.0)])
    assert find_losses(t, f) == []
    assert math.isnan(time_to_reacquire_s([]))


def test_a_glimpse_between_two_canopies_does_not_end_the_loss():
    t, f = frames([(True, 1.0), (False, 1.0), (True, 0.1), (False, 1.0), (True, 1.0)])
    (loss,) = find_losses(t, f)
    assert loss.start_s == pytest.approx(1.0)
    assert loss.duration_s == pytest.approx(2.1)


def test_a_loss_the_run_ends_in_counts_up_to_the_end_and_the_longest_loss_is_the_value():
    t, f = frames([(True, 1.0), (False, 1.0), (True, 1.0), (False, 2.0)])
    first, last = find_losses(t, f, end_s=5.0)
    assert first.recovered and not last.recovered
    assert first.duration_s == pytest.approx(1.0) and last.duration_s == pytest.approx(2.0)
    assert time_to_reacquire_s([first, last]) == pytest.approx(2.0)


def test_lost_from_the_start_of_scoring_is_a_loss_from_the_first_frame():
    t, f = frames([(False, 3.0), (True, 1.0)])
    (loss,) = find_losses(t + 20.0, f)
    assert loss.start_s == pytest.approx(20.0) and loss.duration_s == pytest.approx(3.0)


def test_mismatched_shapes_are_refused():
    with pytest.raises(ValueError, match="equal 1-D shapes"):
        find_losses(np.arange(3.0), np.ones(4, bool))
