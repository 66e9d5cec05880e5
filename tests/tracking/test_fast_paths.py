"""The small-N fast paths of the tracker compute what the batched forms compute."""

import numpy as np

from chasecam.tracking import MultiTargetTracker, association
from chasecam.tracking.association import associate
from chasecam.tracking.kalman import consider_update_batch, floored_update_batch
from chasecam.tracking.models import consider_predict, make_model


def _problem(rng: np.random.Generator, d: int, c_scale: float):  # type: ignore[no-untyped-def]
    m = 7
    A = rng.normal(size=(2, d, d))
    P = A @ A.swapaxes(1, 2) + np.eye(d)
    C = rng.normal(size=(2, d, m)) * c_scale
    L = rng.normal(size=(2, 3, m)) * 0.2
    B = rng.normal(size=(2, 3, 3))
    R = B @ B.swapaxes(1, 2) + L @ L.swapaxes(1, 2) + 0.1 * np.eye(3)
    return rng.normal(size=(2, d)), P, C, rng.normal(size=(2, 3)), R, L


def test_one_track_consider_update_equals_the_batched_rows() -> None:
    rng = np.random.default_rng(3)
    for d in (6, 9):
        for c_scale in (0.1, 3.0):  # 3.0: P − C Cᵀ indefinite, the plain-gain fallback
            x, P, C, z, R, L = _problem(rng, d, c_scale)
            both = consider_update_batch(x, P, C, z, R, L)  # 2 rows: the batched form
            one = consider_update_batch(x[:1], P[:1], C[:1], z[:1], R[:1], L[:1])
            for b, o in zip(both, one, strict=True):
                assert o.shape == b[:1].shape
                np.testing.assert_allclose(o, b[:1], rtol=1e-12, atol=1e-12)


def test_one_track_predictions_equal_the_batched_rows() -> None:
    rng = np.random.default_rng(4)
    taus_s = np.arange(1.0, 8.0)
    for name in ("cv", "ca"):
        model = make_model(name, 3.0)
        d = model.dim
        A = rng.normal(size=(2, d, d))
        P = A @ A.swapaxes(1, 2)
        x, C = rng.normal(size=(2, d)), rng.normal(size=(2, d, 7))
        x2, P2 = model.predict(x, P, 0.0333)
        x1, P1 = model.predict(x[:1], P[:1], 0.0333)
        np.testing.assert_allclose(x1, x2[:1], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(P1, P2[:1], rtol=1e-12, atol=1e-12)
        F = model.transition(0.0333)[0]
        C2 = consider_predict(F, C, taus_s, 0.0333)
        np.testing.assert_allclose(consider_predict(F, C[:1], taus_s, 0.0333), C2[:1], atol=1e-12)


def _joseph_reference(x, P, C, z, R, L):  # type: ignore[no-untyped-def]
    """The consider update written out with full matrices, (I − K H) and all: the
    equations of :func:`consider_update_batch`'s docstring, one track at a time."""
    d = x.shape[1]
    H = np.hstack([np.eye(3), np.zeros((3, d - 3))])
    out = []
    for k in range(len(x)):
        Pf = P[k] - C[k] @ C[k].T
        S = H @ Pf @ H.T + R[k] - L[k] @ L[k].T + 1e-6 * np.eye(3)
        PfHt = Pf @ H.T
        if np.linalg.eigvalsh(0.5 * (S + S.T)).min() <= 0:  # the plain-gain fallback
            PfHt, S = P[k] @ H.T, H @ P[k] @ H.T + R[k]
        K = PfHt @ np.linalg.inv(0.5 * (S + S.T))
        IKH = np.eye(d) - K @ H
        X = IKH @ C[k] @ L[k].T @ K.T
        Pn = IKH @ P[k] @ IKH.T - X - X.T + K @ R[k] @ K.T
        out.append((x[k] + K @ (z[k] - H @ x[k]), 0.5 * (Pn + Pn.T), IKH @ C[k] - K @ L[k]))
    return tuple(np.array(v) for v in zip(*out, strict=True))


def test_the_batched_consider_update_equals_the_written_out_joseph_form() -> None:
    rng = np.random.default_rng(5)
    for d in (6, 9):
        for c_scale in (0.0, 0.1, 3.0):
            for _ in range(5):
                x, P, C, z, R, L = _problem(rng, d, c_scale)
                x, P, C, z, R, L = (np.concatenate([a, a[::-1] * 0.7]) for a in (x, P, C, z, R, L))
                got = consider_update_batch(x, P, C, z, R, L)
                want = _joseph_reference(x, P, C, z, R, L)
                for g, w in zip(got, want, strict=True):
                    np.testing.assert_allclose(g, w, rtol=1e-10, atol=1e-10)


def test_the_floored_update_is_the_consider_update_without_common_mode() -> None:
    rng = np.random.default_rng(6)
    for d in (6, 9):
        for k in (1, 2, 7):
            x, P, C, z, R, _ = _problem(rng, d, 0.0)
            x, P, z, R = (np.repeat(a, 4, axis=0)[:k] for a in (x, P, z, R))
            R = 0.5 * (R + R.swapaxes(1, 2))
            zeros_c, zeros_l = np.zeros((k, d, 7)), np.zeros((k, 3, 7))
            want = consider_update_batch(x, P, zeros_c, z, R, zeros_l)
            got = floored_update_batch(x, P, z, R)
            assert not want[2].any()
            for g, w in zip(got, want[:2], strict=True):
                np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12)


def _crowd(rng: np.random.Generator, n_steps: int):  # type: ignore[no-untyped-def]
    """Ten walkers 3 m apart (so gates overlap and assignment has real choices), seen
    with 0.3 m noise, p_detect 0.9, two false observations a step."""
    start = np.column_stack([np.arange(10) % 4 * 3.0, np.arange(10) // 4 * 3.0, np.zeros(10)])
    vel = np.column_stack([rng.normal(0, 1, (10, 2)), np.zeros(10)])
    for k in range(n_steps):
        t = 0.1 * k
        seen = rng.random(10) < 0.9
        z = (start + vel * t)[seen] + rng.normal(0, 0.3, (int(seen.sum()), 3))
        z = np.vstack([z, np.column_stack([rng.uniform(-3, 12, (2, 2)), np.zeros(2)])])
        yield t, z[rng.permutation(len(z))]


def test_the_tracker_skipping_zero_common_mode_terms_gives_the_general_paths_numbers() -> None:
    rng = np.random.default_rng(8)
    steps = list(_crowd(rng, 80))
    fast, general = MultiTargetTracker(), MultiTargetTracker()
    for t, z in steps:
        R = np.broadcast_to(np.eye(3) * 0.09, (len(z), 3, 3))
        fast.step_arrays(t, z, R)  # no common-mode factors: C terms skipped
        general.step_arrays(t, z, R, common_m=np.zeros((len(z), 3, 7)))  # all-zero L given
        assert fast.c_zero and not general.c_zero
        np.testing.assert_array_equal(fast.tracks.ids, general.tracks.ids)
        np.testing.assert_allclose(fast.tracks.x, general.tracks.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fast.tracks.P, general.tracks.P, rtol=1e-12, atol=1e-12)
        assert not fast.tracks.C.any() and not general.tracks.C.any()
    assert len(fast.tracks) >= 8


def test_dense_assignment_of_a_small_problem_equals_the_split_one(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(9)
    for _ in range(40):
        n, m = rng.integers(2, 14, 2)
        pos = rng.uniform(0, 6, (n, 3))
        z = rng.uniform(0, 6, (m, 3))
        A = rng.normal(size=(n, 3, 3)) * 0.6
        P = A @ A.swapaxes(1, 2) + 0.2 * np.eye(3)
        B = rng.normal(size=(m, 3, 3)) * 0.3
        R = B @ B.swapaxes(1, 2) + 0.05 * np.eye(3)
        args = (pos, P, z, R, 11.34, True, None, None, 0.0, 1.0)
        dense = associate(*args)
        monkeypatch.setattr(association, "DENSE_MAX", 0)
        split = associate(*args)
        monkeypatch.undo()
        assert sorted(zip(dense.track_idx.tolist(), dense.obs_idx.tolist(), strict=True)) == sorted(
            zip(split.track_idx.tolist(), split.obs_idx.tolist(), strict=True)
        )
