"""How close the crowd's pedestrians pass each other (prints numbers; not a test).

Steps the scenario's world alone (no vehicle, no camera), seeded as the closed loop seeds
it (``sim/lockstep.py``: the first of four child streams of the run's seed), and lists every
closest approach under 2.5 m between two modelled pedestrians (walker, runner, crosser),
centre to centre on the ground: the look-alikes' passes of the subject and their passes of
each other. The summary counts those after the scenario's warm-up, separately for the pairs
with the subject and the pairs of look-alikes: how many, the closest, the median, and the
shares under 0.5 m (closer than two 0.5 m wide bodies can be), under 0.7 m (the default
personal radius, ``actors[].personal_radius_m``) and under 1 m.

Usage: ``python benchmarks/bench_crowd_encounters.py [--scenario crowd] [--seeds 20]``
"""

from __future__ import annotations

import argparse

import numpy as np

from chasecam.app.scenario import load_scenario
from chasecam.sim.world import World

PEDESTRIANS = ("walker", "runner", "crosser")


def closest_approaches(name: str, seed: int) -> list[tuple[float, int, int, float]]:
    """(time s, actor id, actor id, distance m) of each pedestrian pair's passes under 2.5 m.

    The first id is the lower; the subject's passes have the subject's id among the two.
    """
    sc = load_scenario(name)
    r_world = np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[0])
    w = World(list(sc.actors), r_world, sc.world)
    dt = 1.0 / sc.camera.fps / 3.0
    n = int(sc.duration_s / dt)
    peds = [a for a in w.actors if a.cfg.motion in PEDESTRIANS]
    if len(peds) < 2:
        return []
    pos = np.empty((n, len(peds), 2))
    for k in range(n):
        w.step(dt)
        for j, a in enumerate(peds):
            pos[k, j] = a.pos_ne_m
    out = []
    for i in range(len(peds)):
        for j in range(i + 1, len(peds)):
            x = np.hypot(*(pos[:, j] - pos[:, i]).T)
            k = np.flatnonzero((x[1:-1] <= x[:-2]) & (x[1:-1] < x[2:]) & (x[1:-1] < 2.5)) + 1
            out += [(float(m * dt), peds[i].actor_id, peds[j].actor_id, float(x[m])) for m in k]
    return sorted(out)


def _summary(label: str, d: list[float]) -> str:
    a = np.array(d)
    if not len(a):
        return f"{label}: no encounters under 2.5 m"
    return (
        f"{label}: {len(a)} encounters, closest {a.min():.2f} m, median {np.median(a):.2f} m, "
        f"under 0.5 m {np.mean(a < 0.5):.1%}, under 0.7 m {np.mean(a < 0.7):.1%}, "
        f"under 1 m {np.mean(a < 1.0):.1%}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="crowd")
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    warmup = sc.scoring.warmup_s
    subject_id = next((k + 1 for k, a in enumerate(sc.actors) if a.is_subject), -1)
    with_subject: list[float] = []
    others: list[float] = []
    for seed in range(1, args.seeds + 1):
        mins = closest_approaches(args.scenario, seed)
        print(seed, " ".join(f"{t:.1f}s:{i}-{j}:{m:.2f}m" for t, i, j, m in mins))
        for t, i, j, m in mins:
            if t > warmup:
                (with_subject if subject_id in (i, j) else others).append(m)
    print(f"after the {warmup:.0f} s warm-up, {args.seeds} seeds:")
    print(_summary("  passes of the subject", with_subject))
    print(_summary("  look-alikes passing each other", others))
    print(_summary("  all pedestrian pairs", with_subject + others))


if __name__ == "__main__":
    main()
