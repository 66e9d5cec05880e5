"""The tracker on real recorded movement: Stanford Drone Dataset trajectories.

    .venv/bin/python benchmarks/bench_sdd.py [--data /work/shared/data/sdd]

1. Motion model against real movement. Every annotated track (all four videos, all
   classes), resampled to 10 Hz, is fed to the tracker's constant-velocity Kalman filter
   as positions with 0.3 m Gaussian noise. After each update (from 1 s into the track),
   the 1 s and 2 s ahead predictions are compared with the annotated position: mean
   error beside a plain constant-velocity extrapolation (last noisy position plus the
   displacement over the last second), the predictions' mean NEES (2-D, ideal 2) and
   their coverage of the 95% χ²₂ region (ideal 95%). Printed for the tracker's default
   process noise and for a few others.
2. MOT on the recorded crowds (deathCircle/video2 = the roundabout, gates/video4): all
   objects observed at 10 Hz with 0.3 m noise (occluded frames give no observation),
   tracked by the multi-target tracker; motmetrics MOTA, IDF1, ID switches, and for 5
   seeds a random one of the 20 longest-lived pedestrians or bikers as the subject
   (chosen by id once its track is confirmed) with its ID switches.

The data are external (CC BY-NC-SA 3.0) and are read in place, never copied.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml
from scipy.stats import chi2

from chasecam.bench.mot import Hypotheses, evaluate
from chasecam.bench.recorder import DESC_DIM, RecordedStep
from chasecam.tracking import ConstantVelocity, MultiTargetTracker, TrackerConfig
from chasecam.tracking.kalman import kalman_update

VIDEOS = ("deathCircle/video2", "gates/video4", "hyang/video7", "quad/video1")
NOISE_M = 0.3
STEP = 3  # 30 fps → 10 Hz
DT = STEP / 30.0


def parse(root: Path, video: str) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, str]]:
    """Track id → (frames (T,), positions (T, 2) m, occluded (T,), label); lost rows dropped."""
    scene, vid = video.split("/")
    scale = float(yaml.safe_load((root / "estimated_scales.yaml").read_text())[scene][vid]["scale"])
    rows: dict[int, list[tuple[int, float, float, int]]] = defaultdict(list)
    labels: dict[int, str] = {}
    for line in (root / video / "annotations.txt").read_text().splitlines():
        p = line.split()
        if len(p) < 10 or p[6] == "1":
            continue
        tid = int(p[0])
        x = (float(p[1]) + float(p[3])) / 2 * scale
        y = (float(p[2]) + float(p[4])) / 2 * scale
        rows[tid].append((int(p[5]), x, y, int(p[7])))
        labels[tid] = p[9].strip('"')
    out = {}
    for tid, r in rows.items():
        a = np.array(sorted(r))
        out[tid] = (a[:, 0].astype(int), a[:, 1:3], a[:, 3].astype(bool), labels[tid])
    return out


def segments(frames: np.ndarray, pos: np.ndarray) -> list[np.ndarray]:
    """Contiguous 10 Hz pieces of a track, (T, 2) each."""
    keep = frames % STEP == 0
    f, p = frames[keep], pos[keep]
    cuts = np.flatnonzero(np.diff(f) != STEP) + 1
    return [s for s in np.split(p, cuts) if len(s) >= int(3.5 / DT)]


def motion_check(
    tracks: list[np.ndarray], sigma_a: float, rng: np.random.Generator
) -> dict[int, tuple[float, float, float, float]]:
    """Horizon s → (tracker mean error m, plain CV mean error m, mean NEES, 95% coverage)."""
    model = ConstantVelocity(sigma_a)
    R = np.eye(3) * NOISE_M**2
    g95 = chi2.ppf(0.95, 2)
    res: dict[int, list[tuple[float, float, float]]] = {1: [], 2: []}
    for true in tracks:
        z = true + rng.normal(0, NOISE_M, true.shape)
        x = np.array([z[0, 0], z[0, 1], 0, 0, 0, 0])
        P = np.diag([R[0, 0], R[1, 1], R[2, 2], 4.0**2, 4.0**2, 0.5**2])
        for k in range(1, len(true)):
            x, P = model.predict(x, P, DT)
            x, P, _ = kalman_update(x, P, np.array([z[k, 0], z[k, 1], 0.0]), R)
            if k * DT < 1.0:
                continue
            for h in (1, 2):
                j = k + int(round(h / DT))
                if j >= len(true):
                    continue
                xp, Pp = model.predict(x, P, float(h))
                e = xp[:2] - true[j]
                nees = float(e @ np.linalg.solve(Pp[:2, :2], e))
                back = z[k - int(round(1 / DT))]
                plain = z[k] + (z[k] - back) * h
                res[h].append(
                    (float(np.linalg.norm(e)), float(np.linalg.norm(plain - true[j])), nees)
                )
    out = {}
    for h, v in res.items():
        a = np.array(v)
        out[h] = (a[:, 0].mean(), a[:, 1].mean(), a[:, 2].mean(), float(np.mean(a[:, 2] <= g95)))
    return out


def crowd_steps(
    tracks: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, str]],
    rng: np.random.Generator,
    subject: int,
) -> list[RecordedStep]:
    """The recorded crowd as observation steps with truth, at 10 Hz."""
    by_frame: dict[int, list[tuple[int, np.ndarray, bool]]] = defaultdict(list)
    for tid, (fr, pos, occ, _) in tracks.items():
        for f, p, o in zip(fr, pos, occ, strict=True):
            if f % STEP == 0:
                by_frame[int(f)].append((tid, p, bool(o)))
    steps = []
    for f in sorted(by_frame):
        objs = by_frame[f]
        ids = np.array([o[0] for o in objs], dtype=np.int64)
        pos = np.array([[o[1][0], o[1][1], 0.0] for o in objs])
        seen = np.array([not o[2] for o in objs])
        z = pos[seen] + rng.normal(0, NOISE_M, (int(seen.sum()), 3))
        m = len(z)
        steps.append(
            RecordedStep(
                f / 30.0,
                z,
                np.tile(np.eye(3) * NOISE_M**2, (m, 1, 1)),
                np.full((m, DESC_DIM), np.nan),
                np.full((m, 4), np.nan),
                ids,
                pos,
                np.zeros_like(pos),
                np.ones(len(ids), dtype=bool),
                subject,
            )
        )
    return steps


def track_crowd(steps: list[RecordedStep], sigma_a: float) -> list[Hypotheses]:
    """Run the tracker; the operator picks the subject's track once it is confirmed.

    Reported: confirmed tracks updated within the last 0.5 s (as in bench_mot.py).
    """
    trk = MultiTargetTracker(TrackerConfig(auto_subject=False, accel_sigma_m_s2=sigma_a))
    hyps = []
    chosen = False
    for s in steps:
        trk.step_arrays(s.stamp_s, s.z_m, s.R_m2)
        if not chosen and s.subject_id in s.truth_ids.tolist():
            T = trk.tracks
            truth = s.truth_pos_m[s.truth_ids == s.subject_id][0]
            conf = np.flatnonzero(T.confirmed)
            if len(conf):
                d = np.linalg.norm(T.x[conf, :2] - truth[:2], axis=1)
                if d.min() < 1.0:
                    chosen = (
                        trk.select_subject(track_id=int(T.ids[conf[np.argmin(d)]]))[0] is not None
                    )
        T = trk.tracks
        recent = set(T.ids[(s.stamp_s - T.last_update_s) <= 0.5].tolist())
        hyps.append(Hypotheses.from_track_set(trk.track_set(), recent))
    return hyps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="/work/shared/data/sdd", help="SDD subset folder")
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.5, 0.65, 0.7, 1.0, 1.5, 3.0])
    ap.add_argument(
        "--mot-sigmas",
        type=float,
        nargs="+",
        default=[3.0, 1.0],
        help="process noise for the crowd MOT runs (3.0 is the tracker default)",
    )
    args = ap.parse_args()
    root = Path(args.data)
    if not (root / "estimated_scales.yaml").is_file():
        print(
            f"no SDD data at {root} (need estimated_scales.yaml and <scene>/<video>/"
            "annotations.txt); pass --data",
            file=sys.stderr,
        )
        return 2
    parsed = {v: parse(root, v) for v in VIDEOS if (root / v / "annotations.txt").is_file()}
    pieces = [
        s for tr in parsed.values() for fr, pos, _, _ in tr.values() for s in segments(fr, pos)
    ]
    print(
        f"motion model: {len(pieces)} track pieces of ≥ 3.5 s from {len(parsed)} videos, "
        f"{NOISE_M} m noise, 10 Hz"
    )
    print(
        "| σ_a m/s² | horizon | tracker CV mean error m | plain CV mean error m | "
        "mean NEES (ideal 2) | 95% coverage |"
    )
    print("|---|---|---|---|---|---|")
    for sa in args.sigmas:
        r = motion_check(pieces, sa, np.random.default_rng(0))
        for h, (e, p, n, c) in r.items():
            print(f"| {sa} | {h} s | {e:.3f} | {p:.3f} | {n:.2f} | {100 * c:.1f}% |", flush=True)
    print("\nMOT on recorded crowds (0.3 m noise, 10 Hz, occluded frames unobserved)")
    print("| video | σ_a m/s² | seed | MOTA | IDF1 | ID switches | subject | subject ID switches |")
    print("|---|---|---|---|---|---|---|---|")
    for video, sa in [
        (v, sa) for sa in args.mot_sigmas for v in ("deathCircle/video2", "gates/video4")
    ]:
        if video not in parsed:
            continue
        tracks = parsed[video]
        people = [t for t, (_, _, _, lab) in tracks.items() if lab in ("Pedestrian", "Biker")]
        cands = sorted(people, key=lambda t: -len(tracks[t][0]))[:20]  # the longest-lived
        for seed in range(1, 6):
            rng = np.random.default_rng(seed)
            subject = int(rng.choice(cands))
            steps = crowd_steps(tracks, rng, subject)
            r = evaluate(steps, track_crowd(steps, sa), max_dist_m=2.0)
            print(
                f"| {video} | {sa} | {seed} | {r.mota:.3f} | {r.idf1:.3f} | {r.id_switches} | "
                f"{subject} ({tracks[subject][3]}) | {r.subject_id_switches} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
