"""Merged look-alikes in rendered crowd frames: found with and without blob splitting.

    .venv/bin/python benchmarks/bench_blobsplit.py --seeds 2 4 7 --duration 90

Runs the closed-loop ``crowd`` scenario and, on every third frame after 20 s in which two
actors' truth boxes touch or overlap, runs the colour detector twice on the same image:
as shipped (``split_merged=True``) and without splitting. An actor at least 30 % visible
counts as found when a detection lies within 6 px of its shirt's centre (0.345 of its
truth box below the box's top; each detection claims one actor, most visible first).
Prints per seed: actors, found by each, detections claiming nobody, and the normalised
squared error (2-D, ideal 2) of the detections that found an actor.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.msgs import topics as T
from chasecam.perception.colour import ColourBlobDetector

MATCH_PX = 6.0


def _touching(boxes: np.ndarray) -> bool:
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            ix = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
            iy = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
            if ix > -2 and iy > -2:
                return True
    return False


def _score(dets, shirts: np.ndarray, vis: np.ndarray, acc: dict[str, list[float]]) -> None:
    centres = np.array([d.centre_px for d in dets]).reshape(-1, 2)
    used: set[int] = set()
    for k in np.argsort(-vis):
        if vis[k] < 0.3:
            continue
        acc["actors"].append(1.0)
        if not len(centres):
            continue
        dist = np.linalg.norm(centres - shirts[k], axis=1)
        free = [j for j in np.argsort(dist) if j not in used and dist[j] < MATCH_PX]
        if free:
            j = int(free[0])
            used.add(j)
            e = centres[j] - shirts[k]
            acc["found"].append(1.0)
            acc["nse"].append(float(e @ np.linalg.solve(dets[j].cov_px2, e)))
    acc["spurious"].append(float(len(centres) - len(used)))


def one(seed: int, duration_s: float) -> dict[str, dict[str, list[float]]]:
    """Counts for one closed-loop crowd run (see the module docstring)."""
    detectors = {"split": ColourBlobDetector(), "plain": ColourBlobDetector(split_merged=False)}
    acc = {k: {"actors": [], "found": [], "spurious": [], "nse": []} for k in detectors}
    state = {"truth": None, "k": 0}

    def on_start(bus, companion) -> None:  # type: ignore[no-untyped-def]
        def on_truth(ft) -> None:  # type: ignore[no-untyped-def]
            state["truth"] = ft

        def on_frame(f) -> None:  # type: ignore[no-untyped-def]
            ft = state["truth"]
            if ft is None or ft.frame_seq != f.seq or f.stamp_s < 20.0:
                return
            vis = [a for a in ft.actors if a.in_image and a.box_xywh_px[2] > 0]
            boxes = np.array([a.box_xywh_px for a in vis]).reshape(-1, 4)
            if not _touching(boxes):
                return
            state["k"] += 1
            if state["k"] % 3:
                return
            shirts = np.column_stack(
                [boxes[:, 0] + boxes[:, 2] / 2, boxes[:, 1] + 0.345 * boxes[:, 3]]
            )
            frac = np.array([a.visible_fraction for a in vis])
            for name, det in detectors.items():
                _score(det.detect(f).detections, shirts, frac, acc[name])

        bus.subscribe(T.TRUTH_FRAME, on_truth)
        bus.subscribe(T.FRAME, on_frame)

    run(load_scenario("crowd"), seed, duration_s, on_start=on_start)
    return acc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[2])
    ap.add_argument("--duration", type=float, default=90.0, help="simulated s per run")
    args = ap.parse_args()
    print(
        "| seed | detector | actors ≥ 30 % visible | found | detections claiming nobody | "
        "NSE mean (median) |"
    )
    print("|---|---|---|---|---|---|")
    for seed in args.seeds:
        acc = one(seed, args.duration)
        for name in ("plain", "split"):
            a = acc[name]
            n, f = len(a["actors"]), len(a["found"])
            nse = np.array(a["nse"])
            print(
                f"| {seed} | {name} | {n} | {f} ({100.0 * f / max(n, 1):.1f} %) | "
                f"{int(sum(a['spurious']))} | {nse.mean():.2f} ({np.median(nse):.2f}) |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
