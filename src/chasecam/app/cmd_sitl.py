"""``chasecam sitl``: run the simulated ArduPilot Copter as a separate process.

Ground stations (MAVProxy, QGroundControl, MAVSDK) and the companion connect to it over
UDP or TCP exactly as to ArduPilot's own SITL. With ``--scenario`` it also starts that
scenario's world (``chasecam world``) as a child process on an extra ``udpout:`` endpoint,
serving the camera at ``--camera`` (MJPEG over HTTP); the world sees only what MAVLink
carries. Stopping or killing ``chasecam sitl`` stops the world.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

from chasecam.app import realtime_process
from chasecam.schema import ConfigError

EPILOG = """\
examples:
  chasecam sitl --out udpout:127.0.0.1:14550                 for MAVProxy / QGroundControl
  chasecam sitl --out udpout:127.0.0.1:14550 --out tcpin:0.0.0.0:5760
  chasecam sitl --scenario walk --speedup 5 --params my.parm --out udpout:127.0.0.1:14550
  chasecam sitl --radio-loss 10 --radio-outage 30-40 --out udpout:127.0.0.1:14550
  chasecam sitl --scenario walk --out udpout:127.0.0.1:14550 --truth run.truth.jsonl
      (and the walk scenario's camera at http://127.0.0.1:8090/camera.mjpg)
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sitl`` subcommand."""
    p = subparsers.add_parser(
        "sitl",
        help="run the simulated ArduPilot Copter as its own process (UDP/TCP MAVLink)",
        description="Run the built-in simulated vehicle, which behaves like ArduPilot Copter "
        "4.x on the wire, as a MAVLink server for ground stations and the companion.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--out",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="pymavlink connection string, may be repeated (default: udpout:127.0.0.1:14550)",
    )
    p.add_argument(
        "--home",
        default=None,
        metavar="LAT,LON,ALT,HEADING",
        help="home position, degrees / metres AMSL / degrees (default: the "
        "scenario's home, else -35.363261,149.165230,584,353 as ArduPilot's SITL)",
    )
    p.add_argument(
        "--speedup",
        type=float,
        default=1.0,
        help="simulated seconds per wall-clock second (default 1)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help="ArduPilot .parm file (NAME VALUE per line) applied at boot",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--scenario",
        default=None,
        help="fly in this scenario's home with its vehicle parameters and faults",
    )
    p.add_argument(
        "--radio-loss",
        type=float,
        default=None,
        metavar="PCT",
        help="simulated radio: percentage of packets lost each way",
    )
    p.add_argument(
        "--radio-outage",
        default=None,
        metavar="START-END[,START-END]",
        help="simulated radio: windows of simulated seconds with no link",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop after this many simulated seconds (default: run until killed)",
    )
    p.add_argument(
        "--camera",
        default="127.0.0.1:8090",
        metavar="HOST:PORT",
        help="with --scenario: where the world serves the camera (default 127.0.0.1:8090)",
    )
    p.add_argument(
        "--truth", default=None, metavar="FILE", help="with --scenario: the world's truth file"
    )
    p.add_argument(
        "--no-world",
        action="store_true",
        help="with --scenario: do not start the world (run 'chasecam world' yourself)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the parent dies, however it dies (Linux prctl)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def start_world(args: argparse.Namespace, port: int) -> subprocess.Popen:
    """Start ``chasecam world`` listening for the vehicle on UDP ``port``."""
    from chasecam.app.cmd_world import parse_hostport

    parse_hostport(args.camera, "--camera")
    cmd = [
        sys.executable,
        "-m",
        "chasecam.app.cli",
        "world",
        "--vehicle",
        f"udpin:127.0.0.1:{port}",
        "--scenario",
        args.scenario,
        "--http",
        args.camera,
    ]
    if args.truth:
        cmd += ["--truth", args.truth]
    if args.quiet:
        cmd.append("--quiet")
    return subprocess.Popen(
        cmd,
        env=dict(os.environ),
        preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,  # noqa: PLW1509
    )


def stop_world(proc: subprocess.Popen | None) -> None:
    """SIGTERM the world, then SIGKILL if it has not gone within 5 s."""
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=5.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=5.0)


def run(args: argparse.Namespace) -> int:
    """Build the SITL from the arguments and run it until killed."""
    from chasecam.sim import sitl
    from chasecam.sim.vehicle import Home
    from chasecam.sim.vehicle.params import read_parm_file

    realtime_process()
    params: dict[str, float] = {}
    home = Home(-35.363261, 149.165230, 584.0, 353.0)
    loss, outages, faults = 0.0, [], []
    fence: list = []  # type: ignore[type-arg]
    if args.scenario is not None:
        from chasecam.app.scenario import load_scenario

        sc = load_scenario(args.scenario)
        h = sc.home
        home = Home(h.lat_deg, h.lon_deg, h.alt_amsl_m, h.heading_deg)
        params.update(sc.vehicle.params)
        loss = sc.vehicle.radio_loss_pct
        outages = [tuple(w) for w in sc.vehicle.radio_outages_s]
        faults = [sitl.Fault(f.at_s, f.param, f.value) for f in sc.faults]
        from chasecam.sim.fence_upload import fence_items

        fence = fence_items(sc.vehicle.fence, (h.lat_deg, h.lon_deg, h.alt_amsl_m))
    try:
        if args.home is not None:
            home = sitl.parse_home(args.home)
        if args.params is not None:
            path = Path(args.params)
            if not path.is_file():
                raise ConfigError(f"--params {path}: no such file")
            params.update(read_parm_file(path.read_text(), str(path)))
        if args.radio_loss is not None:
            loss = args.radio_loss
        if not (0.0 <= loss <= 100.0):
            raise ConfigError(f"--radio-loss must be a percentage 0..100, got {loss}")
        if args.radio_outage is not None:
            outages = sitl.parse_outages(args.radio_outage)
        if args.duration is not None and not args.duration > 0:
            raise ConfigError(f"--duration must be positive, got {args.duration}")
        outs = list(args.out or ["udpout:127.0.0.1:14550"])
        world_port = None
        if args.scenario is not None and not args.no_world:
            world_port = _free_udp_port()
            outs.append(f"udpout:127.0.0.1:{world_port}")
        elif args.truth is not None:
            raise ConfigError("--truth needs --scenario (and no --no-world): the world writes it")
        cfg = sitl.SitlConfig(
            outs=outs,
            home=home,
            seed=args.seed,
            speedup=args.speedup,
            params=params,
            radio_loss_pct=loss,
            radio_outages_s=outages,
            duration_s=args.duration,
            faults=faults,
            fence=fence,
        )
        sim = sitl.Sitl(cfg)
    except (ValueError, KeyError) as exc:
        raise ConfigError(str(exc).strip("'\"")) from exc
    stop = {"now": False}

    def _stop(*_: object) -> None:
        stop["now"] = True

    signal.signal(signal.SIGTERM, _stop)
    if not args.quiet:
        print(
            f"chasecam sitl: ArduCopter-compatible vehicle at {home.lat_deg:.6f},"
            f"{home.lon_deg:.6f} alt {home.alt_amsl_m:.1f} m, speedup {args.speedup:g}, "
            f"endpoints {', '.join(cfg.outs)}",
            flush=True,
        )

    def show(v: object) -> None:
        if args.quiet:
            return
        from chasecam.sim.vehicle import SimVehicle

        assert isinstance(v, SimVehicle)
        s = v.body.state
        print(
            f"t={v.t_s:7.1f}s mode {v.mode:2d} {'ARMED' if v.armed else 'disarmed':8s} "
            f"alt {-s.pos_ned_m[2]:6.1f} m  batt {v.battery_v:5.2f} V",
            flush=True,
        )

    world = None
    if world_port is not None:
        world = start_world(args, world_port)
        print(f"chasecam sitl: camera http://{args.camera}/camera.mjpg", flush=True)

    def should_stop() -> bool:
        if world is not None and world.poll() is not None and not stop["now"]:
            print(
                f"chasecam sitl: the world (camera) exited with code {world.returncode}",
                file=sys.stderr,
                flush=True,
            )
            stop["now"] = True
        return stop["now"]

    try:
        sim.run(on_tick=show if sys.stdout.isatty() else None, should_stop=should_stop)
    except KeyboardInterrupt:
        pass
    finally:
        sim.close()
        stop_world(world)
    return 0 if world is None or world.returncode in (0, -signal.SIGTERM, None) else 1
