"""Identity benchmark (prints numbers; not a test): is the chased track the true subject?

#20's Done-when, measured with the user's own command: every look-alike scenario × seeds
1..N is run as ``chasecam sim --scenario S --seed K --quiet --json F`` in three set-ups:

- ``operator``: the scenario's operator taps the subject (its ``operator:`` block);
- ``fused``: nobody taps (``--no-operator``); the camera and the subject's phone share
  one track (``--mode fused``: the scenario's phone, or where it has none the one that
  mode gives it, FOLLOW_TARGET at 1 Hz with 3 m of noise) and the phone is the identity
  witness;
- ``fused-gpi``: the same with the phone as a follow-me app sends it to ArduPilot
  (``--phone 3``: GLOBAL_POSITION_INT with its velocity, no reported accuracy).

Printed per set-up and scenario: ``wrong_subject_pct`` per seed, the worst
``time_to_correct_s``, the worst ``time_to_find_s`` (from the phone's first fix, or the
start), in-frame %, and each goal's verdict (operator: wrong ≤ 1 %, correction ≤ 0.5 s;
fused: wrong ≤ 3 %, found within 10 s of the first fix). All metrics are the scorer's,
from the simulator's truth (:mod:`chasecam.bench.identity`).

Usage: ``python benchmarks/bench_identity.py [--seeds 5] [--setups operator,fused,fused-gpi]
[--scenarios a,b] [--jobs 2] [--out DIR]``. Runs already in ``--out`` are not run again.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

SCENES = (
    "crowd",
    "trees",
    "bike",
    "sdd-roundabout",
    "sdd-gates",
    "bike-lookalikes",
    "trail-run",
    "ski-crossing",
)
GOALS = {  # set-up: (wrong_subject_pct ≤, metric, ≤)
    "operator": (1.0, "time_to_correct_s", 0.5),
    "fused": (3.0, "time_to_find_s", 10.0),
    "fused-gpi": (3.0, "time_to_find_s", 10.0),
}


def command(scene: str, seed: int, setup: str, out: Path) -> list[str]:
    """The ``chasecam sim`` command line of one run."""
    cmd = [sys.executable, "-m", "chasecam.app.cli", "sim", "--scenario", scene]
    cmd += ["--seed", str(seed), "--quiet", "--json", str(out)]
    if setup in ("fused", "fused-gpi"):  # the scenario's phone, or the one the mode gives
        cmd += ["--mode", "fused", "--no-operator"]
    if setup == "fused-gpi":  # a follow-me app's GLOBAL_POSITION_INT, with its velocity
        cmd += ["--phone", "3"]
    return cmd


def run_one(scene: str, seed: int, setup: str, folder: Path) -> dict[str, object]:
    """Run (or read back) one run's metrics."""
    out = folder / f"{setup}-{scene}-{seed}.json"
    if not out.exists():
        proc = subprocess.run(
            command(scene, seed, setup, out), capture_output=True, text=True, check=False
        )
        if proc.returncode != 0:
            return {"error": (proc.stderr or proc.stdout).strip().splitlines()[-1:]}
    return dict(json.loads(out.read_text()))


def _fmt(v: object, nd: int = 2) -> str:
    return "nan" if not isinstance(v, int | float) or math.isnan(float(v)) else f"{v:.{nd}f}"


def report(results: dict[tuple[str, str, int], dict[str, object]], seeds: int) -> bool:
    """Print the tables and verdicts; True when every goal is met."""
    all_met = True
    for setup in sorted({k[0] for k in results}):
        wrong_max, metric, metric_max = GOALS[setup]
        print(f"\n## {setup}: wrong_subject_pct ≤ {wrong_max}, {metric} ≤ {metric_max} s")
        print(
            f"{'scenario':16s} {'wrong % per seed':34s} {'worst correct s':>15s} "
            f"{'worst find s':>12s} {'in frame % min':>14s}  verdict"
        )
        for scene in [s for s in SCENES if any(k[1] == s for k in results)]:
            rs = [results.get((setup, scene, k), {}) for k in range(1, seeds + 1)]
            if any("error" in r or not r for r in rs):
                errs = [r.get("error") for r in rs if "error" in r]
                print(f"{scene:16s} run failed: {errs[:1]}")
                all_met = False
                continue
            wrong = [float(r["wrong_subject_pct"]) for r in rs]  # type: ignore[arg-type]
            ttc = [float(r["time_to_correct_s"]) for r in rs]  # type: ignore[arg-type]
            ttf = [float(r.get("time_to_find_s", math.nan)) for r in rs]  # type: ignore[arg-type]
            frame = [float(r["in_frame_pct"]) for r in rs]  # type: ignore[arg-type]
            judged = ttc if metric == "time_to_correct_s" else ttf
            worst = max((x for x in judged if not math.isnan(x)), default=math.nan)
            met = all(w <= wrong_max for w in wrong) and not (worst > metric_max)
            if metric == "time_to_find_s" and any(math.isnan(x) for x in ttf):
                met = False
            all_met &= met
            worst_ttc = max((x for x in ttc if not math.isnan(x)), default=math.nan)
            worst_ttf = max((x for x in ttf if not math.isnan(x)), default=math.nan)
            print(
                f"{scene:16s} {' '.join(_fmt(w) for w in wrong):34s} {_fmt(worst_ttc):>15s} "
                f"{_fmt(worst_ttf):>12s} {_fmt(min(frame), 1):>14s}  {'met' if met else 'NOT MET'}"
            )
    return all_met


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 1..N (default 5)")
    ap.add_argument(
        "--setups", default="operator,fused,fused-gpi", help="comma-separated: " + ", ".join(GOALS)
    )
    ap.add_argument("--scenarios", default=",".join(SCENES), help="comma-separated names")
    ap.add_argument("--jobs", type=int, default=max(1, (os.cpu_count() or 2)), help="parallel runs")
    ap.add_argument("--out", default="bench-identity", help="folder of the runs' JSON")
    a = ap.parse_args()
    setups = [s for s in a.setups.split(",") if s]
    bad = [s for s in setups if s not in GOALS]
    if bad:
        ap.error(f"unknown set-up(s) {bad}; known: {sorted(GOALS)}")
    folder = Path(a.out)
    folder.mkdir(parents=True, exist_ok=True)
    jobs = [
        (setup, scene, seed)
        for setup in setups
        for scene in a.scenarios.split(",")
        for seed in range(1, a.seeds + 1)
    ]
    results: dict[tuple[str, str, int], dict[str, object]] = {}
    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futs = {pool.submit(run_one, sc, sd, st, folder): (st, sc, sd) for st, sc, sd in jobs}
        for n, fut in enumerate(as_completed(futs), 1):
            key = futs[fut]
            results[key] = fut.result()
            r = results[key]
            print(
                f"[{n}/{len(jobs)}] {key[0]} {key[1]} seed {key[2]}: wrong "
                f"{_fmt(r.get('wrong_subject_pct'))} % find {_fmt(r.get('time_to_find_s'))} s"
                + (f" ERROR {r['error']}" if "error" in r else ""),
                flush=True,
            )
    return 0 if report(results, a.seeds) else 1


if __name__ == "__main__":
    raise SystemExit(main())
