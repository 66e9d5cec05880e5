"""``chasecam score``: a run's metrics from ground truth alone — the world's truth file of a
separate-process run, or a recording of a simulated one (``--record``).

The truth file written by ``chasecam world --truth`` (or ``chasecam sitl --scenario NAME
--truth``) is replayed through the same :class:`~chasecam.bench.Scorer` that scores
``chasecam sim``; the metrics JSON has the same fields. The companion's own subject
estimate is not in the truth file, so ``geolocation_rmse_m``, ``nees_mean``,
``velocity_rmse_m_s`` and ``nees6_mean`` stay NaN (``--tracks`` is reserved for it), as does
``pipeline_ms_median`` (the companion's timing is not the world's to know).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from chasecam.schema import ConfigError

EPILOG = """\
examples:
  chasecam score run.truth.jsonl
  chasecam score run.truth.jsonl --scenario walk --json metrics.json
  chasecam score recordings/                  the newest recording's metrics, recomputed
"""


WALL_FIELDS = ("wall_s", "realtime_factor", "pipeline_ms_median")


def score_recording(folder: Path) -> dict[str, Any]:
    """The run's metrics, by the same :class:`~chasecam.bench.Scorer` fed from the MCAP.

    The truth channels and the tracks are replayed onto a bus in the order recorded. The
    wall-clock fields (``wall_s``, ``realtime_factor``, ``pipeline_ms_median``) measure the
    live process, not the data: they come from the recording's summary (NaN if the run
    did not end cleanly).
    """
    from chasecam.app.scenario import load_scenario
    from chasecam.bench import Scorer
    from chasecam.bus import Bus
    from chasecam.msgs import topics as T
    from chasecam.record import Recording

    rec = Recording(folder)
    if rec.meta.get("source") not in ("sim", "world"):
        raise ConfigError(
            f"{folder}: not a simulated run (only 'chasecam sim --record' and 'chasecam world "
            "--record' carry ground truth)"
        )
    scen_file = folder / "scenario.yaml"
    if not scen_file.is_file():
        raise ConfigError(f"{folder}: the recording holds no scenario.yaml")
    sc = load_scenario(str(scen_file))
    ground_fn = None
    if sc.envelope.alt_reference == "terrain":
        from chasecam.sim.world.terrain import Terrain

        terrain = Terrain(sc.world)  # the scenario's terrain is no random draw

        def ground_fn(n: float, e: float) -> float:
            return float(terrain.height_m(n, e))

    from chasecam.app.run_sim import truth_fence

    bus = Bus()
    scorer = Scorer(
        bus,
        sc.chase,
        sc.envelope,
        sc.ground.target_height_m,
        sc.scoring.warmup_s,
        ground_fn,
        truth_fence=truth_fence(sc),
    )
    topics = {
        t.name: t
        for t in (T.TRACKS, T.TRUTH_FRAME, T.TRUTH_WORLD, T.TRUTH_SETPOINT_RX, T.TRUTH_BEACON_SENT)
    }
    last_t = 0.0
    for name, _, msg in rec.messages(set(topics)):
        bus.publish(topics[name], msg)
        if name == T.TRUTH_WORLD.name:
            last_t = msg.stamp_s
    summary = rec.summary() or {}
    live = summary.get("metrics", {})
    wall = float(summary.get("wall_s", math.nan))
    m = scorer.metrics(
        scenario=sc.name,
        mode=str(live.get("mode", "vision")),
        seed=int(rec.meta.get("seed", 0)),
        sim_duration_s=float(live.get("sim_duration_s", last_t)),
        wall_s=wall,
        pipeline_ms=list(summary.get("pipeline_ms", [])),
    )
    return m.as_dict()


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``score`` subcommand."""
    p = subparsers.add_parser(
        "score",
        help="score a separate-process run from the world's truth file",
        description="Replay a truth file written by 'chasecam world --truth' through the "
        "scorer of 'chasecam sim' and print (and optionally write) the same metrics.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "truth",
        metavar="TRUTH|DIR",
        help="truth file (JSONL) from chasecam world, or a recording (or a folder of them: "
        "the newest) from chasecam sim --record",
    )
    p.add_argument(
        "--scenario",
        default=None,
        help="scenario whose chase, envelope and scoring apply (default: the file's header)",
    )
    p.add_argument(
        "--tracks",
        default=None,
        metavar="FILE",
        help="reserved: the companion's subject tracks (not yet read; the estimate metrics "
        "stay NaN)",
    )
    p.add_argument("--json", metavar="PATH", default=None, help="also write the metrics as JSON")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Score the truth file."""
    import numpy as np

    from chasecam.app.scenario import load_scenario
    from chasecam.bench import Scorer
    from chasecam.bus import Bus
    from chasecam.msgs import topics as T
    from chasecam.msgs.truth import FrameTruth, SetpointReceived, WorldTruth
    from chasecam.sim.world_truth import iter_world_truth

    path = Path(args.truth)
    if path.is_dir():
        return _score_dir(args)
    if not path.is_file():
        raise ConfigError(f"truth file {path} does not exist")
    if args.tracks is not None:
        raise ConfigError("--tracks is not supported yet; score without it")
    try:
        records = list(iter_world_truth(path))
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    header = next((r for r in records if isinstance(r, dict) and r.get("type") == "header"), {})
    name = args.scenario or header.get("scenario")
    if not name:
        raise ConfigError(f"{path}: no scenario in its header; give --scenario NAME")
    sc = load_scenario(str(name))
    seed = int(header.get("seed", sc.seed))
    ground_fn = None
    if sc.envelope.alt_reference == "terrain":
        from chasecam.sim.world import World

        ground_fn = World(sc.actors, np.random.default_rng(seed), sc.world).ground_height_m
    from chasecam.app.run_sim import truth_fence

    bus = Bus()
    scorer = Scorer(
        bus,
        sc.chase,
        sc.envelope,
        sc.ground.target_height_m,
        sc.scoring.warmup_s,
        ground_fn,
        truth_fence=truth_fence(sc),
    )
    t_end = 0.0
    for r in records:
        if isinstance(r, FrameTruth):
            bus.publish(T.TRUTH_FRAME, r)
        elif isinstance(r, WorldTruth):
            t_end = max(t_end, r.stamp_s)
            bus.publish(T.TRUTH_WORLD, r)
        elif isinstance(r, SetpointReceived):
            bus.publish(T.TRUTH_SETPOINT_RX, r)
    bus.raise_errors()
    span = _capture_times(path)
    metrics = scorer.metrics(
        scenario=sc.name,
        mode="world",
        seed=seed,
        sim_duration_s=t_end,
        wall_s=span,
        pipeline_ms=[],
    )
    m = metrics.as_dict()
    if not args.quiet:
        print(f"chasecam score: {path} (scenario {sc.name!r}, {scorer.frames} frames)")
        print("\n── summary " + "─" * 50)
        width = max(len(k) for k in m)
        for k, v in m.items():
            print(f"  {k:{width}s}  {v}")
        if scorer.frames == 0:
            print("  (no frames in the file: was the vehicle's pose ever known?)")
    if args.json:
        Path(args.json).write_text(json.dumps(m, indent=2) + "\n")
        if not args.quiet:
            print(f"metrics written to {args.json}")
    return 0


def _score_dir(args: argparse.Namespace) -> int:
    """Print (and write) a recording's recomputed metrics."""
    from chasecam.app.cmd_replay import pick_recording

    folder = pick_recording(args.truth)
    m = score_recording(folder)
    if not args.quiet:
        width = max(len(k) for k in m)
        print(f"chasecam score: {folder}")
        for k, v in m.items():
            print(f"  {k:{width}s}  {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(m, indent=2) + "\n")
    return 0


def _capture_times(path: Path) -> float:
    """Wall-clock span (s) between the first and last frame's capture time."""
    first = last = None
    for line in path.read_text(encoding="utf-8").splitlines():
        if '"type": "frame"' not in line:
            continue
        try:
            t = float(json.loads(line)["capture_unix_s"])
        except (ValueError, KeyError):
            continue
        first = t if first is None else first
        last = t
    return 0.0 if first is None or last is None else last - first
