"""The small-N fast paths of the tracker compute what the batched forms compute."""

import numpy as np

from chasecam.tracking.kalman import consider_update_batch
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
