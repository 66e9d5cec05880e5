"""Perception benchmark: precision, recall, localisation error and NEES of every detector
on rendered MP4 video of the walk, run, crowd and trees scenarios, and per-frame cost.

Usage::

    python benchmarks/bench_perception.py [--dir DIR] [--seed 1] [--detectors a,b]
        [--scenarios walk,run] [--cost] [--json out.json]

Videos are rendered once into DIR (default ``.cache/perception``) by a closed-loop chase
(``chasecam.app.cmd_detect.render_eval_video``) from t = 20 s to 60 s, written with
cv2.VideoWriter and read back with cv2.VideoCapture through the grabber. Cost is the
detector's own time per frame on those 640×480 frames (wall clock, this machine).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from chasecam.app.cmd_detect import detect_source, eval_scenario, render_eval_video
from chasecam.bench.detection import read_truth, truth_path_for
from chasecam.perception.registry import DETECTORS

SCENARIOS = ("walk", "run", "crowd", "trees", "close")


def video(dirpath: Path, name: str, seed: int) -> Path:
    """The scenario's evaluation video, rendered if not there yet."""
    out = dirpath / f"{name}_s{seed}.mp4"
    if not out.exists() or not truth_path_for(out).exists():
        t0 = time.perf_counter()
        render_eval_video(
            eval_scenario(name),
            seed,
            out,
            20.0,
            60.0,
            markers=True,
            trees=(name == "trees"),
            video_hfov_deg=30.0 if name == "close" else None,
        )
        print(f"rendered {out} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return out


def cost(dirpath: Path, seed: int, names: list[str], n_frames: int = 300, repeats: int = 3) -> None:
    """Per-frame cost of each detector on 640×480 frames: median and 10th percentile.

    Frames are read from the scenario's MP4 into memory first (so decoding is not timed);
    each detector runs over them ``repeats`` times from a fresh seed and the per-frame
    times of all passes are pooled. The 10th percentile is what a frame costs when the
    shared machine is not busy elsewhere. Fiducial detectors use the ``close`` video,
    where markers are readable and the RoI search has something to follow.
    """
    import cv2
    import numpy as np

    from chasecam.msgs import Frame
    from chasecam.perception.registry import make_detector, seed_detector

    cache: dict[str, tuple[list, list]] = {}
    print("| detector | video | median ms | p10 ms | detections/frame |")
    print("|---|---|---|---|---|")
    for name in names:
        sc = "close" if name.startswith(("aruco", "apriltag")) else "walk"
        if sc not in cache:
            v = video(dirpath, sc, seed)
            cap = cv2.VideoCapture(str(v))
            imgs = []
            while len(imgs) < n_frames:
                ok, img = cap.read()
                if not ok:
                    break
                imgs.append(img)
            cap.release()
            cache[sc] = (imgs, read_truth(truth_path_for(v)))
        imgs, truth = cache[sc]
        times: list[float] = []
        hits = 0
        for _ in range(repeats):
            det = make_detector(name)
            subj = next(a for a in truth[0]["actors"] if a["is_subject"])
            seed_detector(det, imgs[0], np.asarray(subj["box_xywh_px"], float))
            for k, img in enumerate(imgs):
                f = Frame(k / 30.0, img, k + 1)
                t0 = time.perf_counter()
                ds = det.detect(f)
                times.append((time.perf_counter() - t0) * 1e3)
                hits += bool(ds.detections)
        t = np.array(times)
        print(
            f"| {name} | {sc} | {np.median(t):.3f} | {np.percentile(t, 10):.3f} | "
            f"{hits / len(t):.2f} |",
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a Markdown table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dir", default=".cache/perception")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--detectors", default=",".join(DETECTORS))
    p.add_argument("--scenarios", default=",".join(SCENARIOS))
    p.add_argument("--max-frames", type=int, default=None)
    p.add_argument("--json", default=None)
    p.add_argument(
        "--cost",
        action="store_true",
        help="only measure per-frame cost (median and 10th percentile)",
    )
    a = p.parse_args(argv)
    d = Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    if a.cost:
        cost(d, a.seed, a.detectors.split(","))
        return 0
    rows = []
    print(
        "| scenario | detector | precision | recall (≥80 % visible) | recall (any) | "
        "median err px | NEES | ms/frame |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for sc in a.scenarios.split(","):
        v = video(d, sc, a.seed)
        truth = read_truth(truth_path_for(v))
        for name in a.detectors.split(","):
            run = detect_source(str(v), name, truth, max_frames=a.max_frames, log=lambda s: None)
            m = run.metrics or {}
            m["scenario"] = sc
            rows.append(m)
            print(
                f"| {sc} | {name} | {m['precision']:.3f} | {m['recall_visible']:.3f} | "
                f"{m['recall_any']:.3f} | {m['loc_err_median_px']:.2f} | {m['nees']:.2f} | "
                f"{m['ms_per_frame']:.2f} |",
                flush=True,
            )
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
