"""``chasecam bench``: performance numbers of the pipeline and a closed-loop run, and
``chasecam bench --suite``: the scenario matrix as a report with plots."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from chasecam.bench.suite import Job, RunResult


def run_job(job: Job) -> RunResult:
    """One suite run, in a worker process: load, set the mode, run, keep the series.

    The scenario's data absent is ``unavailable``; a config the companion refuses (a mode
    not built) ``refused``; anything else that goes wrong ``error``, with its last line.
    """
    import dataclasses
    import time
    import traceback

    from chasecam.app.run_sim import run
    from chasecam.app.scenario import load_scenario, with_mode
    from chasecam.bench.suite import RunResult, SeriesRecorder
    from chasecam.schema import ConfigError
    from chasecam.sim.sdd import SddDataMissing

    wall0, cpu0 = time.perf_counter(), time.process_time()

    def result(status: str, reason: str = "", **kw: Any) -> RunResult:
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        return RunResult(job, status, reason, wall_s=wall, cpu_s=cpu, **kw)

    rec: list[SeriesRecorder] = []
    try:
        sc = load_scenario(job.scenario)
        # as chasecam sim --mode: a mode that follows the phone gives the subject one
        sc = with_mode(sc, job.mode)
        if job.warmup_s is not None:
            sc = dataclasses.replace(
                sc, scoring=dataclasses.replace(sc.scoring, warmup_s=job.warmup_s)
            )
        m, _, _ = run(sc, job.seed, job.duration_s, on_start=lambda bus, _c: rec.append(
            SeriesRecorder(bus)))  # fmt: skip
    except SddDataMissing as exc:
        return result("unavailable", str(exc))
    except ConfigError as exc:
        return result("refused", str(exc))
    except Exception as exc:
        last = traceback.format_exception_only(exc)[-1].strip()
        return result("error", last)
    series = None
    if rec:
        series = rec[0].series()
        series.warmup_s = sc.scoring.warmup_s
    return result("ok", metrics=m.as_dict(), series=series)


def _suite(args: argparse.Namespace) -> int:
    import datetime
    import os
    import shlex
    import sys
    import time
    from pathlib import Path

    from chasecam.app.scenario import LIBRARY, available
    from chasecam.bench import goals, plots, report
    from chasecam.bench.suite import SUITES, plan, run_suite
    from chasecam.companion.config import FOLLOW_MODES
    from chasecam.schema import ConfigError

    if not args.out:
        raise ConfigError("--suite needs --out DIR (where metrics.json, report.md, plots/ go)")
    spec = SUITES[args.suite]
    known = available()
    # the library's order first, then any other scenario file shipped beside them
    shipped = [s for s in LIBRARY if s in known] + sorted(set(known) - set(LIBRARY))
    modes = args.modes or list(FOLLOW_MODES)
    bad = [m for m in modes if m not in FOLLOW_MODES]
    if bad:
        raise ConfigError(
            f"--modes: unknown mode(s) {', '.join(bad)}; known: {', '.join(FOLLOW_MODES)}"
        )
    jobs = plan(spec, shipped, modes, args.seeds, args.scenarios, args.duration_s)
    if args.warmup is not None:
        import dataclasses

        jobs = [dataclasses.replace(j, warmup_s=args.warmup) for j in jobs]
    n_jobs = args.jobs
    n_seeds = max(j.seed for j in jobs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0]
    print(
        f"chasecam bench --suite {spec.name}: {len(jobs)} runs ({len({j.scenario for j in jobs})} "
        f"scenarios × {len(modes)} modes × {n_seeds} seeds) in {n_jobs} "
        f"worker processes (load {load:.1f}) → {out}",
        flush=True,
    )
    from chasecam.bench import store

    done = {}
    if args.resume:
        done = {j: r for j in jobs if (r := store.load(out, j)) is not None}
        print(f"--resume: {len(done)} of the {len(jobs)} runs are in {out / 'runs'}", flush=True)
    t0 = time.perf_counter()
    todo = [j for j in jobs if j not in done]
    ran = run_suite(todo, run_job, n_jobs, progress=not args.quiet,
                    on_result=lambda r: store.save(out, r))  # fmt: skip
    wall = time.perf_counter() - t0
    fresh = dict(zip(todo, ran, strict=True))
    results = [done[j] if j in done else fresh[j] for j in jobs]
    records = [r.record() for r in results]
    meta = {
        "suite": spec.name,
        "doc": spec.doc
        if not (args.scenarios or args.seeds or args.duration_s or args.warmup is not None)
        else f"{spec.name}, narrowed: {', '.join(sorted({j.scenario for j in jobs}))}; "
        f"modes {', '.join(modes)}; seeds 1-{n_seeds}"
        + (f"; {args.duration_s:g} s each" if args.duration_s else "")
        + (f"; scored after {args.warmup:g} s" if args.warmup is not None else ""),
        "command": "chasecam " + shlex.join(sys.argv[1:]) if sys.argv[0] else "",
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "seeds": "1" if n_seeds == 1 else f"1-{n_seeds}",
        "modes": modes,
        "jobs": n_jobs,
        "load": load,
        "wall_s": round(wall, 1),
        "resumed_runs": len(done),
        "worker_cpu_s": round(sum(r.cpu_s for r in results), 1),
        "cpus": os.cpu_count(),
    }
    report.write_metrics(out / "metrics.json", records, meta)
    verdicts = goals.judge_all(records, shipped)
    paths = []
    by_sc: dict[str, dict[str, Any]] = {}
    for r in results:  # each mode's lowest seed that ran
        if r.series is not None:
            by_sc.setdefault(r.job.scenario, {}).setdefault(r.job.mode, r.series)
    for sc, runs in by_sc.items():
        paths += plots.plot_scenario(sc, runs, out / "plots")
    (out / "report.md").write_text(report.report_markdown(records, verdicts, meta, paths, out))
    if args.update_readme is not None:
        readme = Path(args.update_readme)
        report.update_readme(readme, report.readme_section(records, verdicts, meta))
        print(f"updated {readme}")
    ok = sum(r.status == "ok" for r in results)
    print(
        f"{ok}/{len(results)} runs completed in {wall:.0f} s; goals: "
        + ", ".join(f"{v.goal.key} {v.status}" for v in verdicts if v.goal.op != "test")
    )
    print(f"wrote {out / 'metrics.json'}, {out / 'report.md'} and {len(paths)} plots")
    return 0


def _cmd(args: argparse.Namespace) -> int:
    if args.suite:
        return _suite(args)
    from chasecam.app.run_sim import run
    from chasecam.app.scenario import load_scenario
    from chasecam.bench.perf import run_perf

    results: dict[str, Any] = {}
    if args.fly_latency:
        import os

        from chasecam.bench.latency import measure

        print(
            f"chasecam fly against chasecam sitl + world, {args.fly_latency:.0f} s of following "
            f"(real time, three processes; load {os.getloadavg()[0]:.1f}):",
            flush=True,
        )
        lat = measure(args.fly_latency)
        for k, v in lat.items():
            print(f"  {k:40s} {v:10.2f}")
        results.update({f"fly_{k}": v for k, v in lat.items()})
    if args.perf:
        print(
            "stage benchmarks (median of repeats; *_per_reference = ratio to one "
            "640×480 BGR→HSV conversion measured in the same run):",
            flush=True,
        )
        results.update(run_perf(args.repeats))
        for k, v in results.items():
            print(f"  {k:40s} {v:10.3f}")
    m, _, _ = run(load_scenario(args.scenario), seed=1, duration_s=args.duration)
    print(
        f"closed loop '{args.scenario}' {args.duration:.0f} s: realtime_factor "
        f"{m.realtime_factor:.2f}×, pipeline_ms_median {m.pipeline_ms_median:.3f}, "
        f"in_frame_pct {m.in_frame_pct:.1f}"
    )
    results["closed_loop_realtime_factor_x"] = m.realtime_factor
    results["closed_loop_pipeline_ms_median"] = m.pipeline_ms_median
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


def register(sub: Any) -> None:
    """Add the ``bench`` subcommand."""
    p = sub.add_parser(
        "bench",
        help="print performance numbers (stages and a closed-loop run), or run the "
        "scenario matrix as a report with plots (--suite)",
        description="Benchmarks that print numbers: per-stage costs and the "
        "closed-loop real-time factor. Not tests: shared machines vary, so "
        "stage costs are also given relative to a reference measured in the "
        "same run.",
    )
    p.add_argument(
        "--perf",
        action="store_true",
        help="also time each stage (renderer, detector, localiser, tracker, vehicle)",
    )
    p.add_argument(
        "--fly-latency",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="also measure chasecam fly's frame-capture-to-setpoint latency at the vehicle, "
        "over SECONDS of following in real time (e.g. 60)",
    )
    p.add_argument("--scenario", default="walk", help="scenario of the closed-loop run")
    p.add_argument(
        "--duration",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="simulated seconds of the closed-loop run (default 60)",
    )
    p.add_argument("--repeats", type=int, default=200, help="repeats per stage timing")
    p.add_argument("--json", metavar="PATH", help="write the numbers as JSON")
    from chasecam.bench.suite import QUICK, default_jobs

    g = p.add_argument_group(
        "the scenario matrix (--suite)",
        "Scenarios × modes × seeds in parallel worker processes, each a lockstep run "
        "scored from the simulator's truth: DIR/metrics.json (one record per run), "
        "DIR/report.md (per-scenario tables, issue #16's goals judged from the records) and "
        "DIR/plots/*.png. A mode the companion refuses, or a scenario whose data are "
        "absent, is a row with its reason.",
    )
    g.add_argument(
        "--suite",
        choices=("quick", "full"),
        help=f"quick: {QUICK.doc}, every mode: 24 runs of 12-20 s of CPU each, about 4 "
        "minutes on two free cores (under 10); full: every shipped scenario x every mode x "
        "seeds 1-5, some 380 runs: over an hour on two free cores (--resume continues it)",
    )
    g.add_argument("--out", metavar="DIR", help="where the report goes (created)")
    g.add_argument("--seeds", type=int, metavar="N", help="seeds 1..N (default: the suite's)")
    g.add_argument(
        "--jobs",
        type=int,
        default=default_jobs(),
        metavar="N",
        help=f"worker processes (default: the cores, {default_jobs()})",
    )
    g.add_argument("--modes", nargs="+", metavar="MODE", help="only these modes (default all)")
    g.add_argument("--scenarios", nargs="+", metavar="NAME", help="only these scenarios")
    g.add_argument(
        "--suite-duration",
        dest="duration_s",
        type=float,
        metavar="SECONDS",
        help="simulated seconds of every run (default: the suite's per scenario)",
    )
    g.add_argument(
        "--warmup",
        type=float,
        metavar="SECONDS",
        help="score after this many seconds (default: each scenario's scoring.warmup_s)",
    )
    g.add_argument(
        "--update-readme",
        nargs="?",
        const=str(_readme()),
        metavar="README",
        help="replace the README's generated results table (between its marker comments) "
        "with this run's (default: the repository's README.md)",
    )
    g.add_argument(
        "--resume",
        action="store_true",
        help="take the runs already in DIR/runs (same scenario, mode, seed, duration and "
        "warm-up) and run only the rest; every run is stored there as it finishes",
    )
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd)


def _readme() -> Any:
    from pathlib import Path

    return Path(__file__).resolve().parents[3] / "README.md"
