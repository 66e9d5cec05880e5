"""Association: candidate-pair distances agree with chasecam.uncertainty; assignment is global."""

import numpy as np
from scipy.stats import chi2

from chasecam.tracking.association import associate, pd_mask
from chasecam.uncertainty import mahalanobis_sq_matrix, pair_distances_3d


def _covs(rng, n, scale=1.0):
    a = rng.normal(size=(n, 3, 3)) * scale
    return a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(3)


def test_pair_distances_equal_a_per_pair_linear_algebra_reference_to_1e9():
    rng = np.random.default_rng(0)
    P, R = _covs(rng, 7), _covs(rng, 5)
    x, z = rng.normal(size=(7, 3)) * 3, rng.normal(size=(5, 3)) * 3
    ti, oj = np.divmod(np.arange(35), 5)
    d2, bh = pair_distances_3d(x, P, z, R, ti, oj)
    d2_only, none = pair_distances_3d(x, P, z, R, ti, oj, bhattacharyya=False)
    ref_d2, ref_bh = [], []
    for i, j in zip(ti, oj, strict=True):
        S = P[i] + R[j]
        dlt = z[j] - x[i]
        ref_d2.append(dlt @ np.linalg.solve(S, dlt))
        half = S / 2
        ref_bh.append(
            dlt @ np.linalg.solve(half, dlt) / 8
            + 0.5
            * (
                np.linalg.slogdet(half)[1]
                - 0.5 * np.linalg.slogdet(P[i])[1]
                - 0.5 * np.linalg.slogdet(R[j])[1]
            )
        )
    np.testing.assert_allclose(d2, ref_d2, rtol=1e-9)
    np.testing.assert_allclose(bh, ref_bh, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(d2_only, d2)
    assert none is None


def test_pre_gate_keeps_every_pair_that_passes_the_exact_gate():
    rng = np.random.default_rng(1)
    P, R = _covs(rng, 40, 0.7), _covs(rng, 60, 0.5)
    x, z = rng.uniform(0, 20, (40, 3)), rng.uniform(0, 20, (60, 3))
    gate = float(chi2.ppf(0.999, 3))
    a = associate(x, P, z, R, gate, True, None, None, 0.0, 1.0)
    dense = mahalanobis_sq_matrix(x, P, z, R) <= gate
    got = np.zeros_like(dense)
    got[a.pair_t, a.pair_o] = True
    assert dense.sum() > 10 and np.array_equal(got, dense)


def test_assignment_is_global_not_greedy():
    # track 0 is nearest obs 0, but giving obs 0 to track 1 lets both be assigned
    x = np.array([[0.0, 0, 0], [1.5, 0, 0]])
    z = np.array([[0.6, 0, 0], [-1.2, 0, 0]])
    I = np.tile(np.eye(3) * 0.25, (2, 1, 1))
    a = associate(x, I, z, I, 9.0, False, None, None, 0.0, 1.0)
    pairs = sorted(zip(a.track_idx.tolist(), a.obs_idx.tolist(), strict=True))
    assert pairs == [(0, 1), (1, 0)]


def test_a_confirmed_track_is_served_before_a_tentative_one_in_both_assignment_paths():
    # one observation, nearer the tentative track 1 than the confirmed track 0
    x = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    z = np.array([[0.8, 0, 0]])
    I = np.eye(3) * 0.25
    P, R = np.tile(I, (2, 1, 1)), I[None]
    a = associate(x, P, z, R, 16.0, True, None, None, 0.0, 1.0)
    assert a.track_idx.tolist() == [1]  # no flags: the cheaper pair
    tent = np.array([False, True])
    a = associate(x, P, z, R, 16.0, True, None, None, 0.0, 1.0, tent)
    assert a.track_idx.tolist() == [0] and a.obs_idx.tolist() == [0]
    # the priority never costs an assignment: with a second observation only the
    # confirmed track gates, each track gets one
    z2 = np.array([[0.8, 0, 0], [-1.5, 0, 0]])
    a = associate(x, P, z2, np.tile(I, (2, 1, 1)), 16.0, True, None, None, 0.0, 1.0, tent)
    assert sorted(zip(a.track_idx.tolist(), a.obs_idx.tolist(), strict=True)) == [(0, 1), (1, 0)]
    # the sparse path (more than DENSE_MAX pairs) gives the same pairs for this component
    far = np.arange(1, 40)[:, None] * np.array([[100.0, 0, 0]])
    xs, zs = np.vstack([x, far]), np.vstack([z, far + 0.1])
    Ps, Rs = np.tile(I, (len(xs), 1, 1)), np.tile(I, (len(zs), 1, 1))
    ts = np.zeros(len(xs), dtype=bool)
    ts[1] = True
    a = associate(xs, Ps, zs, Rs, 16.0, True, None, None, 0.0, 1.0, ts)
    got = dict(zip(a.obs_idx.tolist(), a.track_idx.tolist(), strict=True))
    assert len(xs) * len(zs) > 1024 and got[0] == 0 and 1 not in a.track_idx.tolist()


def test_appearance_gate_stops_a_differently_coloured_object_from_associating():
    x = np.zeros((1, 3))
    z = np.array([[0.1, 0, 0]])
    I = np.eye(3)[None] * 0.25
    red = np.array([[1.0, 0, 0, 0]])
    blue = np.array([[0.0, 0, 1.0, 0]])
    assert len(associate(x, I, z, I, 16.0, True, red, red, 2.0, 0.6).track_idx) == 1
    assert len(associate(x, I, z, I, 16.0, True, red, blue, 2.0, 0.6).track_idx) == 0


def test_pd_mask_rejects_singular_non_finite_and_asymmetric_covariances():
    good = np.eye(3)
    singular = np.diag([1.0, 1.0, 0.0])
    nan = np.eye(3) * np.nan
    asym = np.eye(3) + np.array([[0, 0.5, 0], [0, 0, 0], [0, 0, 0]])
    neg = -np.eye(3)
    assert pd_mask(np.array([good, singular, nan, asym, neg])).tolist() == [
        True,
        False,
        False,
        False,
        False,
    ]
