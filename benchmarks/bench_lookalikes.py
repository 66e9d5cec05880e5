"""Look-alikes: how well appearance tells the subject from its look-alikes, and the chase.

    .venv/bin/python benchmarks/bench_lookalikes.py separability --scenarios bike-lookalikes
    .venv/bin/python benchmarks/bench_lookalikes.py runs --scenarios trail-run --seeds 3

``separability`` renders a scenario's camera along the simulated chase (the closed loop,
as ``chasecam sim`` flies it), runs the colour detector on each frame and gives each
detection the identity of the truth actor whose shirt box it overlaps most (truth only).
For pairs of detections ``gap_s`` apart it takes the appearance distance
(``chasecam.tracking.appearance.distance_matrix``) of the same actor's two (positives)
and of the subject's and a look-alike's (negatives), and reports the ROC AUC (the
chance that a look-alike pair is farther apart than a same-person pair: 0.5 is chance,
1 separates them) and the distances' medians. The old descriptor (one 8-bin hue
histogram of the shirt) is computed from the same pixels, for comparison.

``runs`` flies each (scenario, seed) with the operator's choice of subject at the first
confirmed track (as ``bench_mot.py``), and prints in frame %, standoff RMS, the share of
the subject's frames with the right track flagged (truth: MOT matching within 2 m), the
subject's ID switches, MOTA, IDF1 and the pipeline's median ms per frame.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import cv2
import numpy as np

from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.bench.mot import RunCapture
from chasecam.msgs import topics as T
from chasecam.perception.colour import ColourBlobDetector
from chasecam.tracking import appearance

SHIRT_UP_M = 0.155 * 1.75  # as bench_mot: shirt centre above the body centre


def old_descriptor(image: np.ndarray, box: np.ndarray) -> np.ndarray:
    """The descriptor before body parts: the shirt's 8-bin hue histogram (red pixels)."""
    x, y, w, h = (int(round(v)) for v in box)
    roi = image[max(0, y) : y + h, max(0, x) : x + w]
    if roi.size == 0:
        return np.full(8, np.nan)
    hsv = cv2.cvtColor(roi, cv2.COLOR_BGR2HSV)
    m = ColourBlobDetector().mask(roi)
    hist = cv2.calcHist([hsv], [0], m, [8], [0, 180]).ravel()
    return hist / max(1.0, float(hist.sum()))


def auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(negative distance > positive distance) + ½ P(tie): the ROC AUC of the distance."""
    if not len(pos) or not len(neg):
        return float("nan")
    allv = np.concatenate([pos, neg])
    order = np.argsort(allv, kind="mergesort")
    ranks = np.empty(len(allv))
    ranks[order] = np.arange(1, len(allv) + 1)
    for v in np.unique(allv):  # average ranks of ties
        t = allv == v
        ranks[t] = ranks[t].mean()
    r_neg = ranks[len(pos) :].sum()
    return float((r_neg - len(neg) * (len(neg) + 1) / 2) / (len(pos) * len(neg)))


def separability(name: str, seed: int, gap_s: float, every: int, save: str = "") -> dict:
    """Descriptors of every detection matched to a truth actor, along a closed-loop run."""
    sc = load_scenario(name)
    det = ColourBlobDetector()
    rows: list[tuple[float, int, bool, np.ndarray, np.ndarray]] = []
    frames: dict[int, tuple] = {}  # seq → (stamp, detections, old descriptors)
    truths: dict[int, object] = {}
    count = [0]

    def match(seq: int) -> None:
        if seq not in frames or seq not in truths:
            return
        stamp, dets, olds = frames.pop(seq)
        tr = truths.pop(seq)
        vis = [a for a in tr.actors if a.in_image and a.in_front and a.visible_fraction > 0.8]
        for d, old in zip(dets, olds, strict=True):
            u, v = d.box_xywh_px[0] + d.box_xywh_px[2] / 2, d.box_xywh_px[1] + d.box_xywh_px[3] / 2
            hit = [
                a
                for a in vis
                if a.box_xywh_px[0] <= u <= a.box_xywh_px[0] + a.box_xywh_px[2]
                and a.box_xywh_px[1] <= v <= a.box_xywh_px[1] + a.box_xywh_px[3]
            ]
            if len(hit) == 1:  # one actor's box only: its identity is certain
                a = hit[0]
                rows.append((stamp, int(a.actor_id), bool(a.is_subject), d.descriptor, old))

    def on_start(bus, companion) -> None:  # type: ignore[no-untyped-def]
        def on_truth(tr) -> None:  # type: ignore[no-untyped-def]
            truths[tr.frame_seq] = tr
            match(tr.frame_seq)

        def on_frame(frame) -> None:  # type: ignore[no-untyped-def]
            count[0] += 1
            if count[0] % every or frame.stamp_s < sc.scoring.warmup_s:
                return
            dets = det.detect(frame).detections
            frames[frame.seq] = (
                frame.stamp_s,
                dets,
                [old_descriptor(frame.image, d.box_xywh_px) for d in dets],
            )
            match(frame.seq)

        bus.subscribe(T.TRUTH_FRAME, on_truth)
        bus.subscribe(T.FRAME, on_frame)

    run(sc, seed, None, on_start=on_start)
    if save:
        np.savez(
            save,
            t=np.array([r[0] for r in rows]),
            ids=np.array([r[1] for r in rows]),
            subject=np.array([r[2] for r in rows]),
            new=np.array([r[3] for r in rows]),
            old=np.array([r[4] for r in rows]),
        )
    return score_pairs(rows, gap_s)


def score_pairs(rows: list, gap_s: float) -> dict:
    """AUC and medians of same-person and subject-versus-look-alike distances."""
    t = np.array([r[0] for r in rows])
    ids = np.array([r[1] for r in rows])
    subj = np.array([r[2] for r in rows])
    out: dict = {"detections": len(rows)}
    for key, col in (("new", 3), ("old", 4)):
        D = np.array([r[col] for r in rows])
        D = appearance.descriptor_rows(D, len(D), D.shape[1])
        dist = appearance.distance_matrix(D, D)
        far = np.abs(t[:, None] - t[None, :]) >= gap_s
        same = (ids[:, None] == ids[None, :]) & subj[:, None] & far
        look = subj[:, None] & ~subj[None, :] & far
        pos, neg = dist[same], dist[look]
        out[key] = {
            "auc": auc(pos, neg),
            "same_median": float(np.median(pos)) if len(pos) else float("nan"),
            "lookalike_median": float(np.median(neg)) if len(neg) else float("nan"),
            "pairs_same": int(len(pos)),
            "pairs_lookalike": int(len(neg)),
        }
    return out


def closed_loop(name: str, seed: int) -> dict:
    """One run with the operator's choice at the first confirmed track, scored from truth."""
    sc = load_scenario(name)
    box: dict = {}

    def on_start(bus, companion) -> None:  # type: ignore[no-untyped-def]
        box["cap"] = RunCapture(bus, companion.select_subject, companion.tracker)

    t0 = time.perf_counter()
    metrics, companion, _ = run(sc, seed, None, on_start=on_start)
    res = box["cap"].result(
        max_dist_m=2.0, truth_up_offset_m=SHIRT_UP_M, start_s=sc.scoring.warmup_s
    )
    steps = np.array(companion.pipeline_ms)
    return dict(
        scenario=name,
        seed=seed,
        in_frame_pct=metrics.in_frame_pct,
        standoff_error_rms_m=metrics.standoff_error_rms_m,
        subject_flag_correct_pct=res.subject_flag_correct_pct,
        subject_id_switches=res.subject_id_switches,
        subject_distinct_ids=res.subject_distinct_ids,
        mota=res.mota,
        idf1=res.idf1,
        pipeline_ms_median=float(np.median(steps)) if steps.size else float("nan"),
        wall_s=time.perf_counter() - t0,
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("separability", "runs"))
    ap.add_argument("--scenarios", nargs="+", default=["bike-lookalikes"])
    ap.add_argument("--seeds", type=int, default=1, help="seeds 1..N")
    ap.add_argument("--gap-s", type=float, default=2.0, help="separability: pairs this far apart")
    ap.add_argument("--every", type=int, default=6, help="separability: every N-th frame")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--save", help="separability: save the descriptors to PREFIX_<name>_<seed>.npz")
    args = ap.parse_args()
    out = []
    for name in args.scenarios:
        for seed in range(1, args.seeds + 1):
            if args.what == "separability":
                r = {
                    "scenario": name,
                    "seed": seed,
                    **separability(
                        name,
                        seed,
                        args.gap_s,
                        args.every,
                        f"{args.save}_{name}_{seed}.npz" if args.save else "",
                    ),
                }
            else:
                r = closed_loop(name, seed)
            out.append(r)
            print(json.dumps(r), flush=True)
            if args.json:
                with open(args.json, "w") as f:
                    json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
