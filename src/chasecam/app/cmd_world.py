"""``chasecam world``: serve a scenario's camera view for a vehicle flying over MAVLink.

The world watches any MAVLink vehicle (``chasecam sitl`` or ArduPilot's own SITL), places
the scenario's world at its home, and serves what its camera sees as an IP camera does
(MJPEG over HTTP, capture time in each part): the companion cannot tell it from a drone.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from chasecam.schema import ConfigError

if TYPE_CHECKING:
    from chasecam.bus import Bus
    from chasecam.record import Recorder

EPILOG = """\
examples:
  chasecam sitl --no-world --out udpout:127.0.0.1:14560 &
  chasecam world --vehicle udpin:127.0.0.1:14560 --scenario walk --truth run.truth.jsonl
  chasecam world --vehicle tcp:127.0.0.1:5762 --scenario walk     (ArduPilot's SITL)
  chasecam world --vehicle udpin:127.0.0.1:14560 --scenario walk --record recordings/
  chasecam score recordings/                  the same metrics, from the recording
then open http://127.0.0.1:8090/camera.mjpg (or give it to the companion's --camera).
"""


def parse_hostport(text: str, what: str = "--http") -> tuple[str, int]:
    """``HOST:PORT`` → (host, port); ConfigError saying what is expected."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ConfigError(f"{what} must be HOST:PORT (e.g. 127.0.0.1:8090), got {text!r}")
    return host, int(port)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``world`` subcommand."""
    p = subparsers.add_parser(
        "world",
        help="serve a scenario's camera (MJPEG over HTTP) for a vehicle flying over MAVLink",
        description="Watch a MAVLink vehicle's reported pose, render the scenario's camera "
        "view in real time and serve it as an IP camera (MJPEG over HTTP, each part stamped "
        "with its capture time); optionally write the ground truth for 'chasecam score'.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--vehicle",
        required=True,
        metavar="URL",
        help="pymavlink connection string: udpin:0.0.0.0:14560, tcp:127.0.0.1:5762, ...",
    )
    p.add_argument("--scenario", default="walk", help="scenario name or YAML (default: walk)")
    p.add_argument(
        "--http",
        default="127.0.0.1:8090",
        metavar="HOST:PORT",
        help="where to serve /camera.mjpg and /snapshot.jpg (default 127.0.0.1:8090)",
    )
    p.add_argument("--truth", default=None, metavar="FILE", help="write ground truth (JSONL)")
    p.add_argument(
        "--record",
        default=None,
        metavar="DIR",
        help="record the world's truth into a new folder under DIR, on its own channels "
        "(MCAP, as 'chasecam sim --record'): 'chasecam score DIR' scores the run from it",
    )
    p.add_argument(
        "--seed", type=int, default=None, help="world seed (default: the scenario's seed)"
    )
    p.add_argument("--jpeg-quality", type=int, default=85, help="JPEG quality 1-100 (default 85)")
    p.add_argument("--quiet", action="store_true", help="print only the URL and errors")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the world until SIGINT/SIGTERM."""
    from chasecam.app.scenario import load_scenario, resolve
    from chasecam.bus import Bus
    from chasecam.sim.world_camera import WorldCamera, WorldProcess

    sc = load_scenario(args.scenario)
    seed = sc.seed if args.seed is None else args.seed
    host, port = parse_hostport(args.http)
    if not 1 <= args.jpeg_quality <= 100:
        raise ConfigError(f"--jpeg-quality must be 1..100, got {args.jpeg_quality}")
    cam = WorldCamera(sc.actors, sc.camera, sc.world, seed)
    bus = Bus() if args.record else None
    try:
        proc = WorldProcess(
            args.vehicle,
            cam,
            host,
            port,
            args.truth,
            header={"scenario": sc.name, "seed": seed},
            jpeg_quality=args.jpeg_quality,
            bus=bus,
        )
    except OSError as exc:
        raise ConfigError(f"--http {args.http}: cannot listen: {exc}") from exc
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    stop = {"now": False}

    def _stop(*_: object) -> None:
        stop["now"] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    recorder = None
    if bus is not None:
        recorder = _start_recording(args, bus, sc.name, seed, resolve(args.scenario))
    proc.start()
    print(
        f"chasecam world: camera {proc.url} (scenario {sc.name!r}, seed {seed}, "
        f"vehicle {args.vehicle}" + (f", truth {args.truth}" if args.truth else "") + ")",
        flush=True,
    )
    said_origin = False

    def should_stop() -> bool:
        nonlocal said_origin
        if not said_origin and proc.watch.origin is not None and not args.quiet:
            lat, lon, alt = proc.watch.origin
            print(
                f"chasecam world: world placed at the vehicle's {proc.watch.origin_source} "
                f"{lat:.7f},{lon:.7f} alt {alt:.1f} m",
                flush=True,
            )
            said_origin = True
        return stop["now"]

    try:
        proc.run(should_stop)
    finally:
        proc.close()
        if recorder is not None:
            span = proc.capture_unix_s
            recorder.close(
                {  # what 'chasecam score TRUTH' takes from the truth file, for 'score DIR'
                    "metrics": {"mode": "world", "sim_duration_s": proc.truth_end_s},
                    "wall_s": 0.0 if span is None else span[1] - span[0],
                }
            )
            if not args.quiet:
                print(f"chasecam world: recorded {recorder.folder}", file=sys.stderr, flush=True)
        if not args.quiet:
            print(f"chasecam world: stopped; {proc.stats.summary()}", file=sys.stderr, flush=True)
    return 0


def _start_recording(
    args: argparse.Namespace, bus: Bus, scenario: str, seed: int, scenario_file: Path
) -> Recorder:
    """A recorder of the world's truth channels in a new folder under ``--record``."""
    from chasecam.clock import RealClock
    from chasecam.record import Recorder, RecordOptions, new_folder

    return Recorder(
        new_folder(args.record, f"world-{scenario}"),
        bus,
        RealClock(),
        {"vehicle": args.vehicle, "scenario": scenario, "seed": seed},
        meta={"source": "world", "scenario": scenario, "seed": seed, "vehicle": args.vehicle},
        files={"scenario.yaml": scenario_file},
        options=RecordOptions(video="none"),  # the frames are the camera's to record
    )
