"""The tracker's compiled kernels compute what their numpy formulations compute."""

import numpy as np
import pytest
from scipy.stats import chi2

from chasecam.tracking import kernels
from chasecam.tracking.appearance import distance_matrix as hellinger_sq_matrix
from chasecam.tracking.kalman import consider_update_batch
from chasecam.tracking.models import CommonModeModel, common_mode_taus, make_model
from chasecam.uncertainty import pair_distances_3d

K = kernels.compiled()


def _spd(rng: np.random.Generator, n: int, k: int, scale: float = 1.0) -> np.ndarray:
    A = rng.normal(size=(n, k, k)) * scale
    return A @ A.swapaxes(1, 2) + 0.1 * np.eye(k)


def _descriptors(rng: np.random.Generator, n: int) -> np.ndarray:
    d = rng.random((n, 8))
    d /= d.sum(axis=1, keepdims=True)
    d[::3] = np.nan  # some without a descriptor
    return d


@pytest.mark.parametrize("bhattacharyya", [True, False])
def test_pair_costs_equal_the_numpy_distances_and_hellinger_terms_to_1e12(bhattacharyya):
    rng = np.random.default_rng(0)
    n, m = 9, 11
    x, z = rng.uniform(0, 4, (n, 6)), rng.uniform(0, 4, (m, 3))
    P, R = _spd(rng, n, 6, 0.5), _spd(rng, m, 3, 0.4)
    ta, oa = _descriptors(rng, n), _descriptors(rng, m)
    gate = float(chi2.ppf(0.999, 3))
    app_d = hellinger_sq_matrix(ta, oa)
    ti, oj, d2, cost, full = K.pair_costs(
        x, P, z, R, gate, bhattacharyya, app_d, 2.0, 0.6, False, True
    )
    all_t, all_o = np.divmod(np.arange(n * m), m)
    ref_d2, ref_b = pair_distances_3d(
        x[:, :3], P[:, :3, :3].copy(), z, R, all_t, all_o, bhattacharyya
    )
    h2 = hellinger_sq_matrix(ta, oa)[all_t, all_o]
    ok = (ref_d2 <= gate) & (h2 <= 0.6)
    assert 0 < ok.sum() < n * m  # the gate decides something here
    np.testing.assert_array_equal(ti, all_t[ok])
    np.testing.assert_array_equal(oj, all_o[ok])
    np.testing.assert_allclose(d2, ref_d2[ok], rtol=1e-12)
    ref_cost = (ref_b if bhattacharyya else ref_d2) + 2.0 * h2
    np.testing.assert_allclose(cost, ref_cost[ok], rtol=1e-12, atol=1e-12)
    dense = np.full((n, m), kernels.BIG_COST)
    dense[ti, oj] = cost
    np.testing.assert_array_equal(full, dense)
    # the trace pre-gate drops no pair that passes the exact gate
    pre = K.pair_costs(x, P, z, R, gate, bhattacharyya, app_d, 2.0, 0.6, True, False)
    np.testing.assert_array_equal(pre[0], ti)
    np.testing.assert_array_equal(pre[3], cost)
    assert pre[4].shape == (0, 0)


def test_a_pair_whose_summed_covariance_is_singular_never_passes_the_gate():
    x, z = np.zeros((1, 6)), np.zeros((1, 3))
    P, R = np.zeros((1, 6, 6)), np.zeros((1, 3, 3))
    no = np.zeros((0, 0))
    assert len(K.pair_costs(x, P, z, R, 1e9, True, no, 0.0, 1.0, False, False)[0]) == 0


def _pd_reference(z, R, L):
    """The input check written with numpy: finite, symmetric to 1e-9, Sylvester's minors."""
    ok = []
    for zj, Rj, Lj in zip(z, R, L, strict=True):
        if not (np.isfinite(zj).all() and np.isfinite(Rj).all() and np.isfinite(Lj).all()):
            ok.append(False)
            continue
        sym = np.abs(np.tril(Rj, -1) - np.triu(Rj, 1).T).sum() <= 1e-9 * np.abs(Rj).max()
        s = abs(np.trace(Rj)) + 1e-300
        minors = [Rj[0, 0], np.linalg.det(Rj[:2, :2]), np.linalg.det(Rj)]
        ok.append(bool(sym and all(mi > 1e-12 * s ** (i + 1) for i, mi in enumerate(minors))))
    return np.array(ok)


def test_the_input_check_refuses_what_the_numpy_criterion_refuses_and_symmetrises():
    rng = np.random.default_rng(1)
    R = _spd(rng, 12, 3)
    R[1, 0, 1] += 1e-3  # asymmetric
    R[2] = np.diag([1.0, 1.0, 0.0])  # singular
    R[3, 2, 2] = np.nan
    R[4] = -R[4]
    R[5, 1, 0] += 1e-14  # round-off asymmetry: accepted, made symmetric
    z = rng.normal(size=(12, 3))
    z[6, 1] = np.inf
    L = rng.normal(size=(12, 3, 7))
    L[7, 2, 3] = np.nan
    out = np.empty_like(R)
    ok, bad = K.check_observations(z, R, L, True, out)
    np.testing.assert_array_equal(ok, _pd_reference(z, R, L))
    assert bad == 6 and ok[5] and ok[0]
    np.testing.assert_array_equal(out[ok], 0.5 * (R + R.swapaxes(1, 2))[ok])
    ok_no_l, _ = K.check_observations(z, R, np.zeros((0, 3, 0)), False, out)
    assert ok_no_l[7] and not ok_no_l[6]


@pytest.mark.parametrize("name", ["cv", "ca"])
def test_the_compiled_prediction_equals_the_models_numpy_prediction_to_1e12(name):
    rng = np.random.default_rng(2)
    model = make_model(name, 2.0)
    d = model.dim
    x, P = rng.normal(size=(5, d)), _spd(rng, 5, d)
    want_x, want_P = model.predict(x, P, 0.1)
    F, Q = model.transition(0.1)
    K.predict(x, P, F, Q)
    np.testing.assert_allclose(x, want_x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(P, want_P, rtol=1e-12, atol=1e-12)
    assert (P == P.swapaxes(1, 2)).all()


@pytest.mark.parametrize("smoothing_s, white", [(0.0, 1.0), (0.46, 1.0), (0.46, 0.5)])
def test_the_compiled_cross_covariance_prediction_equals_the_common_mode_model(smoothing_s, white):
    rng = np.random.default_rng(3)
    cm = CommonModeModel(common_mode_taus(30.0, 3.0, 1e4), smoothing_s, white, 5.0)
    F = make_model("cv", 1.0).transition(0.05)[0]
    C = rng.normal(size=(4, 6, cm.m))
    want = cm.predict(F, C, 0.05)
    K.predict_cross(C, F, cm.phi(0.05))
    np.testing.assert_allclose(C, want, rtol=1e-12, atol=1e-14)


def test_the_in_place_update_of_some_rows_is_the_batched_update_of_those_rows():
    rng = np.random.default_rng(4)
    x, P, C = rng.normal(size=(5, 6)), _spd(rng, 5, 6), rng.normal(size=(5, 6, 7)) * 0.1
    z, L = rng.normal(size=(4, 3)), rng.normal(size=(4, 3, 7)) * 0.2
    R = _spd(rng, 4, 3) + L @ L.swapaxes(1, 2)
    rows, obs = np.array([3, 0]), np.array([1, 2])
    want = consider_update_batch(x[rows], P[rows], C[rows], z[obs], R[obs], L[obs])
    before = x.copy(), P.copy(), C.copy()
    K.update_rows(x, P, C, rows, obs, z, R, L, True, kernels.FLOOR_M2)
    for got, w, b in zip((x, P, C), want, before, strict=True):
        np.testing.assert_array_equal(got[rows], w)  # the same kernel: the same numbers
        untouched = np.setdiff1d(np.arange(5), rows)
        np.testing.assert_array_equal(got[untouched], b[untouched])


def test_bookkeeping_equals_the_numpy_m_of_n_and_deletion_rules():
    rng = np.random.default_rng(5)
    n = 40
    hit = rng.random(n) < 0.6
    hist = rng.integers(0, 32, n).astype(np.uint64)
    steps = rng.integers(0, 8, n).astype(np.int64)
    confirmed = rng.random(n) < 0.5
    last = rng.uniform(5.0, 10.0, n)
    ids = np.arange(1, n + 1, dtype=np.int64)
    x, P = rng.normal(size=(n, 6)), _spd(rng, n, 6, 1.2)
    P[3, 1, 1] = np.nan
    x[4, 5] = np.inf
    mask, max_var, t = np.uint64(31), 9.0, 10.0
    # numpy: the rules as the tracker states them
    h = ((hist << np.uint64(1)) | hit) & mask
    s = steps + 1
    conf = confirmed | (np.bitwise_count(h) >= 3)
    limit = np.where(ids == 7, 12.0, 3.0)
    pos_var = np.stack([P[:, i, i] for i in range(3)], axis=1)
    broken = ~(np.isfinite(x).all(axis=1) & np.isfinite(P).all(axis=(1, 2)))
    dead = (t - last > limit) | ~(pos_var.max(axis=1) <= max_var) | (~conf & (s >= 5)) | broken
    rows, n_broken = K.bookkeep(
        hit, hist, steps, confirmed, last, ids, x, P, t, 7, 3.0, 12.0, max_var, mask, 3, 5
    )
    np.testing.assert_array_equal(hist, h)
    np.testing.assert_array_equal(steps, s)
    np.testing.assert_array_equal(confirmed, conf)
    np.testing.assert_array_equal(rows, np.flatnonzero(~dead))
    assert n_broken == 2 and 0 < len(rows) < n


def test_tentative_merges_unclaimed_observations_and_births_equal_their_numpy_forms():
    rng = np.random.default_rng(6)
    n = 12
    x, P = rng.uniform(0, 3, (n, 6)), _spd(rng, n, 6, 0.3)
    confirmed, updated = rng.random(n) < 0.5, rng.random(n) < 0.8
    steps = rng.integers(0, 4, n).astype(np.int64)
    young = np.flatnonzero(~confirmed & updated & (steps > 1))
    old = np.flatnonzero(confirmed & updated)
    diff = x[young, None, :3] - x[None, old, :3]
    S = P[young, None, :3, :3] + P[None, old, :3, :3]
    d2 = np.einsum("yoi,yoi->yo", diff, np.linalg.solve(S, diff[..., None])[..., 0])
    best = np.argmin(d2, axis=1)
    close = d2[np.arange(len(young)), best] <= 2.37
    got_y, got_o = K.merge_pairs(x, P, confirmed, updated, steps, 2.37)
    np.testing.assert_array_equal(got_y, young[close])
    np.testing.assert_array_equal(got_o, old[best[close]])
    assert len(got_y)

    m = 9
    obs_idx = np.array([0, 4])
    pair_t, pair_o = rng.integers(0, n, 15), rng.integers(0, m, 15)
    pair_d2 = rng.uniform(0, 4, 15)
    free = np.ones(m, dtype=bool)
    free[obs_idx] = False
    free[pair_o[confirmed[pair_t] & (pair_d2 <= 1.5)]] = False
    got = K.unclaimed(m, obs_idx, pair_t, pair_o, pair_d2, confirmed, 1.5)
    np.testing.assert_array_equal(got, np.flatnonzero(free))

    z, R, L = rng.normal(size=(m, 3)), _spd(rng, m, 3), rng.normal(size=(m, 3, 7))
    cov0 = np.diag(np.arange(1.0, 7.0))
    bx, bP, bC = K.birth_rows(z, R, L, True, got, cov0, 7)
    np.testing.assert_array_equal(bx[:, :3], z[got])
    assert not bx[:, 3:].any()
    np.testing.assert_array_equal(bP[:, :3, :3], R[got])
    np.testing.assert_array_equal(bP[:, 3:, 3:], np.broadcast_to(cov0[3:, 3:], (len(got), 3, 3)))
    assert not bP[:, :3, 3:].any()
    np.testing.assert_array_equal(bC[:, :3], -L[got])
    assert not bC[:, 3:].any()


def test_merged_blobs_are_the_numpy_selection_of_pairs():
    rng = np.random.default_rng(7)
    n, m = 10, 8
    x, z = rng.uniform(0, 4, (n, 6)), rng.uniform(0, 4, (m, 3))
    track_idx, obs_idx = np.array([0, 2, 5, 7]), np.array([3, 1, 0, 6])
    hit = np.zeros(n, dtype=bool)
    hit[track_idx] = True
    confirmed = rng.random(n) < 0.7
    pair_t, pair_o = rng.integers(0, n, 30), rng.integers(0, m, 30)
    owner = np.full(m, -1)
    owner[obs_idx] = track_idx
    own = owner[pair_o]
    sel = (own >= 0) & ~hit[pair_t] & confirmed[pair_t]
    sel[sel] &= confirmed[own[sel]]
    sel &= np.hypot(*(x[pair_t, :2] - z[pair_o, :2]).T) <= 2.0
    got = K.merged_blobs(pair_t, pair_o, track_idx, obs_idx, hit, confirmed, x, z, 2.0)
    for g, w in zip(got, (own[sel], pair_t[sel], pair_o[sel]), strict=True):
        np.testing.assert_array_equal(g, w)
    assert len(got[0])
