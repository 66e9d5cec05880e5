"""Closed-loop MOT sweep: motmetrics MOTA, IDF1, ID switches and the subject's, per scenario.

    .venv/bin/python benchmarks/bench_mot.py --scenarios walk run crowd trees --seeds 20

Scenarios are the shipped ones (``scenarios/<name>.yaml``: walk, run, crowd, trees, bike,
sdd-roundabout, sdd-gates …), each run for its own duration; ``crowd5`` is the walk
scenario with five red-shirted look-alikes crossing the subject's path at 22, 30, 38, 46
and 54 s (the sweep of the tracker's first measurements). The first ``warmup_s`` (take-off,
acquisition: the scorer's warm-up) are not scored. The operator's choice of subject is
the scenario's ``operator:`` block (played by the simulator); a scenario without one
gets a click on the subject's true pixel at the first confirmed track. The identity
columns (wrong subject %, no subject %, time to correct, identity switches) are the
scorer's, from truth (:mod:`chasecam.bench.identity`). Also counted
per run: the subject's occlusions and how many ended with the same id re-acquired
(:mod:`chasecam.bench.reacquire`). Prints one line per run and a summary table;
``--json`` writes every run's numbers. SDD scenarios skip when the data is absent.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from chasecam.app.run_sim import run
from chasecam.app.scenario import Scenario, load_scenario
from chasecam.bench.mot import RunCapture, crossing_lookalikes
from chasecam.bench.reacquire import reacquisitions
from chasecam.bench.recorder import save

ORDER = {
    n: i
    for i, n in enumerate(
        ("walk", "run", "crowd", "trees", "bike", "sdd-roundabout", "sdd-gates", "crowd5")
    )
}
SHIRT_UP_M = 0.155 * 1.75  # shirt centre above the body centre (what the detector sees)


def build(name: str, seed: int) -> Scenario:
    """The evaluation scenario ``name`` for ``seed``."""
    if name == "crowd5":
        sc = load_scenario("walk")
        subj = dataclasses.replace(sc.actors[0], turn_max_deg=20.0)
        la = crossing_lookalikes(
            subj, (22.0, 30.0, 38.0, 46.0, 54.0), np.random.default_rng(1000 + seed)
        )
        return dataclasses.replace(sc, name="crowd5", actors=[subj, *la])
    return load_scenario(name)


def one(
    name: str, seed: int, duration_s: float | None, save_dir: str | None = None
) -> dict[str, float]:
    """Run and score one (scenario, seed); with ``save_dir``, export its observations."""
    sc = build(name, seed)
    box: dict[str, RunCapture] = {}

    # the scenario's own operator (``operator:``) plays the selection if it has one
    click = None if sc.operator.select_at_s >= 0 else "first-track"

    def on_start(bus, companion) -> None:  # type: ignore[no-untyped-def]
        sel = companion.select_subject if click else None
        box["cap"] = RunCapture(bus, sel, companion.tracker)

    t0 = time.perf_counter()
    metrics, companion, _ = run(sc, seed, duration_s, on_start=on_start)
    res = box["cap"].result(
        max_dist_m=2.0, truth_up_offset_m=SHIRT_UP_M, start_s=sc.scoring.warmup_s
    )
    res_all = box["cap"].result_all(
        max_dist_m=2.0, truth_up_offset_m=SHIRT_UP_M, start_s=sc.scoring.warmup_s
    )
    cap = box["cap"]
    n = min(len(cap.hyps), len(cap.recorder.steps))
    occ = reacquisitions(cap.recorder.steps[:n], cap.hyps[:n], start_s=sc.scoring.warmup_s)
    if save_dir:
        Path(save_dir).mkdir(parents=True, exist_ok=True)
        save(cap.recorder.steps[:n], Path(save_dir) / f"{name}_{seed}.npz")
    steps = np.array(companion.pipeline_ms)
    out = dict(
        dataclasses.asdict(res),
        scenario=name,
        seed=seed,
        occlusions=occ.n,
        reacquired=occ.reacquired,
        occ_censored=occ.censored,
        occ_untracked_before=occ.untracked_before,
        occ_lost=[
            (o.start_s, o.end_s, o.id_before, o.id_after)
            for o in occ.occlusions
            if not o.reacquired
        ],
        in_frame_pct=metrics.in_frame_pct,
        wrong_subject_pct=metrics.wrong_subject_pct,
        no_subject_pct=metrics.no_subject_pct,
        time_to_correct_s=metrics.time_to_correct_s,
        identity_switches=metrics.subject_id_switches,
        wall_s=time.perf_counter() - t0,
        mota_incl_coasting=res_all.mota,
        idf1_incl_coasting=res_all.idf1,
        pipeline_ms_median=float(np.median(steps)) if steps.size else float("nan"),
    )
    return out


def summary(rows: list[dict[str, float]]) -> None:
    """Print the per-scenario table (markdown)."""
    print(
        "\n| scenario | seeds | MOTA mean (min) | IDF1 mean | ID switches (total) | "
        "subject ID switches (total) | seeds with 0 subject ID switches | "
        "subject flag correct % | subject NEES mean | "
        "subject vel RMSE m/s | in_frame % min | detection recall | "
        "MOTA incl. long coasting | occlusions re-acquired | "
        "wrong subject % mean (max) | no subject % mean | time to correct s (worst) | "
        "identity switches (total) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in dict.fromkeys(r["scenario"] for r in rows):
        rs = [r for r in rows if r["scenario"] == name]
        mota = np.array([r["mota"] for r in rs])
        zero = sum(
            1 for r in rs if r["subject_id_switches"] == 0 and r["subject_distinct_ids"] <= 1
        )
        sw = sum(int(r["subject_id_switches"]) for r in rs)
        print(
            f"| {name} | {len(rs)} | {mota.mean():.3f} ({mota.min():.3f}) | "
            f"{np.mean([r['idf1'] for r in rs]):.3f} | "
            f"{sum(int(r['id_switches']) for r in rs)} | {sw} | {zero}/{len(rs)} | "
            f"{np.mean([r['subject_flag_correct_pct'] for r in rs]):.1f} | "
            f"{np.nanmean([r['subject_nees_mean'] for r in rs]):.2f} | "
            f"{np.nanmean([r['subject_vel_rmse_m_s'] for r in rs]):.3f} | "
            f"{min(r['in_frame_pct'] for r in rs):.1f} | "
            f"{np.mean([r['detection_recall'] for r in rs]):.3f} | "
            f"{np.mean([r['mota_incl_coasting'] for r in rs]):.3f} | "
            f"{occ_cell(rs)} | {ident_cells(rs)} |"
        )


def ident_cells(rs: list[dict[str, float]]) -> str:
    """The identity columns (:mod:`chasecam.bench.identity`); '–' for runs without them."""
    if any("wrong_subject_pct" not in r for r in rs):
        return "– | – | – | –"
    wrong = np.array([r["wrong_subject_pct"] for r in rs], float)
    ttc = np.array([r["time_to_correct_s"] for r in rs], float)
    worst = f"{np.nanmax(ttc):.2f}" if np.isfinite(ttc).any() else "no switch"
    sw = sum(int(r["identity_switches"]) for r in rs)
    return (
        f"{np.nanmean(wrong):.2f} ({np.nanmax(wrong):.2f}) | "
        f"{np.nanmean([r['no_subject_pct'] for r in rs]):.2f} | {worst} | {sw}"
    )


def occ_cell(rs: list[dict[str, float]]) -> str:
    """'re-acquired/occlusions (pct)' over the runs, or '–' without occlusions."""
    n = sum(int(r.get("occlusions", 0)) for r in rs)
    k = sum(int(r.get("reacquired", 0)) for r in rs)
    return f"{k}/{n} ({100.0 * k / n:.1f}%)" if n else "–"


def sdd_available() -> bool:
    """Whether the SDD annotations are where the scenarios look for them."""
    from chasecam.sim import sdd

    return (sdd.resolve_data_dir("") / "estimated_scales.yaml").is_file()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["walk", "run", "crowd"])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 1..N per scenario")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument(
        "--duration", type=float, default=None, help="simulated s per run (default: the scenario's)"
    )
    ap.add_argument("--json", help="write every run's numbers here")
    ap.add_argument(
        "--save-dir",
        help="export each run's observations and truth here "
        "(bench/recorder.py .npz; never commit those of SDD runs)",
    )
    ap.add_argument(
        "--summarise",
        nargs="+",
        metavar="JSON",
        help="print the table of earlier runs' JSON files and exit",
    )
    args = ap.parse_args()
    if args.summarise:
        seen: dict[tuple[str, int], dict[str, float]] = {}
        for p in args.summarise:  # a (scenario, seed) run twice counts once
            for r in json.load(open(p)):
                seen.setdefault((str(r["scenario"]), int(r["seed"])), r)
        summary(
            sorted(seen.values(), key=lambda r: (ORDER.get(str(r["scenario"]), 99), int(r["seed"])))
        )
        return 0
    rows = []
    for name in args.scenarios:
        if name.startswith("sdd") and not sdd_available():
            print(f"{name}: skipped (no SDD data; see scenarios/{name}.yaml)")
            continue
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            r = one(name, seed, args.duration, args.save_dir)
            rows.append(r)
            print(
                f"{name} seed {seed}: MOTA {r['mota']:.3f} IDF1 {r['idf1']:.3f} "
                f"IDsw {r['id_switches']} subject IDsw {r['subject_id_switches']} "
                f"ids {r['subject_distinct_ids']} NEES {r['subject_nees_mean']:.2f} "
                f"in_frame {r['in_frame_pct']:.1f} recall {r['detection_recall']:.3f} "
                f"occl {r['reacquired']}/{r['occlusions']} "
                f"wrong {r['wrong_subject_pct']:.1f}% none {r['no_subject_pct']:.1f}% "
                f"ttc {r['time_to_correct_s']:.2f} s "
                f"({r['wall_s']:.0f} s)",
                flush=True,
            )
            if args.json:
                with open(args.json, "w") as f:
                    json.dump(rows, f, indent=1)
    summary(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
