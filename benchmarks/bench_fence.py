"""The envelope on its scenarios: violations, framing while the subject is beyond the fence.

    .venv/bin/python benchmarks/bench_fence.py --scenarios fence-polygon exclusion-zone \
        --seeds 1 2 3

For each run prints the scorer's metrics (fence_violations, altitude_violations,
nonfinite_setpoints, in_frame_pct, framing_error_median) and, from the simulator's truth
only: ``beyond_s`` (time the subject spent outside the fence minus the companion's margin,
past the warm-up, where the drone cannot follow it), ``in_frame_beyond_pct`` (the subject
in the image during that time), ``closest_to_fence_m`` (the vehicle's smallest distance
inside the fence's edge, negative if it crossed), ``closest_to_zone_m`` (the same for the
exclusion zones), ``back_within_s`` (after the subject came back inside, how long until
the vehicle was again within 5 m of its standoff), and the envelope's detour and
rate-limit counts.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from chasecam.app.run_sim import run, truth_fence
from chasecam.app.scenario import load_scenario
from chasecam.msgs import topics as T
from chasecam.planning.geofence import Geofence


def _edge_m(f: Geofence, p: np.ndarray, zones: bool) -> float:
    """Signed distance (m) from p to the nearest edge of the fence's inclusion shapes
    (``zones`` False) or exclusion shapes (True): positive on the allowed side."""
    best = math.inf
    for s in f.shapes:
        if s.inclusion == zones:
            continue
        if s.centre_ne_m is not None:
            d = s.radius_m - math.hypot(p[0] - s.centre_ne_m[0], p[1] - s.centre_ne_m[1])
        else:
            v = np.asarray(s.vertices_ne_m)
            a, b = v, np.roll(v, -1, axis=0)
            ab = b - a
            t = np.clip(np.sum((p - a) * ab, 1) / np.sum(ab * ab, 1), 0, 1)
            d = float(np.min(np.hypot(*(a + t[:, None] * ab - p).T)))
            d = d if s.contains(p) else -d
        best = min(best, -d if zones else d)
    return best


def one(name: str, seed: int) -> dict[str, float]:
    sc = load_scenario(name)
    fence = truth_fence(sc)
    margin = sc.envelope.fence_margin_m
    acc: dict[str, list] = {"beyond": [], "fence": [], "zone": [], "standoff": []}
    state = {"subject_out": False}

    def on_start(bus, comp) -> None:  # type: ignore[no-untyped-def]
        def world(wt) -> None:  # type: ignore[no-untyped-def]
            if wt.stamp_s < sc.scoring.warmup_s:
                return
            s = next(a for a in wt.actors if a.is_subject)
            v = wt.vehicle_pos_ned_m[:2]
            state["subject_out"] = _edge_m(fence, s.centre_ned_m[:2], False) < margin
            acc["fence"].append(_edge_m(fence, v, False))
            acc["zone"].append(_edge_m(fence, v, True))
            acc["standoff"].append(
                (wt.stamp_s, state["subject_out"], float(np.hypot(*(v - s.centre_ned_m[:2]))))
            )

        def frame(ft) -> None:  # type: ignore[no-untyped-def]
            if ft.stamp_s < sc.scoring.warmup_s or not state["subject_out"]:
                return
            s = next(a for a in ft.actors if a.is_subject)
            acc["beyond"].append(bool(s.in_image))

        bus.subscribe(T.TRUTH_WORLD, world)
        bus.subscribe(T.TRUTH_FRAME, frame)

    m, comp, _ = run(sc, seed, on_start=on_start)
    env = comp.supervisor.envelope
    r = (sc.chase.altitude_m - sc.ground.target_height_m) / math.tan(
        math.radians(sc.chase.elevation_deg)
    )
    back = math.nan
    rows = acc["standoff"]
    for i in range(1, len(rows)):
        if rows[i - 1][1] and not rows[i][1]:  # the subject came back inside
            t0 = rows[i][0]
            back = next(
                (t - t0 for t, out, d in rows[i:] if not out and abs(d - r) < 5.0), math.inf
            )
    fr = 1.0 / sc.camera.fps
    return {
        "fence_violations": m.fence_violations,
        "altitude_violations": m.altitude_violations,
        "nonfinite_setpoints": m.nonfinite_setpoints,
        "in_frame_pct": m.in_frame_pct,
        "framing_error_median": m.framing_error_median,
        "standoff_error_rms_m": m.standoff_error_rms_m,
        "beyond_s": round(len(acc["beyond"]) * fr, 1),
        "in_frame_beyond_pct": round(100.0 * float(np.mean(acc["beyond"])), 2)
        if acc["beyond"]
        else math.nan,
        "closest_to_fence_m": round(min(acc["fence"]), 2),
        "closest_to_zone_m": round(min(acc["zone"]), 2)
        if np.isfinite(min(acc["zone"]))
        else math.nan,
        "back_within_s": round(back, 1),
        "detours": env.detours,
        "rate_limited": env.limiter.limited,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["fence-polygon", "exclusion-zone"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    a = ap.parse_args(argv)
    for name in a.scenarios:
        for seed in a.seeds:
            out = one(name, seed)
            print(name, seed, " ".join(f"{k}={v}" for k, v in out.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
