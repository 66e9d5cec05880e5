"""Scenario files: YAML under ``scenarios/`` naming world, actors, camera, vehicle, chase.

A scenario is validated strictly (:func:`chasecam.schema.load`): unknown keys, wrong
types and out-of-range values fail with a message naming the key. ``scenarios/README.md``
documents every key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from chasecam.companion import CompanionConfig
from chasecam.companion.config import MountConfig
from chasecam.control import ConsentConfig
from chasecam.fleet import FleetConfig
from chasecam.localisation import GroundConfig
from chasecam.planning import ChaseConfig, EnvelopeConfig
from chasecam.schema import ConfigError, load, param
from chasecam.sim.config import (
    ActorConfig,
    CameraConfig,
    HomeConfig,
    VehicleConfig,
    WorldConfig,
)
from chasecam.sim.operator import OperatorConfig
from chasecam.tracking import TrackerConfig


@dataclass(frozen=True)
class ScoringConfig:
    """How a run is scored from ground truth."""

    warmup_s: float = param(
        20.0,
        unit="s",
        lo=0.0,
        hi=600.0,
        doc="Ignore this much of the start (take-off and acquisition).",
    )


_param = param  # FaultConfig has a field named "param"


@dataclass(frozen=True)
class FaultConfig:
    """One scheduled fault: a vehicle parameter set in flight, as a tester does in SITL."""

    at_s: float = _param(unit="s", lo=0.0, hi=3600.0, doc="Simulated time of the change.")
    param: str = _param(
        doc="ArduPilot parameter the simulated vehicle honours, e.g. SIM_GPS1_GLTCH_X."
    )
    value: float = _param(
        lo=-1e7, hi=1e7, doc="New value in ArduPilot's units (GLTCH_X/Y: degrees)."
    )


# Glitch offsets are degrees of latitude/longitude in ArduPilot's simulator: 0.01° ≈ 1.1 km.
_DEGREE_PARAMS = ("SIM_GPS1_GLTCH_X", "SIM_GPS1_GLTCH_Y")


def _check_faults(faults: list[FaultConfig], duration_s: float) -> None:
    from chasecam.sim.vehicle.params import DEFAULTS

    for i, f in enumerate(faults):
        if f.param not in DEFAULTS:
            raise ConfigError(
                f"faults[{i}].param: {f.param!r} is not a parameter the simulated vehicle "
                "honours (see src/chasecam/sim/vehicle/params.py)"
            )
        if f.at_s > duration_s:
            raise ConfigError(
                f"faults[{i}].at_s: {f.at_s} s is after the end of the scenario "
                f"(duration_s {duration_s}); move it earlier or lengthen the scenario"
            )
        if f.param in _DEGREE_PARAMS and abs(f.value) > 0.01:
            raise ConfigError(
                f"faults[{i}].value: {f.param} is in degrees of latitude/longitude as in "
                f"ArduPilot's simulator; {f.value}° is {abs(f.value) * 111e3:.0f} m "
                "(a 20 m glitch is 0.00018)"
            )


@dataclass(frozen=True)
class FleetVehicleConfig:
    """Another vehicle filming the same subject (a fleet, issue #18)."""

    name: str = param("bravo", doc="Its fleet name (the scenario's own vehicle is 'alpha').")
    home_n_m: float = param(
        0.0, unit="m", lo=-2000.0, hi=2000.0, doc="Its take-off point, north of home."
    )
    home_e_m: float = param(
        0.0, unit="m", lo=-2000.0, hi=2000.0, doc="Its take-off point, east of home."
    )


@dataclass(frozen=True)
class Scenario:
    """A whole simulated chase."""

    name: str = param(doc="Scenario name.")
    duration_s: float = param(60.0, unit="s", lo=1.0, hi=3600.0, doc="Simulated duration.")
    description: str = param("", doc="One line saying what the scenario tests.")
    seed: int = param(1, lo=0, hi=2**31 - 1, doc="Default seed (the CLI's --seed overrides).")
    home: HomeConfig = field(default_factory=HomeConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    actors: list[ActorConfig] = param(
        default_factory=lambda: [ActorConfig()], doc="The subject and any look-alikes."
    )
    camera: CameraConfig = field(default_factory=CameraConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    chase: ChaseConfig = field(default_factory=ChaseConfig)
    envelope: EnvelopeConfig = field(default_factory=EnvelopeConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    companion: CompanionConfig = field(default_factory=CompanionConfig)
    mount: MountConfig = field(default_factory=MountConfig)
    consent: ConsentConfig = param(
        default_factory=lambda: ConsentConfig(takeoff=True, mode_changes=True),
        doc="What the companion may do by itself; scenarios take off by themselves.",
    )
    faults: list[FaultConfig] = param(
        default_factory=list,
        doc="Vehicle parameters set in flight at given times (GPS glitches, dropouts, wind).",
    )
    scoring: ScoringConfig = field(default_factory=ScoringConfig)
    vehicles: list[FleetVehicleConfig] = param(
        default_factory=list,
        doc="More vehicles on the same subject: each with its own companion, camera and "
        "vehicle over one world, sharing news as over Zenoh (in-process, deterministic).",
    )
    fleet: FleetConfig = field(default_factory=FleetConfig)
    operator: OperatorConfig = field(default_factory=OperatorConfig)

    def __post_init__(self) -> None:
        subjects = [a for a in self.actors if a.is_subject]
        if len(subjects) != 1:
            raise ConfigError(
                f"actors: exactly one actor must have is_subject: true, found {len(subjects)}"
            )
        _check_faults(self.faults, self.duration_s)
        names = ["alpha", *(v.name for v in self.vehicles)]
        if len(set(names)) != len(names):
            raise ConfigError(f"vehicles: names must differ (and not be 'alpha'): {names}")
        for v in self.vehicles:
            FleetConfig(vehicle=v.name)  # the same rule as a deployment's fleet.vehicle
        if not 60.0 <= self.duration_s <= 180.0 and self.name in LIBRARY:
            raise ConfigError(
                f"duration_s: library scenario {self.name!r} must last 60–180 s, "
                f"got {self.duration_s}"
            )


# The scenario library (scenarios/*.yaml); each must last 60–180 s.
LIBRARY = (
    "walk",
    "run",
    "bike",
    "ski",
    "crowd",
    "trees",
    "beacon-glitch",
    "drone-glitch",
    "gusts",
    "lossy",
    "fence",
    "car",
    "bike-lookalikes",
    "trail-run",
    "ski-crossing",
    "sdd-roundabout",
    "sdd-gates",
    "fixed-mount",
    "fence-polygon",
    "exclusion-zone",
)


def scenario_dirs() -> list[Path]:
    """Where scenario names are looked up: ./scenarios, then the source tree's."""
    here = Path(__file__).resolve()
    return [Path.cwd() / "scenarios", here.parents[3] / "scenarios"]


def available() -> dict[str, Path]:
    """Scenario name → file, for every scenario found."""
    out: dict[str, Path] = {}
    for d in reversed(scenario_dirs()):
        if d.is_dir():
            for p in sorted(d.glob("*.yaml")):
                out[p.stem] = p
    return out


def resolve(name_or_path: str) -> Path:
    """The file for a scenario name or path; a ConfigError listing the known names if none."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError(f"scenario file {p} does not exist")
        return p
    known = available()
    if name_or_path not in known:
        raise ConfigError(
            f"unknown scenario {name_or_path!r}; known: "
            f"{', '.join(sorted(known)) or '(none found)'}"
        )
    return known[name_or_path]


def load_scenario(name_or_path: str) -> Scenario:
    """Read, parse and validate a scenario.

    Raises
    ------
    ConfigError
        With the file name and the offending key, or the YAML error's line.
    """
    path = resolve(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    try:
        return load(Scenario, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


PHONE_MODES = ("beacon", "fc-follow", "fused")  # the modes that follow the subject's phone
DEFAULT_PHONE = {"enabled": True, "noise_m": 3.0, "rate_hz": 1.0}  # a follow-me app's fix


def with_mode(scenario: Scenario, mode: str) -> Scenario:
    """The scenario flown in ``mode`` (``chasecam sim --mode``). A mode that follows the
    subject's phone gives the subject one when the scenario has none (3 m noise, 1 Hz,
    system id 42: ``world.beacon``), and the companion listens to it."""
    from chasecam.sim.phone import PHONE_SYSID

    companion = dataclasses.replace(scenario.companion, mode=mode)
    world = scenario.world
    if mode in PHONE_MODES and not world.beacon.enabled:
        # the follow-me baselines get what QGroundControl's follow-me sends ArduPilot
        # (GLOBAL_POSITION_INT with velocity: AP_Follow projects by it, AP_Mount needs it)
        message = "global_position_int" if mode in ("beacon", "fc-follow") else "follow_target"
        world = dataclasses.replace(
            world, beacon=dataclasses.replace(world.beacon, **DEFAULT_PHONE, message=message)
        )
        if companion.beacon_sysid == -1:
            companion = dataclasses.replace(companion, beacon_sysid=PHONE_SYSID)
    return dataclasses.replace(scenario, companion=companion, world=world)
