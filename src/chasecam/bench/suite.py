"""The scenario matrix: scenarios × modes × seeds, run in parallel worker processes.

A :class:`Job` is one closed-loop run; a worker (``chasecam.app.cmd_bench.run_job``, which
knows how to load a scenario and run it: the bench sits below the app) turns it into a
:class:`RunResult` — the run's metrics from the scorer, and its time series captured from
the bus by a :class:`SeriesRecorder` (truth, the companion's subject track and its
setpoints, downsampled) for the plots. A run that cannot happen is a result too, with its
reason: a mode the companion refuses (``refused``), a scenario whose data are absent
(``unavailable``), or a crash (``error``).

``quick`` is a chosen few scenarios, shortened, seed 1 (under 10 minutes on a 2-core
machine with all four modes built); ``full`` is every shipped scenario × every mode ×
seeds 1–5, each at its own duration.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chasecam.bus import Bus
from chasecam.msgs import Setpoint, TrackSet
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, WorldTruth
from chasecam.schema import ConfigError

from .losses import VISIBLE_MIN

STATUSES = ("ok", "refused", "unavailable", "error")


@dataclass(frozen=True)
class Job:
    """One run of the matrix: ``duration_s`` None means the scenario's own."""

    scenario: str
    mode: str
    seed: int
    duration_s: float | None = None
    warmup_s: float | None = None  # None: the scenario's scoring.warmup_s


@dataclass(frozen=True)
class SuiteSpec:
    """A named suite: which scenarios (None: every shipped one), seeds 1..``seeds``, and
    per-scenario durations (s; absent: the scenario's own)."""

    name: str
    scenarios: tuple[str, ...] | None
    seeds: int
    duration_s: dict[str, float] = field(default_factory=dict)
    doc: str = ""


# Durations: the 20 s warm-up plus 35–45 s scored; beacon-glitch must reach its jump
# (40–45 s) and its aftermath. With the four modes built this is 24 runs of about 25 s of
# CPU each: ~5 minutes on two idle cores.
QUICK = SuiteSpec(
    "quick",
    ("walk", "run", "bike", "ski", "car", "beacon-glitch"),
    1,
    {"walk": 55.0, "run": 55.0, "bike": 55.0, "ski": 55.0, "car": 55.0, "beacon-glitch": 65.0},
    "walk, run, bike, ski, car and beacon-glitch, 55 s each (beacon-glitch 65 s), seed 1",
)
FULL = SuiteSpec(
    "full",
    None,
    5,
    {},
    "every shipped scenario at its own duration, seeds 1-5",
)
SUITES = {s.name: s for s in (QUICK, FULL)}


def plan(
    suite: SuiteSpec,
    shipped: Sequence[str],
    modes: Sequence[str],
    seeds: int | None = None,
    scenarios: Sequence[str] | None = None,
    duration_s: float | None = None,
) -> list[Job]:
    """The suite's jobs, scenario-major, then mode, then seed.

    ``scenarios`` and ``seeds`` replace the suite's; ``duration_s`` replaces every
    duration. A name not in ``shipped`` is a ConfigError naming it.
    """
    names = list(scenarios) if scenarios else list(suite.scenarios or shipped)
    unknown = [s for s in names if s not in shipped]
    if unknown:
        raise ConfigError(
            f"--scenarios: unknown scenario(s) {', '.join(unknown)}; known: {', '.join(shipped)}"
        )
    n = suite.seeds if seeds is None else seeds
    if n < 1:
        raise ConfigError(f"--seeds must be at least 1, got {n}")
    return [
        Job(sc, mode, seed, duration_s if duration_s is not None else suite.duration_s.get(sc))
        for sc in names
        for mode in modes
        for seed in range(1, n + 1)
    ]


@dataclass
class Series:
    """A run's time series for the plots (all times on the simulated clock, s).

    ``world_*`` at ``WORLD_HZ``: the true vehicle and subject (north, east, m); ``frame_*``
    every scored or unscored frame: in the image, framed (visible), framing error (NaN
    when behind the camera); ``est_*`` at ``TRACK_HZ``: the companion's subject track's
    position (n, e) and its horizontal covariance (2 × 2, m²); ``sp_*``: the setpoints the
    companion published (n, e) at ``TRACK_HZ``.
    """

    world_t: NDArray[np.float64]
    vehicle_ne: NDArray[np.float64]
    subject_ne: NDArray[np.float64]
    frame_t: NDArray[np.float64]
    in_image: NDArray[np.bool_]
    framed: NDArray[np.bool_]
    framing_err: NDArray[np.float64]
    est_t: NDArray[np.float64]
    est_ne: NDArray[np.float64]
    est_cov_ne: NDArray[np.float64]
    sp_t: NDArray[np.float64]
    sp_ne: NDArray[np.float64]
    warmup_s: float = math.nan  # scoring starts here (set by the worker)


WORLD_HZ = 5.0
TRACK_HZ = 5.0


class SeriesRecorder:
    """Subscribes to the truth topics, the tracks and the setpoints and keeps a thinned copy.

    Truth here only feeds the plots; the numbers in the report are the scorer's.
    """

    def __init__(self, bus: Bus) -> None:
        self._w: list[tuple[float, float, float, float, float]] = []
        self._f: list[tuple[float, bool, bool, float]] = []
        self._e: list[tuple[float, float, float, float, float, float]] = []
        self._s: list[tuple[float, float, float]] = []
        self._next_w = self._next_e = self._next_s = -math.inf
        bus.subscribe(T.TRUTH_WORLD, self._on_world)
        bus.subscribe(T.TRUTH_FRAME, self._on_frame)
        bus.subscribe(T.TRACKS, self._on_tracks)
        bus.subscribe(T.SETPOINT, self._on_setpoint)

    def _on_world(self, wt: WorldTruth) -> None:
        if wt.stamp_s < self._next_w:
            return
        subj = next((a for a in wt.actors if a.is_subject), None)
        if subj is None:
            return
        self._next_w = wt.stamp_s + 1.0 / WORLD_HZ - 1e-9
        v, s = wt.vehicle_pos_ned_m, subj.centre_ned_m
        self._w.append((wt.stamp_s, float(v[0]), float(v[1]), float(s[0]), float(s[1])))

    def _on_frame(self, ft: FrameTruth) -> None:
        subj = next((a for a in ft.actors if a.is_subject), None)
        if subj is None:
            return
        err = math.nan
        if subj.in_front:
            du = subj.centre_px[0] - ft.width_px / 2
            dv = subj.centre_px[1] - ft.height_px / 2
            err = math.hypot(du, dv) / ft.width_px
        framed = subj.in_image and subj.visible_fraction >= VISIBLE_MIN
        self._f.append((ft.stamp_s, bool(subj.in_image), bool(framed), err))

    def _on_tracks(self, ts: TrackSet) -> None:
        if ts.stamp_s < self._next_e:
            return
        trk = ts.subject()
        if trk is None:
            return
        self._next_e = ts.stamp_s + 1.0 / TRACK_HZ - 1e-9
        x, c = trk.state, trk.cov
        self._e.append(
            (
                ts.stamp_s,
                float(x[0]),
                float(x[1]),
                float(c[0, 0]),
                float(c[0, 1]),
                float(c[1, 1]),
            )
        )

    def _on_setpoint(self, sp: Setpoint) -> None:
        if sp.stamp_s < self._next_s:
            return
        self._next_s = sp.stamp_s + 1.0 / TRACK_HZ - 1e-9
        self._s.append((sp.stamp_s, float(sp.pos_ned_m[0]), float(sp.pos_ned_m[1])))

    def series(self) -> Series:
        """What was captured, as arrays."""
        w = np.array(self._w, dtype=float).reshape(-1, 5)
        f = self._f
        e = np.array(self._e, dtype=float).reshape(-1, 6)
        s = np.array(self._s, dtype=float).reshape(-1, 3)
        cov = np.stack([e[:, 3], e[:, 4], e[:, 4], e[:, 5]], axis=1).reshape(-1, 2, 2)
        return Series(
            world_t=w[:, 0],
            vehicle_ne=w[:, 1:3],
            subject_ne=w[:, 3:5],
            frame_t=np.array([x[0] for x in f], dtype=float),
            in_image=np.array([x[1] for x in f], dtype=bool),
            framed=np.array([x[2] for x in f], dtype=bool),
            framing_err=np.array([x[3] for x in f], dtype=float),
            est_t=e[:, 0],
            est_ne=e[:, 1:3],
            est_cov_ne=cov,
            sp_t=s[:, 0],
            sp_ne=s[:, 1:3],
        )


@dataclass
class RunResult:
    """One job's outcome: ``metrics`` (the scorer's fields) when ``status`` is ``ok``."""

    job: Job
    status: str
    reason: str = ""
    metrics: dict[str, object] | None = None
    series: Series | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0  # the worker's CPU time for the job (load-independent)

    def record(self) -> dict[str, object]:
        """The JSON record: the Metrics fields, scenario, mode, seed, status, reason."""
        rec: dict[str, object] = dict(self.metrics or {})
        rec.update(
            scenario=self.job.scenario,
            mode=self.job.mode,
            seed=self.job.seed,
            status=self.status,
            reason=self.reason,
        )
        if self.job.duration_s is not None:
            rec["duration_s"] = self.job.duration_s
        rec["job_wall_s"] = round(self.wall_s, 2)  # loading and scoring included
        rec["job_cpu_s"] = round(self.cpu_s, 2)
        return {k: _json_number(v) for k, v in rec.items()}


def _json_number(v: object) -> object:
    """NaN and infinities as null (strict JSON)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def default_jobs() -> int:
    """Worker processes by default: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_suite(
    jobs: Iterable[Job],
    worker: Callable[[Job], RunResult],
    n_jobs: int,
    on_failure: Callable[[RunResult], None] | None = None,
    progress: bool = True,
    on_result: Callable[[RunResult], None] | None = None,
) -> list[RunResult]:
    """Run every job in ``n_jobs`` spawned worker processes; the results in job order.

    ``worker`` must be a module-level function (the workers import it). A worker that
    dies is an ``error`` result, not a crash of the suite; ``on_result`` sees every result
    as it arrives (e.g. to store it), ``on_failure`` every one that is not ``ok``.
    """
    from tqdm import tqdm

    todo = list(jobs)
    if n_jobs < 1:
        raise ConfigError(f"--jobs must be at least 1, got {n_jobs}")
    results: dict[int, RunResult] = {}
    if not todo:
        return []
    # Longest first, so the last worker is not left alone with a long run.
    order = sorted(range(len(todo)), key=lambda i: -(todo[i].duration_s or 1e9))
    ctx = multiprocessing.get_context("spawn")
    bar = tqdm(total=len(todo), unit="run", disable=not progress, dynamic_ncols=True)
    ex = ProcessPoolExecutor(max_workers=min(n_jobs, max(1, len(todo))), mp_context=ctx)
    try:
        futs: dict[Future[RunResult], int] = {ex.submit(worker, todo[i]): i for i in order}
        for fut in as_completed(futs):
            i = futs[fut]
            try:
                res = fut.result()
            except Exception as exc:  # the worker process died or could not start
                res = RunResult(todo[i], "error", f"worker failed: {exc!r}")
            results[i] = res
            if on_result is not None:
                on_result(res)
            j = res.job
            bar.set_postfix_str(f"{j.scenario}/{j.mode}/{j.seed} {res.status}", refresh=False)
            bar.update(1)
            if res.status != "ok":
                if on_failure is not None:
                    on_failure(res)
                if progress:
                    bar.write(f"{j.scenario} {j.mode} seed {j.seed}: {res.status}: {res.reason}")
    except BaseException:  # Ctrl-C: drop what has not started rather than run it all
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        bar.close()
    ex.shutdown(wait=True)
    return [results[i] for i in range(len(todo))]
