"""Is the subject's estimate honest? NEES over many seeds, split by what it is made of.

For each seed, one closed-loop run of the scenario (seeded, simulated clock) is scored
from ground truth (``chasecam.bench.scorer``): every scored truth sample gives the error
of the subject's track, predicted to that instant, and the track's covariance. The mean
NEES of each marginal is printed beside its ideal value (its dimension):

- ``pos_h`` north/east (2), ``pos_v`` down (1), ``vel_h`` (2), ``vel_v`` (1),
  ``pos`` the 3-D position (3: the run's ``nees_mean``), ``all`` the 6-state (6: ``nees6_mean``);
- ``pos_in95`` / ``all_in95``: the share of samples inside the χ² 95 % bound.

Then the ensemble: the mean over seeds with its standard error, and how many single runs
land within ±10 % of the ideal. A run's NEES is a time average, but much of the error it
averages is common-mode and slow (the vehicle's GPS error wanders with τ = 20 s; the
subject's height is one draw per person), so a 40 s run holds only a few independent
draws of it: single runs scatter widely around the ideal even for an honest estimator,
and it is the ensemble mean that tests honesty.

    .venv/bin/python benchmarks/bench_consistency.py --scenario walk --seeds 40 [--json out.json]
        [--set accel_sigma_m_s2=1.5 detection_error_white_share=1 ...]

Takes about 15–25 s of CPU per 60 s seed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np
from tqdm import tqdm

from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.bench.scorer import Scorer
from chasecam.tracking import TrackerConfig

IDEAL = {"pos_h": 2, "pos_v": 1, "vel_h": 2, "vel_v": 1, "pos": 3, "all": 6, "free": 5}
COLS = ("pos_h", "pos_v", "vel_h", "vel_v", "pos", "all", "free", "pos_in95", "all_in95")


def one_seed(
    scenario: str, seed: int, tracker: dict[str, object] | None = None
) -> dict[str, float]:
    """NEES parts of one run, plus its position and velocity RMSE (truth-scored);
    ``tracker`` overrides fields of the scenario's tracker settings."""
    sc = load_scenario(scenario)
    if tracker:
        sc = dataclasses.replace(sc, tracker=dataclasses.replace(sc.tracker, **tracker))
    box: dict[str, Scorer] = {}

    def on_start(bus, companion):  # noqa: ANN001
        box["s"] = Scorer(
            bus, sc.chase, sc.envelope, sc.ground.target_height_m, sc.scoring.warmup_s
        )

    m, _, _ = run(sc, seed, on_start=on_start)
    out = {"seed": seed, **box["s"].nees_parts()}
    out["geolocation_rmse_m"] = m.geolocation_rmse_m
    out["velocity_rmse_m_s"] = m.velocity_rmse_m_s
    out["in_frame_pct"] = m.in_frame_pct
    return out


def summarise(rows: list[dict[str, float]]) -> list[str]:
    """The ensemble lines: mean ± standard error over seeds, and single runs within 10 %."""
    lines = []
    for k in COLS:
        v = np.array([r[k] for r in rows], dtype=float)
        v = v[np.isfinite(v)]
        if not len(v):
            continue
        se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
        line = f"{k:>9}: mean {v.mean():7.3f} ± {se:.3f} (SE)  min {v.min():.3f}  max {v.max():.3f}"
        if k in IDEAL:
            ideal = IDEAL[k]
            within = int(np.sum(np.abs(v - ideal) <= 0.1 * ideal))
            line += f"  ideal {ideal}  ensemble {100 * (v.mean() / ideal - 1):+.1f} %"
            line += f"  single runs within ±10 %: {within}/{len(v)}"
        lines.append(line)
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="walk", help="scenario name or YAML path (walk)")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 1..N (10)")
    ap.add_argument("--first-seed", type=int, default=1, help="first seed (1)")
    ap.add_argument("--json", help="also write every seed's row to this JSON file")
    ap.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override tracker settings, e.g. accel_sigma_m_s2=1.5",
    )
    a = ap.parse_args()
    over: dict[str, object] = {}
    known = {f.name for f in dataclasses.fields(TrackerConfig)}
    for kv in a.set:
        key, sep, val = kv.partition("=")
        if not sep or key not in known:
            ap.error(f"--set wants KEY=VALUE with KEY a tracker setting; got {kv!r}")
        try:
            over[key] = json.loads(val)
        except json.JSONDecodeError:
            over[key] = val  # a word: a choice such as motion_model=ca
    rows = []
    seeds = range(a.first_seed, a.first_seed + a.seeds)
    print("seed " + " ".join(f"{c:>8}" for c in (*COLS, "rmse_m", "vel_rmse")))
    for seed in tqdm(seeds, desc=a.scenario, unit="seed", leave=False):
        r = one_seed(a.scenario, seed, over)
        rows.append(r)
        vals = [r[c] for c in COLS] + [r["geolocation_rmse_m"], r["velocity_rmse_m_s"]]
        tqdm.write(f"{seed:4d} " + " ".join(f"{v:8.3f}" for v in vals))
    print(f"\n{a.scenario}, seeds {seeds.start}–{seeds.stop - 1}:")
    print("\n".join(summarise(rows)))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
