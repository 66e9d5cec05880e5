"""chasecam's multi-target tracker beside Stone Soup's, on the same exported observations.

    .venv/bin/python benchmarks/bench_tracker.py            # 1, 10, 100 targets
    .venv/bin/python benchmarks/bench_tracker.py --quick    # shorter sequences
    .venv/bin/python benchmarks/bench_tracker.py --stages   # where a step's time goes

Both trackers, in one process, get identical observation sequences written by
:mod:`chasecam.bench.recorder` and read back from the file:

- 1 target: a closed-loop run of the walk scenario (rendered camera, colour detector,
  localiser), exported with its truth;
- 10 targets: simulator walkers observed at 10 Hz with 0.3 m noise, p_detect 0.95 and
  2 false observations per step (each starts a tentative track: ~17 live tracks);
- 10 targets without false observations (≤ 10 live tracks);
- 100 targets × 100 observations: 100 walkers, each detected every step.

Stone Soup is set up as its tutorials do: per-axis ConstantVelocity (same q = σ_a²),
KalmanPredictor/KalmanUpdater, DistanceHypothesiser with the Mahalanobis measure (same
χ²₃ gate), GNNWith2DAssignment, MultiMeasurementInitiator (3 points) and
UpdateTimeDeleter (same coast time). Printed per case: mean step time of each tracker
(chasecam's core ``step_arrays``; building the Track messages is shown separately),
their ratio, and each tracker's position RMSE (tracks matched to truth within 5 m) and
mean OSPA (c = 5 m, p = 2) over the steps after the first second.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import chi2

from chasecam.bench.mot import RunCapture, ospa
from chasecam.bench.recorder import RecordedStep, load, save, synthetic_recording
from chasecam.tracking import MultiTargetTracker, TrackerConfig

SIGMA_A = 3.0
GATE_PROB = 0.999
COAST_S = 3.0
CUTOFF_M = 5.0


def record_walk(path: Path, duration_s: float) -> None:
    """Run the walk scenario closed-loop and export its observations with truth."""
    from chasecam.app.run_sim import run
    from chasecam.app.scenario import load_scenario

    box: dict[str, RunCapture] = {}
    run(
        load_scenario("walk"),
        1,
        duration_s,
        on_start=lambda bus, comp: box.setdefault("c", RunCapture(bus)),
    )
    save(box["c"].recorder.steps, path)


def accuracy(truth: list[np.ndarray], est: list[np.ndarray], skip: int) -> tuple[float, float]:
    """(position RMSE over matched pairs, mean OSPA) for per-step point sets (K, 3)/(H, 3)."""
    sq: list[float] = []
    osp: list[float] = []
    for t, e in list(zip(truth, est, strict=True))[skip:]:
        osp.append(ospa(t, e, CUTOFF_M))
        if len(t) and len(e):
            d = np.linalg.norm(t[:, None] - e[None], axis=2)
            r, c = linear_sum_assignment(np.minimum(d, CUTOFF_M))
            ok = d[r, c] < CUTOFF_M
            sq.extend((d[r, c][ok] ** 2).tolist())
    return float(np.sqrt(np.mean(sq))) if sq else float("nan"), float(np.mean(osp))


def run_chasecam(
    steps: list[RecordedStep],
) -> tuple[np.ndarray, float, list[np.ndarray], float]:
    """(core step times s, mean message-building s, confirmed positions per step,
    mean live tracks per step)."""
    trk = MultiTargetTracker(
        TrackerConfig(accel_sigma_m_s2=SIGMA_A, gate_prob=GATE_PROB, max_coast_s=COAST_S)
    )
    msg = 0.0
    core = []
    out = []
    live = 0
    for s in steps:
        t0 = time.perf_counter()
        trk.step_arrays(s.stamp_s, s.z_m, s.R_m2, s.desc, s.box_px)
        t1 = time.perf_counter()
        trk.track_set()
        msg += time.perf_counter() - t1
        core.append(t1 - t0)
        out.append(trk.tracks.x[trk.tracks.confirmed, :3].copy())
        live += len(trk.tracks)
    return np.array(core), msg / len(steps), out, live / len(steps)


def run_stonesoup(steps: list[RecordedStep]) -> tuple[np.ndarray, list[np.ndarray]]:
    """(step times s, track positions per step) for Stone Soup's GNN tracker."""
    from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
    from stonesoup.deleter.time import UpdateTimeDeleter
    from stonesoup.hypothesiser.distance import DistanceHypothesiser
    from stonesoup.initiator.simple import MultiMeasurementInitiator
    from stonesoup.measures import Mahalanobis
    from stonesoup.models.measurement.linear import LinearGaussian
    from stonesoup.models.transition.linear import (
        CombinedLinearGaussianTransitionModel,
        ConstantVelocity,
    )
    from stonesoup.predictor.kalman import KalmanPredictor
    from stonesoup.tracker.simple import MultiTargetTracker as SSTracker
    from stonesoup.types.detection import Detection
    from stonesoup.types.state import GaussianState
    from stonesoup.updater.kalman import KalmanUpdater

    q = SIGMA_A**2
    transition = CombinedLinearGaussianTransitionModel([ConstantVelocity(q)] * 3)
    mapping = (0, 2, 4)
    default_mm = LinearGaussian(6, mapping, np.eye(3) * 0.09)

    updater = KalmanUpdater(default_mm)
    predictor = KalmanPredictor(transition)
    gate = float(np.sqrt(chi2.ppf(GATE_PROB, 3)))
    hyp = DistanceHypothesiser(predictor, updater, Mahalanobis(), missed_distance=gate)
    assoc = GNNWith2DAssignment(hyp)
    deleter = UpdateTimeDeleter(datetime.timedelta(seconds=COAST_S))
    prior = GaussianState(np.zeros((6, 1)), np.diag([1.0, 16.0, 1.0, 16.0, 1.0, 0.25]))
    initiator = MultiMeasurementInitiator(prior, deleter, assoc, updater, default_mm, min_points=3)
    t0 = datetime.datetime(2026, 1, 1)
    feed = []
    for s in steps:
        ts = t0 + datetime.timedelta(seconds=s.stamp_s)
        dets = {
            Detection(
                z.reshape(3, 1), timestamp=ts, measurement_model=LinearGaussian(6, mapping, R)
            )
            for z, R in zip(s.z_m, s.R_m2, strict=True)
        }
        feed.append((ts, dets))
    tracker = SSTracker(
        initiator=initiator, deleter=deleter, detector=feed, data_associator=assoc, updater=updater
    )
    it = iter(tracker)
    times = []
    out = []
    for _ in steps:
        a = time.perf_counter()
        _, tracks = next(it)
        times.append(time.perf_counter() - a)
        out.append(
            np.array(
                [np.ravel(t.state_vector)[list(mapping)] for t in tracks], dtype=float
            ).reshape(-1, 3)
        )
    return np.array(times), out


def case(name: str, steps: list[RecordedStep], rate_hz: float) -> None:
    """Run both trackers on ``steps`` and print the comparison line."""
    with tempfile.TemporaryDirectory() as d:  # round-trip through the export format
        p = Path(d) / f"{name}.npz"
        save(steps, p)
        steps = load(p)
    truth = [s.truth_pos_m[s.truth_visible] for s in steps]
    ours, msg, est_ours, live = run_chasecam(steps)
    theirs, est_theirs = run_stonesoup(steps)
    skip = int(rate_hz)
    rmse_o, ospa_o = accuracy(truth, est_ours, skip)
    rmse_s, ospa_s = accuracy(truth, est_theirs, skip)
    n_obs = np.mean([len(s.z_m) for s in steps])
    print(
        f"| {name} | {n_obs:.1f} | {live:.1f} | "
        f"{ours.mean() * 1e6:.0f} ({np.median(ours) * 1e6:.0f}) | "
        f"{msg * 1e6:.0f} | {theirs.mean() * 1e3:.2f} ({np.median(theirs) * 1e3:.2f}) | "
        f"{theirs.mean() / ours.mean():.0f}× ({np.median(theirs) / np.median(ours):.0f}×) | "
        f"{rmse_o:.3f} / {rmse_s:.3f} | {ospa_o:.3f} / {ospa_s:.3f} |",
        flush=True,
    )


def stages(n_targets: int, n_steps: int = 300) -> None:
    """Print the CPU time per step of each stage of ``step_arrays`` (and a cProfile top)."""
    import collections
    import cProfile
    import pstats
    from types import SimpleNamespace

    import chasecam.tracking.association as am
    import chasecam.tracking.tracker as tm

    rng = np.random.default_rng(7)
    steps = synthetic_recording(
        n_targets,
        n_steps,
        rng,
        p_detect=0.95 if n_targets == 10 else 1.0,
        clutter_per_step=2 if n_targets == 10 else 0,
    )
    acc: collections.Counter[str] = collections.Counter()

    def timed(name, f):  # type: ignore[no-untyped-def]
        def g(*a, **k):  # type: ignore[no-untyped-def]
            t0 = time.process_time()
            try:
                return f(*a, **k)
            finally:
                acc[name] += time.process_time() - t0

        return g

    saved = {n: getattr(tm, n) for n in ("associate", "linear_sum_assignment") if hasattr(tm, n)}
    methods = (
        "_clean_input",
        "_cap",
        "_lift",
        "_unclaimed",
        "_update",
        "_delete",
        "_merge_tentative",
        "_birth",
        "_finish",
    )
    saved_m = {n: getattr(tm.MultiTargetTracker, n) for n in methods}
    try:
        for n, f in saved.items():
            setattr(tm, n, timed(n, f))
        lsa = am.linear_sum_assignment
        am.linear_sum_assignment = timed("linear_sum_assignment", lsa)
        for n, f in saved_m.items():
            setattr(tm.MultiTargetTracker, n, timed(n, f))
        trk = MultiTargetTracker(TrackerConfig(accel_sigma_m_s2=SIGMA_A))
        # the compiled kernels, each timed (a copy of the shared namespace)
        trk.k = SimpleNamespace(**{n: timed("k." + n, f) for n, f in vars(trk.k).items()})
        trk.subject.update = timed("subject", trk.subject.update)  # type: ignore[method-assign]
        t0 = time.process_time()
        for s in steps:
            trk.step_arrays(s.stamp_s, s.z_m, s.R_m2, s.desc, s.box_px)
        total = time.process_time() - t0
    finally:
        am.linear_sum_assignment = lsa
        for n, f in saved.items():
            setattr(tm, n, f)
        for n, f in saved_m.items():
            setattr(tm.MultiTargetTracker, n, f)
    per = {k: v / len(steps) * 1e6 for k, v in acc.most_common()}
    print(
        f"{n_targets} targets: {total / len(steps) * 1e6:.0f} µs CPU per step (timers "
        "included; a stage includes the kernels k.* it calls, associate includes "
        "linear_sum_assignment): " + ", ".join(f"{k} {v:.0f}" for k, v in per.items())
    )
    trk = MultiTargetTracker(TrackerConfig(accel_sigma_m_s2=SIGMA_A))
    prof = cProfile.Profile()
    prof.enable()
    for s in steps:
        trk.step_arrays(s.stamp_s, s.z_m, s.R_m2, s.desc, s.box_px)
    prof.disable()
    pstats.Stats(prof).sort_stats("tottime").print_stats(12)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter sequences")
    ap.add_argument("--recording", help="a 1-target recording (.npz) instead of a walk run")
    ap.add_argument("--steps10", type=int, default=200, help="steps of the 10-target case")
    ap.add_argument(
        "--steps100",
        type=int,
        default=40,
        help="steps of the 100-target case (Stone Soup needs seconds per step there)",
    )
    ap.add_argument(
        "--stages",
        action="store_true",
        help="per-stage CPU time and cProfile of the step at 1, 10, 100 targets",
    )
    args = ap.parse_args()
    if args.stages:
        for n in (1, 10, 100):
            stages(n, 100 if n == 100 else 300)
        return 0
    n10 = 60 if args.quick else args.steps10
    n100 = 20 if args.quick else args.steps100
    rng = np.random.default_rng(7)
    if args.recording:
        walk = load(args.recording)
    else:
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "walk.npz"
            record_walk(p, 25.0 if args.quick else 45.0)
            walk = load(p)
    print(
        "| case | obs/step | tracks/step | chasecam step µs mean (median) | "
        "+ Track messages µs | "
        "Stone Soup step ms mean (median) | ratio mean (median) | "
        "position RMSE m chasecam / Stone Soup | OSPA m chasecam / Stone Soup |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    case("1 target (walk run)", walk[int(20 * 30) :] if len(walk) > 900 else walk, 30.0)
    case("10 targets", synthetic_recording(10, n10, rng, p_detect=0.95, clutter_per_step=2), 10.0)
    case(
        "10 targets, no false obs",  # own generator: the other cases' data stay as they were
        synthetic_recording(10, n10, np.random.default_rng(8), p_detect=0.95),
        10.0,
    )
    case("100 targets x 100 obs", synthetic_recording(100, n100, rng), 10.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
