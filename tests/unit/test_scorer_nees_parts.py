"""The scorer's NEES breakdown, on estimates whose errors are drawn from their own covariance."""

import math

import numpy as np

from chasecam.bench.scorer import Scorer
from chasecam.bus import Bus
from chasecam.msgs import Track
from chasecam.planning import ChaseConfig, EnvelopeConfig


def _scorer(cov, errors):
    s = Scorer(Bus(), ChaseConfig(), EnvelopeConfig(), 1.1, 0.0)
    state = np.array([10.0, -4.0, -1.1, 1.0, 0.5, 0.0])
    s._track = Track(5.0, 1, state, cov, "confirmed", True)
    for e in errors:
        truth = state - e
        s._score_track(5.0, truth[:3], truth[3:])
    return s


def test_an_honest_estimate_scores_each_marginal_at_its_dimension():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((6, 6))
    cov = A @ A.T + 0.1 * np.eye(6)
    errors = rng.multivariate_normal(np.zeros(6), cov, size=20000)
    p = _scorer(cov, errors).nees_parts()
    for k, dim in (
        ("pos_h", 2),
        ("pos_v", 1),
        ("vel_h", 2),
        ("vel_v", 1),
        ("pos", 3),
        ("all", 6),
        ("free", 5),
    ):
        assert abs(p[k] - dim) < 0.05 * dim, (k, p[k])
    assert abs(p["pos_in95"] - 0.95) < 0.01 and abs(p["all_in95"] - 0.95) < 0.01


def test_a_velocity_claimed_four_times_too_uncertain_shows_only_in_the_velocity_parts():
    rng = np.random.default_rng(4)
    cov = np.diag([0.3, 0.3, 0.01, 0.2, 0.2, 0.05])
    errors = rng.multivariate_normal(np.zeros(6), cov, size=20000)
    claimed = cov.copy()
    claimed[3:, 3:] *= 4.0
    p = _scorer(claimed, errors).nees_parts()
    assert (
        abs(p["pos"] - 3) < 0.15 and abs(p["vel_h"] - 0.5) < 0.05 and abs(p["vel_v"] - 0.25) < 0.03
    )


def test_no_samples_give_nan_parts():
    p = Scorer(Bus(), ChaseConfig(), EnvelopeConfig(), 1.1, 0.0).nees_parts()
    assert all(math.isnan(v) for v in p.values())
