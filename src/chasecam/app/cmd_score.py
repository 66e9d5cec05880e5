"""``chasecam score``: a simulated run's metrics recomputed from its recording alone."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from chasecam.schema import ConfigError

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
    if rec.meta.get("source") != "sim":
        raise ConfigError(f"{folder}: not a simulated run (only those carry ground truth)")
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

    bus = Bus()
    scorer = Scorer(
        bus, sc.chase, sc.envelope, sc.ground.target_height_m, sc.scoring.warmup_s, ground_fn
    )
    topics = {t.name: t for t in (T.TRACKS, T.TRUTH_FRAME, T.TRUTH_WORLD, T.TRUTH_SETPOINT_RX)}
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
        help="recompute a simulated run's metrics from its recording",
        description="Recompute the metrics 'chasecam sim --json' prints from a recording "
        "alone: its truth channels and tracks through the same scorer.",
    )
    p.add_argument("dir", metavar="DIR", help="a recording, or a folder of them (the newest)")
    p.add_argument("--json", metavar="PATH", default=None, help="also write them as JSON")
    p.set_defaults(func=run_score)


def run_score(args: argparse.Namespace) -> int:
    """Print the recomputed metrics."""
    from chasecam.app.cmd_replay import pick_recording

    folder = pick_recording(args.dir)
    m = score_recording(folder)
    width = max(len(k) for k in m)
    print(f"chasecam score: {folder}")
    for k, v in m.items():
        print(f"  {k:{width}s}  {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(m, indent=2) + "\n")
    return 0
