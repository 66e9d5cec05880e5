"""The common-mode sources' time model (models.CommonModeModel): the smoothed vehicle
position error and the persistent part of the detection error.

The smoothed model is checked against a fine-step simulation of the physical process
(the GPS error as a Gauss–Markov process, the published estimate following it through a
first-order lag), not against its own discretisation; the tracker is then checked on
truth drawn from the model it assumes, where its NEES must be consistent and the
white-noise treatment of the same data must not be.
"""

import math

import numpy as np
import pytest

from chasecam.msgs import Observation, ObservationSet
from chasecam.tracking import ConstantVelocity, MultiTargetTracker, TrackerConfig
from chasecam.tracking.models import CommonModeModel, common_mode_taus, consider_predict

TAUS = common_mode_taus(20.0, 2.0, 1e4)


def test_without_smoothing_or_persistent_detection_error_it_is_the_first_order_model():
    cm = CommonModeModel(TAUS)
    rng = np.random.default_rng(1)
    F = np.eye(6)
    F[:3, 3:] = 0.033 * np.eye(3)
    C = rng.normal(size=(3, 6, 7))
    L = rng.normal(size=(2, 3, 7))
    assert cm.m == 7
    assert cm.lift(L, np.zeros((2, 3, 3))) is L
    assert cm.lift(None, np.zeros((2, 3, 3))) is None
    np.testing.assert_array_equal(cm.predict(F, C, 0.033), consider_predict(F, C, TAUS, 0.033))


@pytest.mark.parametrize("dt", [0.0, 0.033, 0.5, 4.0, 60.0])
def test_the_smoothed_sources_stay_stationary_with_unit_covariance(dt):
    # u⁺ = Φ u + w with Cov u = I needs Cov w = I − Φ Φᵀ to be a covariance
    cm = CommonModeModel(TAUS, smoothing_s=0.46, detection_white_share=0.2, detection_tau_s=3.0)
    Phi = cm.transition(dt)
    assert Phi.shape == (cm.m, cm.m) == (13, 13)
    assert np.linalg.eigvalsh(np.eye(cm.m) - Phi @ Phi.T).min() > -1e-12
    # and Φ(a + b) = Φ(b) Φ(a): the exact discretisation of one continuous process
    np.testing.assert_allclose(cm.transition(dt + 0.25), cm.transition(0.25) @ Phi, atol=1e-12)


def test_the_smoothed_published_error_has_the_autocorrelation_of_a_lagged_gauss_markov_error():
    tau, tau_f, h = 20.0, 0.46, 0.01
    cm = CommonModeModel(common_mode_taus(tau, 2.0, 1e4), smoothing_s=tau_f)
    # fine-step simulation of g' = −g/τ + √(2/τ) w,  p' = (g − p)/τ_f, many runs at once
    rng = np.random.default_rng(7)
    runs = 4000
    g = rng.normal(size=runs)
    p = g * math.sqrt(tau / (tau + tau_f))  # near stationary; burn-in settles the rest
    for _ in range(int(3 * tau_f / h)):
        g += -g * h / tau + math.sqrt(2 * h / tau) * rng.normal(size=runs)
        p += (g - p) * h / tau_f
    lags = {0.1: None, 0.5: None, 2.0: None, 10.0: None}
    p0, t = p.copy(), 0.0
    for lag in lags:
        while t < lag - 1e-9:
            g += -g * h / tau + math.sqrt(2 * h / tau) * rng.normal(size=runs)
            p += (g - p) * h / tau_f
            t += h
        lags[lag] = float(np.mean(p0 * p) / np.mean(p0 * p0))
    # the model's: p̃ = r u₁ + s u₂, so E[p̃(t + Δ) p̃(t)] = w Φ(Δ) wᵀ
    L = np.zeros((1, 3, 7))
    L[0, 0, 0] = 1.0  # one unit of the first vehicle source, seen in north
    w = cm.lift(L, np.zeros((1, 3, 3)))[0, 0]
    assert w @ w == pytest.approx(1.0)
    for lag, emp in lags.items():
        model = float(w @ cm.transition(lag) @ w)
        assert model == pytest.approx(emp, abs=0.03), (lag, model, emp)
    # the first-order model's correlation drops faster at short lags (white increments)
    assert math.exp(-0.1 / tau) < lags[0.1]


def test_the_persistent_detection_error_factor_is_the_cholesky_factor_of_its_share():
    cm = CommonModeModel(TAUS, detection_white_share=0.25)
    rng = np.random.default_rng(3)
    L = rng.normal(0, 0.2, (4, 3, 7))
    A = rng.normal(0, 0.1, (4, 3, 2))
    R = L @ L.swapaxes(1, 2) + A @ A.swapaxes(1, 2)  # independent part rank 2, as on ground
    Lu = cm.lift(L, R)
    assert Lu.shape == (4, 3, 10)
    np.testing.assert_array_equal(Lu[:, :, :7], L)
    Ld = Lu[:, :, 7:]
    np.testing.assert_allclose(Ld @ Ld.swapaxes(1, 2), 0.75 * (A @ A.swapaxes(1, 2)), atol=1e-9)
    assert np.allclose(np.triu(Ld[0], 1), 0.0)  # lower-triangular: continuous in R
    assert cm.lift(None, R).shape == (4, 3, 10)  # no common part given: still carried


def _truth(rng, cm, runs, n, fps, L7, Rind, share):
    """Target states (runs, n, 6) from the CV model (σ_a 0.3 m/s²) and observations from
    the lifted sources u (exact transition, noise I − Φ Φᵀ) plus the white share of the
    pixel noise."""
    dt = 1.0 / fps
    Phi = cm.transition(dt)
    Qu = np.linalg.cholesky(np.eye(cm.m) - Phi @ Phi.T + 1e-12 * np.eye(cm.m))
    R = Rind + L7 @ L7.T
    Lu = cm.lift(L7[None], R[None])[0]
    ev, V = np.linalg.eigh(share * Rind)
    Wf = V * np.sqrt(np.clip(ev, 0, None))
    F, Q = ConstantVelocity(0.3).transition(dt)
    Lq = np.linalg.cholesky(Q)
    x = np.zeros((runs, 6))
    x[:, 3:5] = rng.normal(0, 1.0, (runs, 2))
    u = rng.normal(size=(runs, cm.m))
    xs, zs = [], []
    for k in range(n):
        if k:
            x = x @ F.T + rng.normal(size=(runs, 6)) @ Lq.T
            u = u @ Phi.T + rng.normal(size=(runs, cm.m)) @ Qu.T
        zs.append(x[:, :3] + u @ Lu.T + rng.normal(size=(runs, 3)) @ Wf.T)
        xs.append(x.copy())
    return np.stack(xs, 1), np.stack(zs, 1), R


@pytest.mark.parametrize("smoothing_s", [0.0, 0.46])
def test_a_tracker_told_the_detection_error_persists_is_consistent_and_one_told_white_is_not(
    smoothing_s,
):
    fps, n, runs = 30.0, 150, 40
    L7 = np.zeros((3, 7))
    L7[:, 0], L7[:, 1], L7[:, 2] = [0.3, 0, 0], [0, 0.3, 0], [-0.6, -0.1, 0]  # vehicle
    L7[:, 3], L7[:, 6] = [0.0, 0.05, 0.0], [0.0, 0.0, -0.05]  # yaw, target height
    Rind = np.diag([0.2, 0.08, 0.0])  # pixel noise on the ground plane (rank 2)
    share = 0.02
    kw = dict(
        accel_sigma_m_s2=0.3,
        vehicle_position_error_tau_s=20.0,
        camera_attitude_error_tau_s=2.0,
        vehicle_position_error_smoothing_s=smoothing_s,
        init_vel_sigma_m_s=1.0,
        init_vert_vel_sigma_m_s=0.01,  # the truth starts level (its later drift: Q)
    )
    right = TrackerConfig(**kw, detection_error_white_share=share, detection_error_tau_s=5.0)
    tr = MultiTargetTracker(right)
    xs, zs, R = _truth(np.random.default_rng(11), tr.common, runs, n, fps, L7, Rind, share)
    out = {}
    for name, cfg in (("right", right), ("white", TrackerConfig(**kw))):
        nv, npos = [], []
        for r in range(runs):
            trk = MultiTargetTracker(cfg)
            for k in range(n):
                t = k / fps
                o = Observation(t, zs[r, k], R, "camera", None, L7)
                ts = trk.step(ObservationSet(t, (o,)))
                if k >= 60 and k % 15 == 0:
                    (track,) = ts.tracks
                    e = track.state[3:5] - xs[r, k, 3:5]
                    nv.append(float(e @ np.linalg.solve(track.cov[3:5, 3:5], e)))
                    e = track.state[:2] - xs[r, k, :2]
                    npos.append(float(e @ np.linalg.solve(track.cov[:2, :2], e)))
        out[name] = float(np.mean(nv))
        out[name + "_pos"] = float(np.mean(npos))
    assert tr.tracks.C.shape[2] == (13 if smoothing_s else 10)
    assert 1.5 <= out["right"] <= 2.6, out  # horizontal velocity, ideal 2 (40 runs × 6)
    assert 1.4 <= out["right_pos"] <= 2.6, out  # horizontal position (slow errors: wider)
    # told white, the same data's persistent part is averaged away: over-confident
    assert out["white_pos"] > 1.4 * out["right_pos"] and out["white"] > out["right"], out
