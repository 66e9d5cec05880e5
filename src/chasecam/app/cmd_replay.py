"""``chasecam replay``: a recording's frames and telemetry through the pipeline again."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from chasecam.app.recording import add_record_args, record_options
from chasecam.schema import ConfigError

EPILOG = """\
examples:
  chasecam sim --scenario walk --duration 20 --record rec/
  chasecam replay rec/                          the newest recording in rec/, same config
  chasecam replay rec/20261221-120000-sim-walk --config other.yaml
  chasecam replay rec/ --detector colour-roi --record rec-replayed/
"""


def pick_recording(path: str) -> Path:
    """A recording folder, or the newest recording inside ``path``."""
    from chasecam.record import find_recordings

    found = find_recordings(path)
    if not found:
        raise ConfigError(
            f"{path}: no recording here (a recording folder holds meta.yaml; "
            "make one with 'chasecam sim --record DIR' or 'chasecam fly --record DIR')"
        )
    return found[-1]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    p = subparsers.add_parser(
        "replay",
        help="feed a recording's frames and MAVLink through the pipeline again",
        description="Feed a recording's camera frames and received MAVLink bytes through a "
        "fresh companion pipeline on the recorded clock, as fast as possible. With the "
        "recorded config (and exact frames) the tracks come out identical; with another "
        "config or detector it prints what changed.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dir", metavar="DIR", help="a recording, or a folder of them (the newest)")
    p.add_argument("--detector", default=None, metavar="NAME", help="use this detector instead")
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="deployment config layered over the recorded one (YAML, as for 'chasecam fly')",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_record_args(p, "jpeg")
    p.set_defaults(func=run_replay)


def run_replay(args: argparse.Namespace) -> int:
    """Run the replay and print the diff summary."""
    from tqdm import tqdm

    from chasecam.companion.replay import diff, recorded_config, recorded_outputs, replay
    from chasecam.companion.settings import as_data, effective
    from chasecam.record import Recorder, Recording, new_folder

    folder = pick_recording(args.dir)
    rec = Recording(folder)
    cfg = recorded_config(rec)
    if args.config:
        cfg, _ = effective(as_data(cfg), args.config, None, None, "recording")
    if args.detector:
        from chasecam.perception.registry import DETECTORS

        if args.detector not in DETECTORS and args.detector != "default":
            raise ConfigError(f"--detector {args.detector!r}: known: {', '.join(DETECTORS)}")
    opts = record_options(args)

    def make_recorder(bus, clock, config, camera):  # type: ignore[no-untyped-def]
        return Recorder(
            new_folder(args.record, "replay"),
            bus,
            clock,
            as_data(config),
            camera=camera,
            meta={"source": "replay", "replay_of": str(folder)},
            options=dataclasses.replace(opts, wait_when_full=True),
        )

    syncs = rec.syncs()
    end = float(syncs[-1]["t_s"]) if syncs else 0.0
    print(f"chasecam replay: {folder}", flush=True)
    if not rec.has_exact_frames():
        print(
            "  note: this recording holds JPEG frames only; the detector sees decoded JPEG, "
            "so tracks can differ slightly from the flight's",
            flush=True,
        )
    bar = tqdm(total=round(end, 1), unit="s", disable=args.quiet, file=sys.stderr)
    state = {"t": 0.0}

    def progress(t: float) -> None:
        if t - state["t"] >= 0.5:
            bar.update(round(t - state["t"], 1))
            state["t"] = round(t, 1)

    out = replay(
        rec,
        cfg,
        args.detector,
        make_recorder if opts is not None else None,
        progress,
    )
    bar.close()
    recorded = recorded_outputs(rec)
    print(f"  {out.inputs} inputs, {out.frames} frames ({out.missing_frames} missing)")
    for line in diff(recorded, out):
        print("  " + line)
    if rec.truncated:
        print("  recording cut off: " + "; ".join(rec.truncated))
    return 0
