"""Frame-to-setpoint latency of ``chasecam fly``, measured at the receiver
(:mod:`chasecam.bench.latency` says how).

    python benchmarks/bench_fly_latency.py [--duration 60] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from chasecam.bench.latency import measure


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="seconds of following")
    p.add_argument("--json", default=None, help="also write the numbers here")
    args = p.parse_args(argv)
    t0 = time.monotonic()
    res = measure(args.duration)
    print(
        f"frame capture → setpoint at the vehicle (chasecam fly, colour detector, 640×480 "
        f"30 fps, {time.monotonic() - t0:.0f} s run, load {os.getloadavg()[0]:.1f}):"
    )
    for k, v in res.items():
        print(f"  {k:22s} {v:9.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
