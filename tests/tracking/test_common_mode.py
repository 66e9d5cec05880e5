"""Observations whose errors are shared from frame to frame: the consider (Schmidt) filter.

Truth is simulated from the model the filter assumes (constant-velocity targets, the
common-mode sources as unit Gauss–Markov processes mapped by the localiser's own factor L,
pixel noise independent per frame), so an honest filter's NEES averages to the state
dimension; fusing the same data as independent must fail that check.
"""

import math

import numpy as np
import pytest

from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.localisation import CameraPose, GroundConfig, GroundLocaliser
from chasecam.msgs import Detection, Observation, ObservationSet
from chasecam.msgs.core import COMMON_SOURCES
from chasecam.planning import framing
from chasecam.tracking import ConstantVelocity, MultiTargetTracker, TrackerConfig
from chasecam.tracking.fuse import ci_fuse_consider
from chasecam.tracking.kalman import consider_update_batch, kalman_update_batch
from chasecam.tracking.models import common_mode_taus, consider_predict, initial_cov

CAM = PinholeCamera.from_hfov(640, 480, 70.0)
FPS = 30.0
TAUS = common_mode_taus(20.0, 2.0, 1e4)
CFG = TrackerConfig(
    accel_sigma_m_s2=0.5,
    vehicle_position_error_tau_s=20.0,
    camera_attitude_error_tau_s=2.0,
    target_height_error_tau_s=1e4,
)


def _geometry(n_frames):
    """Per-frame (L (3, m), independent covariance (3, 3), pixel Jacobian) of a walker at
    1.5 m/s seen from a drone 12 m up and 16 m behind, from the real localiser."""
    loc = GroundLocaliser(CAM, GroundConfig(target_height_sigma_m=0.15))
    Ls, Rind, Rtot = [], [], []
    for k in range(n_frames):
        p = np.array([1.5 * k / FPS, 0.3 * k / FPS, -1.15])
        cam = p + np.array([-16.0, 2.0, -10.85])
        yaw, pitch = framing(cam, p)
        px, _ = CAM.project((R_NC_from_gimbal(yaw, pitch, 0.0).T @ (p - cam))[None])
        pose = CameraPose(
            0.0, cam, np.diag([0.09, 0.09, 0.2]), yaw, pitch, 0.0, *[math.radians(0.5)] * 3
        )
        det = Detection(0.0, 0, px[0], np.eye(2), np.zeros(4), 1.0, "sim")
        (o,), _ = loc.localise((det,), pose)
        L = o.common_ned_m
        Ls.append(L)
        Rtot.append(o.cov_ned_m2)
        Rind.append(o.cov_ned_m2 - L @ L.T)
    return np.array(Ls), np.array(Rind), np.array(Rtot)


def _simulate(rng, runs, n_frames, Ls, Rind, model, init_vel_sigma):
    """Truth states (runs, n, 6) and measurements (runs, n, 3) from the assumed model."""
    dt = 1.0 / FPS
    F, Q = model.transition(dt)
    a = np.exp(-dt / TAUS)
    m = len(TAUS)
    x = np.zeros((runs, 6))
    x[:, 3:] = rng.normal(0, 1, (runs, 3)) * init_vel_sigma
    beta = rng.normal(size=(runs, m))  # stationary unit sources
    Lq = np.linalg.cholesky(Q + 1e-15 * np.eye(6))
    w_ind = []
    for R in Rind:  # a factor of the (rank-deficient) independent part
        ev, V = np.linalg.eigh(R)
        w_ind.append(V * np.sqrt(np.clip(ev, 0, None)))
    xs, zs = [], []
    for k in range(n_frames):
        if k:
            x = x @ F.T + rng.normal(size=(runs, 6)) @ Lq.T
            beta = a * beta + np.sqrt(1 - a * a) * rng.normal(size=(runs, m))
        z = x[:, :3] + beta @ Ls[k].T + rng.normal(size=(runs, 3)) @ w_ind[k].T
        xs.append(x.copy())
        zs.append(z)
    return np.stack(xs, 1), np.stack(zs, 1)


def _nees(e, P):
    return np.einsum("ki,ki->k", e, np.linalg.solve(P, e[..., None])[..., 0])


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(5)
    n = 120  # 4 s at 30 fps
    Ls, Rind, Rtot = _geometry(n)
    model = ConstantVelocity(CFG.accel_sigma_m_s2)
    vel0 = np.array([CFG.init_vel_sigma_m_s] * 2 + [CFG.init_vert_vel_sigma_m_s])
    xs, zs = _simulate(rng, 600, n, Ls, Rind, model, vel0)
    return Ls, Rtot, model, xs, zs


def _run_batched(data, consider):
    """The tracker's own predict/update functions, batched over independent runs."""
    Ls, Rtot, model, xs, zs = data
    runs, n = zs.shape[:2]
    dt = 1.0 / FPS
    F = model.transition(dt)[0]
    x = np.zeros((runs, 6))
    x[:, :3] = zs[:, 0]
    P = np.broadcast_to(
        initial_cov(6, Rtot[0], CFG.init_vel_sigma_m_s, CFG.init_vert_vel_sigma_m_s), (runs, 6, 6)
    ).copy()
    C = np.zeros((runs, 6, len(COMMON_SOURCES)))
    C[:, :3] = -Ls[0]
    n3, n6 = [], []
    for k in range(1, n):
        x, P = model.predict(x, P, dt)
        C = consider_predict(F, C, TAUS, dt)
        Rk = np.broadcast_to(Rtot[k], (runs, 3, 3))
        if consider:
            x, P, C = consider_update_batch(
                x, P, C, zs[:, k], Rk, np.broadcast_to(Ls[k], (runs, *Ls[k].shape))
            )
        else:
            x, P = kalman_update_batch(x, P, zs[:, k], Rk)
        if k % 30 == 29:
            e = x - xs[:, k]
            n3.append(_nees(e[:, :3], P[:, :3, :3]))
            n6.append(_nees(e, P))
    return np.concatenate(n3), np.concatenate(n6)


def test_the_localiser_splits_its_covariance_into_pixel_noise_and_common_sources():
    Ls, Rind, Rtot = _geometry(3)
    assert Ls.shape == (3, 3, len(COMMON_SOURCES))
    for L, Ri in zip(Ls, Rind, strict=True):
        ev = np.linalg.eigvalsh(Ri)
        assert ev.min() > -1e-9  # the independent part is a covariance (rank 2: pixels)
        assert np.abs(L[:, :3]).max() > 0.1 and np.abs(L[:, 3:6]).max() > 0.05


def test_the_common_factor_is_the_observation_error_caused_by_each_pose_error():
    # Perturb one common source by one sigma at a time: the observation moves by L's column.
    loc = GroundLocaliser(CAM, GroundConfig(target_height_sigma_m=0.15))
    cam, p = np.array([-16.0, 2.0, -12.0]), np.array([0.0, 0.0, -1.15])
    yaw, pitch = framing(cam, p)
    px, _ = CAM.project((R_NC_from_gimbal(yaw, pitch, 0.0).T @ (p - cam))[None])
    det = Detection(0.0, 0, px[0], np.eye(2), np.zeros(4), 1.0, "sim")
    s = math.radians(0.5)
    cov = np.diag([0.09, 0.04, 0.2])

    def obs(dpos=(0, 0, 0), dang=(0, 0, 0), cfg=None):
        pose = CameraPose(
            0.0, cam + np.array(dpos), cov, yaw + dang[0], pitch + dang[1], dang[2], s, s, s
        )
        return (cfg and GroundLocaliser(CAM, cfg) or loc).localise((det,), pose)[0][0]

    o = obs()
    L = o.common_ned_m
    sd = np.sqrt(np.diag(cov))
    for j in range(3):
        d = np.zeros(3)
        d[j] = sd[j]
        np.testing.assert_allclose(obs(dpos=d).pos_ned_m - o.pos_ned_m, L[:, j], atol=2e-3)
    for j in range(3):
        d = np.zeros(3)
        d[j] = s
        np.testing.assert_allclose(obs(dang=d).pos_ned_m - o.pos_ned_m, L[:, 3 + j], atol=5e-3)
    higher = GroundConfig(target_height_m=1.15 + 0.15, target_height_sigma_m=0.15)
    np.testing.assert_allclose(obs(cfg=higher).pos_ned_m - o.pos_ned_m, L[:, 6], atol=5e-3)


def test_configured_attitude_and_gimbal_specs_replace_the_reported_sigmas():
    loc = GroundLocaliser(CAM, GroundConfig(attitude_sigma_deg=0.2, gimbal_sigma_deg=0.1))
    cam = np.array([-16.0, 2.0, -12.0])
    yaw, pitch = framing(cam, np.array([0.0, 0.0, -1.15]))
    big = math.radians(1.0)
    pose = CameraPose(0.0, cam, np.eye(3) * 0.09, yaw, pitch, 0.0, big, big, big)
    det = Detection(0.0, 0, np.array([320.0, 240.0]), np.eye(2), np.zeros(4), 1.0, "sim")
    (o,), _ = loc.localise((det,), pose)
    (o1,), _ = GroundLocaliser(CAM).localise((det,), pose)
    np.testing.assert_allclose(o.common_ned_m[:, 3], o1.common_ned_m[:, 3] * 0.2, rtol=1e-6)
    np.testing.assert_allclose(o.common_ned_m[:, 4:6], o1.common_ned_m[:, 4:6] * 0.1, rtol=1e-6)


def test_the_consider_filter_is_nees_consistent_where_independent_fusion_is_not(data):
    n3, n6 = _run_batched(data, consider=True)
    assert 2.7 <= n3.mean() <= 3.3, n3.mean()
    assert 5.4 <= n6.mean() <= 6.6, n6.mean()
    # the χ²₃ 95 % bound holds for about 95 % of samples
    assert 0.92 <= np.mean(n3 < 7.81) <= 0.98
    b3, b6 = _run_batched(data, consider=False)
    assert b3.mean() > 2.5 * n3.mean() and b6.mean() > 2.0 * n6.mean()


def test_without_common_mode_the_consider_update_is_the_kalman_update():
    rng = np.random.default_rng(2)
    K, m = 5, len(COMMON_SOURCES)
    A = rng.normal(size=(K, 6, 6))
    P = A @ np.swapaxes(A, 1, 2) + np.eye(6)
    B = rng.normal(size=(K, 3, 3))
    R = B @ np.swapaxes(B, 1, 2) + np.eye(3)
    x, z = rng.normal(size=(K, 6)), rng.normal(size=(K, 3))
    x1, P1, C1 = consider_update_batch(x, P, np.zeros((K, 6, m)), z, R, np.zeros((K, 3, m)))
    x2, P2 = kalman_update_batch(x, P, z, R)
    # equal up to the 1e-6 m² floor on the bias-blind innovation covariance
    np.testing.assert_allclose(x1, x2, atol=1e-5)
    np.testing.assert_allclose(P1, P2, atol=1e-5)
    assert not C1.any()


def test_the_tracker_carries_the_common_mode_through_birth_and_update(data):
    Ls, Rtot, _, xs, zs = data
    out = {}
    for cm in (True, False):
        cfg = TrackerConfig(**{**CFG.__dict__, "common_mode": cm})
        n3 = []
        for r in range(30):
            trk = MultiTargetTracker(cfg)
            for k in range(90):
                t = k / FPS
                o = Observation(t, zs[r, k], Rtot[k], "camera", None, Ls[k])
                ts = trk.step(ObservationSet(t, (o,)))
            (track,) = ts.tracks
            e = track.state[:3] - xs[r, 89, :3]
            n3.append(float(e @ np.linalg.solve(track.cov[:3, :3], e)))
        out[cm] = np.mean(n3)
    assert 2.0 <= out[True] <= 4.2, out  # 30 runs: the mean's σ is about 0.45
    assert out[False] > 4.0 * out[True], out


def test_merging_two_tracks_keeps_their_common_mode_cross_covariance_consistent():
    rng = np.random.default_rng(4)
    m = len(COMMON_SOURCES)
    # two estimates of one state whose errors share the sources β (and more):
    # e_i = G_i β + u_i, so C_i = G_i and P_i = G_i G_iᵀ + U_i
    G1, G2 = rng.normal(0, 0.3, (6, m)), rng.normal(0, 0.3, (6, m))
    U1, U2 = np.eye(6) * 0.2, np.eye(6) * 0.5
    P1, P2 = G1 @ G1.T + U1, G2 @ G2.T + U2
    x, P, C = ci_fuse_consider(np.zeros(6), P1, G1, np.ones(6), P2, G2)
    assert np.linalg.eigvalsh(np.block([[P, C], [C.T, np.eye(m)]])).min() > -1e-9
    # the fused error's cross-covariance, by sampling
    n = 20000
    beta = rng.normal(size=(n, m))
    e1 = beta @ G1.T + rng.normal(size=(n, 6)) @ np.sqrt(U1)
    e2 = beta @ G2.T + rng.normal(size=(n, 6)) @ np.sqrt(U2)
    W1 = np.linalg.solve(P, np.eye(6))  # recover ω from A = ω A₁ + (1 − ω) A₂
    A1, A2 = np.linalg.inv(P1), np.linalg.inv(P2)
    w = float(np.sum((W1 - A2) * (A1 - A2)) / np.sum((A1 - A2) ** 2))
    e = (e1 @ (w * A1).T + e2 @ ((1 - w) * A2).T) @ P.T
    np.testing.assert_allclose(e.T @ beta / n, C, atol=0.03)


def _degenerate_case(rng, d=6, m=7):
    """A track and an observation whose bias-free parts both vanish along a camera ray's
    direction v (only the common-mode height constrains it), as after many updates from
    one side, with the track's bias-free velocity error slightly coupled to that position
    error (P − C Cᵀ a hair outside the covariances, as merges and floors leave it): the
    bias-blind gain's S is floor-small along v, and its velocity rows amplify."""
    v = rng.normal(size=3)
    v /= np.linalg.norm(v)
    B = rng.normal(size=(d, d - 1))
    B[:3] -= np.outer(v, v @ B[:3])  # no position error along v
    Pf = B @ B.T * 0.2
    u = rng.normal(size=3)
    eps = 1e-3
    Pf[:3, 3:] += eps * np.outer(v, u)
    Pf[3:, :3] += eps * np.outer(u, v)
    Cx = rng.normal(0.0, 1.0, (d, m))
    Lz = rng.normal(0.0, 1.0, (3, m))
    W = rng.normal(size=(3, 2))
    W -= np.outer(v, v @ W)  # the pixel noise: none along the ray
    return Pf + Cx @ Cx.T, Cx, Lz @ Lz.T + W @ W.T * 0.1, Lz


def _bias_blind_trace(P, C, R, L):
    """trace P⁺ after the update with the bias-blind gain alone (no fallback)."""
    d = P.shape[0]
    H = np.zeros((3, d))
    H[:, :3] = np.eye(3)
    S = H @ (P - C @ C.T) @ H.T + R - L @ L.T + 1e-6 * np.eye(3)
    K = (P - C @ C.T) @ H.T @ np.linalg.inv(S)
    A = (np.eye(d) - K @ H) @ P
    V = (np.eye(d) - K @ H) @ C @ L.T
    Pn = A - (A @ H.T + V - K @ R) @ K.T - K @ V.T
    return float(np.trace(Pn))


def test_an_update_never_leaves_the_track_less_certain_where_both_errors_vanish_on_a_ray():
    """ski-crossing seed 4: the bias-blind gain took a subject's track from σ 3.5 m to
    22.8 m in one update (then deleted); the plain gain is taken where it would."""
    rng = np.random.default_rng(11)
    blew = 0
    for _ in range(200):
        P, C, R, L = _degenerate_case(rng)
        x = np.zeros((1, 6))
        z = rng.normal(0.0, 1.0, (1, 3))
        _, P1, _ = consider_update_batch(x, P[None], C[None], z, R[None], L[None])
        before = np.trace(P)
        assert np.trace(P1[0]) <= before * (1 + 1e-9)
        assert np.trace(P1[0, :3, :3]) <= np.trace(P[:3, :3]) * (1 + 1e-9)
        assert np.all(np.linalg.eigvalsh(P1[0]) > -1e-9)
        blew += _bias_blind_trace(P, C, R, L) > 2.0 * before
    assert blew == 200  # each is a case where the bias-blind gain alone amplifies
