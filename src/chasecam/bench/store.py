"""Each finished suite run on disk as it arrives, so a long suite can be resumed.

``DIR/runs/<scenario>__<mode>__<seed>.json`` holds the run's record (with the job that
made it), ``DIR/series/<same>.npz`` its time series. ``--resume`` takes a run from here
when its job (scenario, mode, seed, duration, warm-up) is the same, and runs the rest.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from .suite import Job, RunResult, Series, _json_number


def _stem(job: Job) -> str:
    return f"{job.scenario}__{job.mode}__{job.seed}"


def save(out: Path, res: RunResult) -> None:
    """Write one result's record (and its series, if any) under ``out``."""
    (out / "runs").mkdir(parents=True, exist_ok=True)
    metrics = None
    if res.metrics is not None:
        metrics = {k: _json_number(v) for k, v in res.metrics.items()}
    data = {"job": dataclasses.asdict(res.job), "record": res.record(), "metrics": metrics}
    (out / "runs" / f"{_stem(res.job)}.json").write_text(json.dumps(data, indent=1) + "\n")
    if res.series is not None:
        (out / "series").mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "series" / f"{_stem(res.job)}.npz", **_arrays(res.series))


def _arrays(s: Series) -> dict[str, np.ndarray]:
    return {f.name: np.asarray(getattr(s, f.name)) for f in dataclasses.fields(s)}


def load(out: Path, job: Job) -> RunResult | None:
    """The stored result of ``job``, or None when there is none for this very job."""
    p = out / "runs" / f"{_stem(job)}.json"
    if not p.is_file():
        return None
    data = json.loads(p.read_text())
    if Job(**data["job"]) != job:
        return None
    rec = data["record"]
    metrics = data.get("metrics")
    series = None
    sp = out / "series" / f"{_stem(job)}.npz"
    if sp.is_file():
        with np.load(sp) as z:
            kw = {k: z[k] for k in z.files}
        kw["warmup_s"] = float(kw.get("warmup_s", math.nan))
        series = Series(**kw)
    if metrics is not None:  # null in JSON back to NaN, as the scorer gave it
        metrics = {k: (math.nan if v is None else v) for k, v in metrics.items()}
    return RunResult(
        job,
        str(rec["status"]),
        str(rec.get("reason", "")),
        metrics=metrics,
        series=series,
        wall_s=float(rec.get("job_wall_s") or 0.0),
        cpu_s=float(rec.get("job_cpu_s") or 0.0),
    )
