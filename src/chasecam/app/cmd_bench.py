"""``chasecam bench``: performance numbers of the pipeline and a closed-loop run."""

from __future__ import annotations

import argparse
import json
from typing import Any


def _cmd(args: argparse.Namespace) -> int:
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
        help="print performance numbers (stages and a closed-loop run)",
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
    p.set_defaults(func=_cmd)
