"""Micro-benchmarks of chasecam.uncertainty (prints numbers; not a test).

Run: ``PYTHONPATH=src python benchmarks/bench_uncertainty.py``. Reports the best of
several repeats, in microseconds per call.
"""

from __future__ import annotations

import platform
import timeit
from collections.abc import Callable

import numpy as np

from chasecam.uncertainty import (
    BearingCone,
    InfoGaussian,
    bhattacharyya_matrix,
    mahalanobis_sq_matrix,
    nees,
)


def _covs(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    x = rng.standard_normal((n, k, k))
    return x @ np.swapaxes(x, 1, 2) + 0.1 * np.eye(k)


def _best_us(fn: Callable[[], object], number: int, repeat: int = 7) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def main() -> None:
    rng = np.random.default_rng(0)
    ma, mb = rng.normal(0, 10, (100, 3)), rng.normal(0, 10, (100, 3))
    ca, cb = _covs(rng, 100, 3), _covs(rng, 100, 3)
    a = InfoGaussian.from_mean_cov(ma[0], ca[0])
    b = InfoGaussian.from_mean_cov(mb[0], cb[0])
    cone = BearingCone([0.0, 0.0, -40.0], [30.0, 10.0, 40.0], np.eye(2) * 1e-4)
    m1000, c1000 = rng.normal(0, 1, (1000, 3)), _covs(rng, 1000, 3)
    t1000 = rng.normal(0, 1, (1000, 3))

    rows = [
        ("bhattacharyya_matrix 100x100 (k=3)", lambda: bhattacharyya_matrix(ma, ca, mb, cb), 50),
        ("mahalanobis_sq_matrix 100x100 (k=3)", lambda: mahalanobis_sq_matrix(ma, ca, mb, cb), 50),
        ("nees 1000 estimates (k=3)", lambda: nees(m1000, c1000, t1000), 200),
        (
            "InfoGaussian.from_mean_cov (k=3)",
            lambda: InfoGaussian.from_mean_cov(ma[0], ca[0]),
            2000,
        ),
        ("InfoGaussian.fuse (k=3)", lambda: a.fuse(b), 5000),
        ("InfoGaussian.mean (k=3)", a.mean, 5000),
        ("InfoGaussian.covariance_intersection (k=3)", lambda: a.covariance_intersection(b), 200),
        ("BearingCone.intersect_plane", lambda: cone.intersect_plane([0, 0, 1], 0.0, 0.2), 1000),
        ("BearingCone.fuse_with", lambda: cone.fuse_with(a), 500),
    ]
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    for name, fn, number in rows:
        print(f"{name:48s} {_best_us(fn, number):10.1f} µs")


if __name__ == "__main__":
    main()
