"""``chasecam logs``: the recordings in a folder and what happened in each."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from chasecam.schema import ConfigError

PROBLEM_STATES = {"YIELD": "yielded to the pilot/autopilot", "LOST": "subject lost"}
PROBLEM_STATES["CAMERA_LOST"] = "camera lost"


def describe(folder: Path) -> dict[str, Any]:
    """One recording's line items: duration, distance, altitude, mode times, problems."""
    from chasecam.link.tlog import summarise
    from chasecam.msgs import topics as T
    from chasecam.record import Recording

    rec = Recording(folder)
    fl = summarise(rec.tlog) if rec.tlog.is_file() else None
    problems: list[str] = list(fl.problems) if fl else []
    t0 = None
    prev = None
    for name, _, msg in rec.messages({T.SUPERVISOR.name, T.EVENT.name}):
        t0 = msg.stamp_s if t0 is None else t0
        if name == T.SUPERVISOR.name:
            if msg.state in PROBLEM_STATES and msg.state != prev:
                problems.append(
                    f"{msg.stamp_s - t0:7.1f} s  {PROBLEM_STATES[msg.state]}: {msg.reason}"
                )
            prev = msg.state
        elif msg.severity == "error" or msg.kind == "recording":
            problems.append(f"{msg.stamp_s - t0:7.1f} s  {msg.kind}: {msg.text}")
    summary = rec.summary()
    if summary is None:
        syncs = rec.syncs()
        problems.append(
            "recording did not end cleanly"
            + (f" (last sync at t={syncs[-1]['t_s']:.1f} s)" if syncs else "")
        )
    elif summary.get("dropped_records") or summary.get("dropped_frames"):
        problems.append(
            f"recorder dropped {summary['dropped_records']} records, "
            f"{summary['dropped_frames']} frames"
        )
    if rec.truncated:
        problems.extend(rec.truncated)
    return {
        "folder": folder,
        "source": rec.meta.get("source", "?"),
        "started": rec.meta.get("started", "?"),
        "duration_s": fl.duration_s if fl else 0.0,
        "distance_m": fl.distance_m if fl else 0.0,
        "max_alt_m": fl.max_alt_m if fl else float("nan"),
        "mode_s": fl.mode_s if fl else {},
        "problems": problems,
    }


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``logs`` subcommand."""
    p = subparsers.add_parser(
        "logs",
        help="list recordings: duration, distance, altitude, modes, problems",
        description="List the recordings in DIR (default ./recordings) with their duration, "
        "distance flown, highest altitude above home, time in each flight mode and the "
        "problems seen (failsafe messages, yields, subject lost, recorder drops).",
    )
    p.add_argument("dir", nargs="?", default="recordings", metavar="DIR")
    p.set_defaults(func=run_logs)


def run_logs(args: argparse.Namespace) -> int:
    """Print one block per recording."""
    from chasecam.record import find_recordings

    found = find_recordings(args.dir)
    if not found:
        raise ConfigError(f"{args.dir}: no recordings (make one with --record {args.dir})")
    for folder in found:
        d = describe(folder)
        modes = ", ".join(f"{m} {s:.0f} s" for m, s in sorted(d["mode_s"].items(), key=str))
        print(
            f"{folder.name}  [{d['source']}] {d['started']}\n"
            f"  {d['duration_s']:.1f} s, {d['distance_m']:.0f} m flown, "
            f"max {d['max_alt_m']:.1f} m above home; modes: {modes or '-'}"
        )
        for p in d["problems"][:12]:
            print(f"  ! {p}")
        if len(d["problems"]) > 12:
            print(f"  ! … {len(d['problems']) - 12} more")
    return 0
