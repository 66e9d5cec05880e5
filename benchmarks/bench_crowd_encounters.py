"""How close the crowd's look-alikes pass the subject (prints numbers; not a test).

Steps the scenario's world alone (no vehicle, no camera), seeded as the closed loop seeds
it (``sim/lockstep.py``: the first of four child streams of the run's seed), and lists every
closest approach of another actor to the subject under 2.5 m, centre to centre on the
ground. The summary counts those after the scenario's warm-up: their median and the
shares under 0.5 m (closer than two 0.5 m wide bodies can be) and under 1 m.

Usage: ``python benchmarks/bench_crowd_encounters.py [--scenario crowd] [--seeds 20]``
"""

from __future__ import annotations

import argparse

import numpy as np

from chasecam.app.scenario import load_scenario
from chasecam.sim.world import World


def closest_approaches(name: str, seed: int) -> list[tuple[float, int, float]]:
    """(time s, actor id, distance m) of each closest approach to the subject under 2.5 m."""
    sc = load_scenario(name)
    r_world = np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[0])
    w = World(list(sc.actors), r_world, sc.world)
    dt = 1.0 / sc.camera.fps / 3.0
    n = int(sc.duration_s / dt)
    subject = w.subject
    others = [a for a in w.actors if a is not subject]
    if subject is None or not others:
        return []
    d = np.empty((n, len(others)))
    for k in range(n):
        w.step(dt)
        for j, a in enumerate(others):
            d[k, j] = float(np.hypot(*(a.pos_ne_m - subject.pos_ne_m)))
    out = []
    for j, a in enumerate(others):
        x = d[:, j]
        k = np.flatnonzero((x[1:-1] <= x[:-2]) & (x[1:-1] < x[2:]) & (x[1:-1] < 2.5)) + 1
        out += [(float(i * dt), a.actor_id, float(x[i])) for i in k]
    return sorted(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="crowd")
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    warmup = load_scenario(args.scenario).scoring.warmup_s
    scored = []
    for seed in range(1, args.seeds + 1):
        mins = closest_approaches(args.scenario, seed)
        print(seed, " ".join(f"{t:.1f}s:{i}:{m:.2f}m" for t, i, m in mins))
        scored += [m for t, _, m in mins if t > warmup]
    a = np.array(scored)
    if not len(a):
        print("no encounters under 2.5 m after the warm-up")
        return
    print(
        f"after the {warmup:.0f} s warm-up: {len(a)} encounters, median {np.median(a):.2f} m, "
        f"under 0.5 m {np.mean(a < 0.5):.1%}, under 1 m {np.mean(a < 1.0):.1%}"
    )


if __name__ == "__main__":
    main()
