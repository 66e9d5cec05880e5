"""``chasecam fly`` and ``chasecam config``: the companion on a real drone (or a rehearsal).

The wiring lives in :mod:`chasecam.companion.live`; this module only reads the layered
configuration (:mod:`chasecam.companion.settings`) and the command line.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from typing import Any

from chasecam.app import realtime_process
from chasecam.app.recording import add_record_args, record_options
from chasecam.schema import ConfigError

FLY_EPILOG = """\
examples:
  chasecam fly --connect /dev/ttyAMA0,921600 --camera /dev/video0 --config drone.yaml
  chasecam fly --connect udpin:0.0.0.0:14550 --camera rtsp://192.168.144.25:8554/main
  rehearsal against the built-in simulator, as two processes:
    chasecam sitl --scenario walk --out udpout:127.0.0.1:14550     (vehicle + world camera)
    chasecam fly --scenario walk --connect udpin:0.0.0.0:14550 \\
                 --camera http://127.0.0.1:8090/camera.mjpg --set consent.takeoff=true --web
  --web serves the operator's page (video, map, HUD, controls) on 127.0.0.1:8080 and prints
  its URL with a fresh token; --web 0.0.0.0:8080 serves the field network.

By default chasecam never arms, takes off or changes mode: arm, take off and switch the
flight controller to GUIDED to engage it; any other mode yields at once; GUIDED again
re-engages. 'consent.takeoff: true' in the config lets it take off by itself.
Settings: defaults < --scenario < --config FILE < CHASECAM_SECTION__KEY environment
variables < --set / named flags. 'chasecam config --print' shows the effective values.
"""


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", default=None, help="deployment config (YAML)")
    p.add_argument(
        "--scenario",
        default=None,
        metavar="NAME",
        help="start from a scenario's companion settings (camera lens, chase, tracker, "
        "envelope) to rehearse against 'chasecam sitl --scenario NAME'",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one key, e.g. --set chase.altitude_m=15 (repeatable)",
    )
    p.add_argument("--connect", metavar="URL", default=None, help="= --set connection.url=URL")
    p.add_argument("--camera", metavar="URI", default=None, help="= --set camera.uri=URI")


def add_web_args(p: argparse.ArgumentParser) -> None:
    """``--web [HOST:PORT]`` and ``--web-allow-host NAME``."""
    p.add_argument(
        "--web",
        nargs="?",
        const="127.0.0.1:8080",
        default=None,
        metavar="HOST:PORT",
        help="serve the operator's page (default 127.0.0.1:8080; 0.0.0.0:8080 for the field "
        "network); prints its URL with the access token and a read-only viewer URL",
    )
    p.add_argument(
        "--web-allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="a host name the page may be reached by besides its address (repeatable)",
    )


def start_web(args: argparse.Namespace, operator: Any, commands: Any) -> Any:
    """Start the page if asked; prints the URLs as Jupyter does."""
    if args.web is None:
        return None
    from chasecam.web import serve

    try:
        server = serve(operator, commands, args.web, tuple(args.web_allow_host))
    except (ValueError, OSError) as exc:
        raise ConfigError(f"--web {args.web}: {exc}") from exc
    print(
        "chasecam: the operator's page is at\n"
        f"    {server.url}\n"
        f"  read-only viewer (no controls):\n    {server.viewer_url}",
        file=sys.stderr,
        flush=True,
    )
    return server


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fly`` and ``config`` subcommands."""
    p = subparsers.add_parser(
        "fly",
        help="run the companion: camera + MAVLink flight controller, in real time",
        description="Run chasecam on a drone's companion computer: it reads the camera, "
        "tracks the subject and flies the vehicle through MAVLink guided setpoints once the "
        "pilot engages it by switching to GUIDED.",
        epilog=FLY_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_config_args(p)
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    add_web_args(p)
    p.add_argument(
        "--log-level",
        default=None,
        choices=("debug", "info", "warning", "error"),
        help="= --set log_level=LEVEL",
    )
    add_record_args(p, "jpeg")
    p.set_defaults(func=run_fly)
    c = subparsers.add_parser(
        "config",
        help="show the effective deployment config and where each value came from",
        description="Print every key of the deployment config with its value, unit, source "
        "(default, scenario, file, environment, command line) and doc line.",
    )
    _add_config_args(c)
    c.add_argument("--print", action="store_true", help="print the effective config (default)")
    c.set_defaults(func=run_config)


def scenario_base(name: str) -> dict[str, Any]:
    """A scenario's companion-side sections as a base layer (nothing of its truth)."""
    from chasecam.app.scenario import load_scenario
    from chasecam.companion.settings import as_data

    sc = load_scenario(name)
    comp = as_data(sc.companion)
    if comp["terrain_file"] == "world":
        raise ConfigError(
            f"scenario {name!r}: companion.terrain_file 'world' exists only in 'chasecam sim'; "
            "give a terrain map file with --set companion.terrain_file=FILE.npz"
        )
    cam = sc.camera
    if any((cam.k1, cam.k2, cam.p1, cam.p2, cam.k3)) and not cam.calibration_file:
        raise ConfigError(
            f"scenario {name!r} has a distorted lens without a calibration file; "
            "give one with --set camera.calibration_file=FILE"
        )
    return {
        "camera": {
            "width_px": cam.width_px,
            "height_px": cam.height_px,
            "hfov_deg": cam.hfov_deg,
            "calibration_file": cam.calibration_file,
        },
        "mount": as_data(sc.mount),
        "chase": as_data(sc.chase),
        "envelope": as_data(sc.envelope),
        "ground": as_data(sc.ground),
        "tracker": as_data(sc.tracker),
        "companion": comp,
    }


def effective_config(args: argparse.Namespace) -> tuple[Any, dict[str, str]]:
    """The layered config from the parsed arguments."""
    from chasecam.companion.settings import effective, from_pairs

    pairs = list(args.set)
    if args.connect is not None:
        pairs.append(f"connection.url={args.connect}")
    if args.camera is not None:
        pairs.append(f"camera.uri={args.camera}")
    if getattr(args, "log_level", None):
        pairs.append(f"log_level={args.log_level}")
    base = scenario_base(args.scenario) if args.scenario else None
    return effective(base, args.config, os.environ, from_pairs(pairs), f"scenario {args.scenario}")


def run_config(args: argparse.Namespace) -> int:
    """``chasecam config --print``."""
    from chasecam.companion.settings import explain

    cfg, sources = effective_config(args)
    print(explain(cfg, sources))
    return 0


def run_fly(args: argparse.Namespace) -> int:
    """``chasecam fly``: build the live runner and run it until SIGINT/SIGTERM."""
    from chasecam.companion.live import LiveRunner
    from chasecam.link.transport import ConnectionStringError
    from chasecam.perception.sources import CameraError

    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration must be positive, got {args.duration}")
    realtime_process()
    cfg, _ = effective_config(args)
    logging.basicConfig(
        stream=sys.stderr,
        level=getattr(logging, cfg.log_level.upper()),
        format="%(asctime)s %(levelname)-7s %(message)s",
    )
    log = logging.getLogger("chasecam")
    try:
        runner = LiveRunner(cfg)
    except (ConnectionStringError, CameraError, FileNotFoundError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc
    opts = record_options(args)
    if opts is not None:
        log.info("recording to %s", runner.start_recording(args.record, opts))
    consent = cfg.consent
    log.info(
        "chasecam fly: link %s, camera %s, consent: take-off %s, mode changes %s",
        cfg.connection.url,
        cfg.camera.uri,
        "yes" if consent.takeoff else "no (the pilot arms, climbs and selects GUIDED)",
        "yes" if consent.mode_changes else "no",
    )

    def _stop(*_: object) -> None:
        runner.stop()

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)

    def status() -> None:
        sup = runner.companion.supervisor
        g = runner.camera_node.grabber
        log.debug(
            "status %s (%s); frames %d, dropped %d; setpoints %d; link rx %d B",
            sup.state,
            sup.reason,
            runner.frames,
            g.dropped,
            runner.setpoints_sent,
            runner.transport.rx_bytes,
        )

    server = start_web(args, runner.operator, runner.commands)
    try:
        return runner.run(args.duration, on_status=status)
    finally:
        if server is not None:
            server.stop()
