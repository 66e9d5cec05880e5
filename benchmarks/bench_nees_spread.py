"""How often an *honest* estimator meets a per-run NEES goal (prints numbers; not a test).

Issue #5 asks that one walk run's ``nees_mean`` (the mean, over the scored frames, of the
NEES of the subject's fused 3-D position) be within 10 % of 3. That mean is a random
variable even for a perfectly honest estimator, and its spread is set by how correlated
the estimate's error is in time: the fused position's error is dominated by the errors
no filter averages away — the vehicle's GPS error (a first-order Gauss–Markov process,
τ = ``sim.vehicle.sensors.GPS_TAU_S`` = 20 s, horizontal) and the subject's height (one
draw per run: the vertical part). This draws such errors exactly from an honest
covariance (so every frame's NEES is χ²₃ and the ensemble mean is 3), scores them as the
scorer does (every frame of the scored window, 30 fps), and prints the share of runs
within 10 % of 3 and the 5–95 % range of the per-run mean, for the walk window (40 s:
60 s less 20 s warm-up) and longer ones. ``--fast-share`` gives part of the horizontal
variance to independent per-frame noise (what a filter that averaged less would keep).

Usage: ``python benchmarks/bench_nees_spread.py [--runs 2000] [--fast-share 0 0.5]``
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.signal import lfilter

from chasecam.sim.vehicle.sensors import GPS_TAU_S


def per_run_means(
    rng: np.random.Generator, runs: int, window_s: float, fps: float, tau_s: float, fast: float
) -> np.ndarray:
    """Per-run mean NEES of honest 3-D errors (horizontal Gauss–Markov + white, vertical
    constant per run), shape (runs,)."""
    n = int(round(window_s * fps))
    a = np.exp(-1.0 / (fps * tau_s))
    w = rng.standard_normal((runs, n, 2)) * np.sqrt(1 - a * a)
    w[:, 0] = rng.standard_normal((runs, 2))  # start in the stationary distribution
    gm = lfilter([1.0], [1.0, -a], w, axis=1)
    h = np.sqrt(1.0 - fast) * gm + np.sqrt(fast) * rng.standard_normal((runs, n, 2))
    v = rng.standard_normal(runs)
    return np.mean(np.sum(h * h, axis=2), axis=1) + v * v


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--fast-share", type=float, nargs="+", default=[0.0, 0.5])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print(
        f"honest 3-D position errors, GPS τ {GPS_TAU_S:.0f} s, height one draw per run, "
        f"{args.runs} runs each"
    )
    print(
        "| scored window | fast share | ensemble mean | per-run sd | runs within 10 % of 3 "
        "| per-run 5–95 % |"
    )
    print("|---|---|---|---|---|---|")
    for fast in args.fast_share:
        for window in (40.0, 70.0, 160.0):
            m = per_run_means(rng, args.runs, window, 30.0, GPS_TAU_S, fast)
            share = float(np.mean(np.abs(m - 3.0) <= 0.3))
            lo, hi = np.percentile(m, [5, 95])
            print(
                f"| {window:.0f} s | {fast:.1f} | {m.mean():.2f} | {m.std():.2f} | "
                f"{share:.1%} | {lo:.2f}–{hi:.2f} |"
            )


if __name__ == "__main__":
    main()
