"""The ``chasecam`` command line."""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import math
import sys
from pathlib import Path
from typing import Any

from chasecam import __version__
from chasecam.app.recording import add_record_args, record_options
from chasecam.schema import ConfigError

# Modules that add subcommands: each has ``register(subparsers)`` which adds its parser
# and sets ``func`` (taking the parsed args, returning an exit code).
PLUGINS: list[str] = [
    "chasecam.app.cmd_bench",
    "chasecam.app.cmd_calibrate",
    "chasecam.app.cmd_detect",
    "chasecam.app.cmd_fly",
    "chasecam.app.cmd_logs",
    "chasecam.app.cmd_render",
    "chasecam.app.cmd_replay",
    "chasecam.app.cmd_score",
    "chasecam.app.cmd_sitl",
    "chasecam.app.cmd_world",
]

EPILOG = """\
examples:
  chasecam sim                                  simulated chase of the 'walk' scenario
  chasecam sim --scenario walk --seed 1 --json m.json
  chasecam scenarios                            list the scenarios that can be run
"""


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from chasecam.app import scenario as sc

    for name, path in sorted(sc.available().items()):
        try:
            desc = sc.load_scenario(str(path)).description
        except ConfigError as exc:
            desc = f"(invalid: {exc})"
        print(f"{name:16s} {desc}")
    return 0


def _sim_fleet(args: argparse.Namespace, scenario: Any, seed: int, duration: float) -> int:
    """A fleet scenario (``vehicles:``): every vehicle's metrics and the fleet's."""
    from chasecam.app.run_fleet import run_fleet

    if args.record or args.web is not None:
        raise ConfigError("--record and --web are not built for fleet scenarios yet")
    n = 1 + len(scenario.vehicles)
    if not args.quiet:
        print(
            f"chasecam sim: fleet scenario {scenario.name!r} ({n} vehicles), seed {seed}, "
            f"{duration:.0f} s simulated",
            flush=True,
        )
    metrics, fleet, _ = run_fleet(scenario, seed, duration)
    out = {"fleet": fleet.as_dict(), "vehicles": [m.as_dict() for m in metrics]}
    if not args.quiet:
        for m in metrics:
            print(
                f"  {m.scenario:24s} in frame {m.in_frame_pct:5.1f} %  framing "
                f"{m.framing_error_median:.4f}  standoff {m.standoff_error_rms_m:.2f} m  "
                f"geolocation {m.geolocation_rmse_m:.2f} m  fence {m.fence_violations}"
            )
        print(
            f"  fleet: min separation {fleet.min_separation_m:.1f} m "
            f"({fleet.separation_violations} samples below {scenario.fleet.min_separation_m:g} m),"
            f" subject in at least one frame {fleet.any_in_frame_pct:.1f} %"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


def _with_phone(scenario: Any, phone: float | None) -> Any:
    """``--phone``: the subject carries a phone sending GLOBAL_POSITION_INT (as QGC's
    follow-me does for ArduPilot) with ``phone`` m of noise (an enabled phone keeps its own
    noise and glitch). The follow-me baselines need one (run_sim says so without it)."""
    b = scenario.world.beacon
    if phone is not None:
        if not (math.isfinite(phone) and 0.0 <= phone <= 100.0):
            raise ConfigError(f"--phone: noise must be 0–100 m, got {phone}")
        b = dataclasses.replace(
            b,
            enabled=True,
            message="global_position_int",
            noise_m=b.noise_m if b.enabled else phone,
        )
        comp = scenario.companion
        if comp.beacon_sysid < 0:
            comp = dataclasses.replace(comp, beacon_sysid=0)
        scenario = dataclasses.replace(
            scenario,
            world=dataclasses.replace(scenario.world, beacon=b),
            companion=comp,
        )
    return scenario


def _cmd_sim(args: argparse.Namespace) -> int:
    from chasecam.app import scenario as sc
    from chasecam.app.run_sim import RecordRequest, Status, run
    from chasecam.app.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.mode is not None:
        scenario = sc.with_mode(scenario, args.mode)
    if args.no_operator:  # nobody taps: the companion's subject policy chooses
        from chasecam.sim.operator import OperatorConfig

        scenario = dataclasses.replace(scenario, operator=OperatorConfig())
    scenario = _with_phone(scenario, args.phone)
    seed = scenario.seed if args.seed is None else args.seed
    duration = scenario.duration_s if args.duration is None else args.duration
    if not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration must be a positive number of seconds, got {duration}")
    if args.web is not None:
        return _sim_web(args, scenario, seed, duration)
    if scenario.vehicles:
        return _sim_fleet(args, scenario, seed, duration)
    tty = sys.stdout.isatty()

    def show(s: Status) -> None:
        if args.quiet:
            return
        line = (
            f"t={s.t_s:6.1f}/{s.duration_s:.0f}s  {s.state:9s} in-frame {s.in_frame_pct:5.1f}%"
            f"  setpoints {s.setpoints:5d}  {s.reason[:40]}"
        )
        if tty:
            print("\r" + line.ljust(110), end="", flush=True)
        elif int(round(s.t_s)) % 10 == 0:
            print(line, flush=True)

    if not args.quiet:
        print(
            f"chasecam sim: scenario {scenario.name!r}, seed {seed}, {duration:.0f} s simulated",
            flush=True,
        )
    opts = record_options(args)
    req = None
    if opts is not None:
        # lockstep: the simulation waits for the disk rather than drop a record
        opts = dataclasses.replace(opts, wait_when_full=True)
        req = RecordRequest(Path(args.record), opts, sc.resolve(args.scenario))
    metrics, companion, _ = run(scenario, seed, duration, on_status=show, record=req)
    if tty and not args.quiet:
        print()
    m = metrics.as_dict()
    if not args.quiet:
        print("\n── summary " + "─" * 50)
        width = max(len(k) for k in m)
        for k, v in m.items():
            print(f"  {k:{width}s}  {v}")
        warnings = [e for e in companion.events if e.severity != "info"]
        if warnings:
            print(f"  events: {len(warnings)} warnings/errors, last: {warnings[-1].text}")
    if args.json:
        Path(args.json).write_text(json.dumps(m, indent=2) + "\n")
        if not args.quiet:
            print(f"metrics written to {args.json}")
    if req is not None and req.recorder is not None:
        rec = req.recorder
        if not args.quiet:
            print(f"recorded to {rec.folder} ({rec.dropped} records dropped)")
    return 0


def _sim_web(args: argparse.Namespace, scenario: Any, seed: int, duration: float) -> int:
    """``chasecam sim --web``: the closed loop at real-time pace, with the page."""
    import signal

    from chasecam.app.cmd_fly import start_web
    from chasecam.app.realtime import PacedSim

    if not (math.isfinite(args.speed) and 0.1 <= args.speed <= 20):
        raise ConfigError(f"--speed must be within 0.1..20, got {args.speed}")
    sim = PacedSim(scenario, seed, mode_changes=args.mode_changes)
    sim.operator.attach_camera("")
    server = start_web(args, sim.operator, sim.commands)
    signal.signal(signal.SIGINT, lambda *_: sim.stop())
    signal.signal(signal.SIGTERM, lambda *_: sim.stop())
    print(
        f"chasecam sim --web: scenario {scenario.name!r}, seed {seed}, {duration:.0f} s at "
        f"{args.speed:g}x real time (Ctrl-C stops)",
        flush=True,
    )
    try:
        sim.run(duration, args.speed)
    finally:
        server.stop()
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    p = argparse.ArgumentParser(
        prog="chasecam",
        description="chasecam: a vision-driven chase-cam for ArduPilot multirotors with a "
        "gimbal camera. It sees the subject, tracks it, decides where the camera should be and "
        "flies there through MAVLink guided setpoints. With no real drone, 'chasecam sim' "
        "runs the whole loop against the built-in simulator.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"chasecam {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser(
        "sim",
        help="run a closed-loop chase in the built-in simulator (lockstep, faster than real time)",
        description="Run the companion pipeline against the simulated vehicle, world and "
        "camera in lockstep on a simulated clock, print live status and a summary scored from "
        "ground truth.",
    )
    s.add_argument(
        "--scenario",
        default="walk",
        help="scenario name (see 'chasecam scenarios') or path to a YAML file (default: walk)",
    )
    s.add_argument(
        "--seed",
        type=int,
        default=None,
        help="random seed; the same scenario and seed give the same result "
        "(default: the scenario's seed)",
    )
    s.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="SECONDS",
        help="simulated seconds to run (default: the scenario's duration_s)",
    )
    s.add_argument(
        "--json", metavar="PATH", default=None, help="also write the metrics as JSON to PATH"
    )
    from chasecam.companion.config import FOLLOW_MODES

    s.add_argument(
        "--mode",
        choices=FOLLOW_MODES,
        default=None,
        help="what the chase follows (default: the scenario's companion.mode, vision): "
        "vision, beacon (GPS follow-me as ArduPilot's AP_Follow), fc-follow (the flight "
        "controller's FOLLOW mode), fused (camera and phone in one track)",
    )
    s.add_argument(
        "--no-operator",
        action="store_true",
        help="nobody chooses the subject on the video (default: the scenario's operator: "
        "block); the companion's tracker.subject_policy does",
    )
    s.add_argument(
        "--phone",
        type=float,
        default=None,
        metavar="NOISE_M",
        help="give the subject a phone sending GLOBAL_POSITION_INT with velocity at the "
        "scenario's beacon rate (1 Hz), NOISE_M m of GPS noise (an enabled phone keeps its "
        "noise and glitch): the beacon and fc-follow modes need one",
    )
    s.add_argument("--quiet", action="store_true", help="print nothing but errors")
    add_record_args(s, "both")
    from chasecam.app.cmd_fly import add_web_args

    add_web_args(s)
    s.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="with --web: pace, as a multiple of real time (default 1)",
    )
    s.add_argument(
        "--mode-changes",
        action="store_true",
        help="with --web: consent to mode changes (hold, RTL, land from the page)",
    )
    s.set_defaults(func=_cmd_sim)

    sc = sub.add_parser(
        "scenarios",
        help="list the available scenarios",
        description="List scenario names and what each one tests.",
    )
    sc.set_defaults(func=_cmd_scenarios)
    for module in PLUGINS:
        importlib.import_module(module).register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``chasecam`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except ConfigError as exc:
        print(f"chasecam: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("chasecam: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
