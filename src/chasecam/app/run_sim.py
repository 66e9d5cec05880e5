"""Lockstep closed-loop run: simulation and companion on one simulated clock.

Each physics step: the world and vehicle advance; the scenario's due faults are set on
the vehicle (a tester's PARAM_SET); the vehicle's and the subject's phone's bytes go to
the companion's link through the radio; a due camera frame runs through the pipeline; the
companion's periodic tasks run; the companion's bytes go back to the vehicle. Nothing
sleeps: the run goes as fast as the machine allows, and the same scenario and seed give
the same result.

``companion.terrain_file: world`` makes the simulator survey the scenario's terrain into
a terrain-map file (as a user would download a DEM of the site) that the companion then
loads; the airframe lands on (and is kept above) the world's terrain.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chasecam.app.scenario import Scenario, resolve
from chasecam.bench import Metrics, Scorer
from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.companion import Companion, CompanionConfig
from chasecam.companion.config import ConnectionConfig, DeploymentConfig
from chasecam.companion.settings import as_data
from chasecam.fleet import FleetConfig
from chasecam.localisation.terrain_map import write_terrain_map
from chasecam.msgs import Frame
from chasecam.msgs import topics as T
from chasecam.msgs.fence import FcFence
from chasecam.msgs.truth import BeaconSent
from chasecam.planning.fence_shapes import config_shapes, fc_shapes
from chasecam.planning.geofence import Geofence
from chasecam.record import Recorder, RecordOptions, new_folder
from chasecam.schema import ConfigError
from chasecam.sim.fence_upload import fence_items
from chasecam.sim.lockstep import Simulation
from chasecam.sim.operator import OPERATOR_STREAM, Operator
from chasecam.sim.phone import Phone
from chasecam.sim.sitl import Fault, FaultSchedule, Radio
from chasecam.sim.vehicle.params import DEFAULTS
from chasecam.sim.world import World

PHONE_LINK = 2  # the vehicle parses the phone's packets on their own link

RADIO_STREAM = 0x5AD10


@dataclass
class FleetMember:
    """How a lockstep fleet (:mod:`chasecam.app.run_fleet`) places one vehicle: over the
    first vehicle's world, taking off ``origin_ned_m`` from its home, on the loop's
    in-process fleet network."""

    world: World | None  # None: this member owns the world (and the phone)
    origin_ned_m: np.ndarray
    config: FleetConfig
    open_session: Callable[[Any], Any]


@dataclass
class RecordRequest:
    """Ask :func:`run` to record: a new folder under ``parent``; ``recorder`` is set."""

    parent: Path
    options: RecordOptions | None = None
    scenario_file: Path | None = None
    recorder: Recorder | None = None


@dataclass
class Status:
    """What the live status line shows."""

    t_s: float
    duration_s: float
    state: str
    reason: str
    in_frame_pct: float
    setpoints: int


class ClosedLoop:
    """Simulation and companion joined in lockstep: one :meth:`step` is one physics step.

    Each step: the world and vehicle advance; the vehicle's bytes go to the companion's link
    (through the scenario's simulated radio, which loses whole packets); a due camera frame
    runs through the pipeline; the companion's periodic tasks run; its bytes go back.
    Subscribe to ``bus`` before stepping to see everything.
    """

    def __init__(
        self,
        scenario: Scenario,
        seed: int,
        frame_filter: Callable[[Frame], Frame] | None = None,
        fleet: FleetMember | None = None,
    ) -> None:
        self.scenario = scenario
        self.frame_filter = frame_filter  # e.g. draw extra scenery into what the camera sees
        self.bus = Bus()
        self.clock = SimClock()
        self.sim = Simulation(
            scenario.home,
            scenario.actors,
            scenario.camera,
            scenario.vehicle,
            seed,
            self.bus,
            world=scenario.world,
            shared_world=fleet.world if fleet else None,
            origin_ned_m=fleet.origin_ned_m if fleet else None,
        )
        ccfg = scenario.companion
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if ccfg.terrain_file == "world":
            self._tmp = tempfile.TemporaryDirectory(prefix="chasecam-terrain-")
            path = survey_terrain(
                self.sim.world,
                scenario,
                Path(self._tmp.name) / "terrain.npz",
                ccfg.terrain_spacing_m,
            )
            ccfg = dataclasses.replace(ccfg, terrain_file=str(path))
        if self.sim.world.terrain.kind != "flat":
            self.sim.vehicle.body.ground_fn = self.sim.ground_height_m
        deployment = deployment_of(scenario, ccfg)
        if fleet is not None:
            deployment = dataclasses.replace(deployment, fleet=fleet.config)
        self.companion = Companion(
            self.bus,
            self.clock,
            self.sim.camera,
            deployment,
            fleet_open=fleet.open_session if fleet else None,
        )
        self.faults = FaultSchedule([Fault(f.at_s, f.param, f.value) for f in scenario.faults])
        beacon = scenario.world.beacon
        if scenario.companion.mode in ("beacon", "fc-follow") and not beacon.enabled:
            raise ConfigError(
                f"companion.mode {scenario.companion.mode} follows the subject's phone, and "
                f"scenario {scenario.name!r} has none (world.beacon.enabled: false): enable "
                "world.beacon in the scenario, or run chasecam sim with --phone 3"
            )
        self.phone = None
        if beacon.enabled and (fleet is None or fleet.world is None):
            self.phone = Phone(self.sim.world, scenario.home, beacon, seed=seed)
        # A fleet's phone is stepped once, by the loop, its packets handed to every member.
        self.phone_packets: list[bytes] = []
        vc = scenario.vehicle
        self.radio: Radio | None = None
        if vc.radio_loss_pct > 0 or vc.radio_outages_s:
            # The radio's own random stream, so the rest of the run is unchanged by it.
            self.radio = Radio(
                vc.radio_loss_pct,
                tuple(vc.radio_outages_s),
                np.random.default_rng(np.random.SeedSequence([seed, RADIO_STREAM])),
            )
        self.recorder: Recorder | None = None  # set by start_recording
        self.operator = Operator(
            scenario.operator,
            self.bus,
            self.companion.select_subject,
            np.random.default_rng(np.random.SeedSequence([seed, OPERATOR_STREAM])),
        )

    def start_recording(
        self,
        parent: str | Path,
        options: RecordOptions | None = None,
        seed: int = 0,
        scenario_file: str | Path | None = None,
    ) -> Recorder:
        """Record this run into a new folder under ``parent`` (before the first step):
        the simulator's truth rides on its own channels; the scenario file and the
        surveyed terrain map are copied in; video ``both`` by default (exact pixels for
        replay, and a viewable stream). By default the simulation waits for a full queue
        (its clock is not the wall's): a lockstep recording then drops nothing."""
        sc, comp = self.scenario, self.companion
        folder = new_folder(parent, f"sim-{sc.name}")
        files: dict[str, str | Path] = {}
        cfg = as_data(comp.config)
        if comp.cfg.terrain_file:
            files["terrain.npz"] = comp.cfg.terrain_file
            cfg["companion"]["terrain_file"] = "terrain.npz"
        if scenario_file is None:
            try:
                scenario_file = resolve(sc.name)
            except ConfigError:
                scenario_file = None
        if scenario_file is not None:
            files["scenario.yaml"] = scenario_file
        self.recorder = Recorder(
            folder,
            self.bus,
            self.clock,
            cfg,
            camera=self.sim.camera,
            meta={"source": "sim", "scenario": sc.name, "seed": seed},
            files=files,
            options=options or RecordOptions(video="both", wait_when_full=True),
        )
        return self.recorder

    def _carry(self, packets: list[bytes]) -> bytes:
        radio = self.radio
        if radio is None:
            return b"".join(packets)
        return b"".join(p for p in packets if radio.passes(self.sim.t_s))

    def step(self) -> Frame | None:
        """Advance one physics step; the camera frame rendered in it, if one was due."""
        sim, link, rec = self.sim, self.companion.link, self.recorder
        frame_due = sim.step()
        self.faults.apply(sim.vehicle)
        self.clock.set(sim.t_s)
        data = self._carry(sim.vehicle.drain_packets())
        if rec is not None:
            rec.mavlink_in(data)
        link.receive(data)
        if self.phone is not None:
            self.phone_packets = self.phone.step(sim.t_s) or []
        phone = self.phone_packets
        if phone:
            self.bus.publish(T.TRUTH_BEACON_SENT, BeaconSent(sim.t_s))
            data = self._carry(phone)
            if rec is not None:
                rec.mavlink_in(data)
            link.receive(data)
            sim.vehicle.receive(self._carry(phone), link=PHONE_LINK)
        if self.phone is None:
            self.phone_packets = []  # a fleet member's: handed in for this step only
        frame = None
        if frame_due:
            frame = sim.render()
            if self.frame_filter is not None:
                frame = self.frame_filter(frame)
            self.bus.publish(T.FRAME, frame)
        self.operator.step(sim.t_s)  # the person at the page taps the subject when it is time
        ran = self.companion.scheduler.run_due(self.clock.now_s())
        packets = link.drain_packets()
        if rec is not None:
            if ran:
                rec.tick(self.clock.now_s())
            rec.mavlink_out(packets)
        sim.vehicle.receive(self._carry(packets))
        return frame


def deployment_of(scenario: Scenario, companion: CompanionConfig | None = None) -> DeploymentConfig:
    """The companion's configuration in a scenario file (what its user would have set):
    the vehicle is system 1 on a link without latency (no TIMESYNC), and the lockstep
    link carries no STATUSTEXT (the radio's random loss stays as it was)."""
    return DeploymentConfig(
        connection=ConnectionConfig(vehicle_sysid=1, timesync=False, statustext=False),
        mount=scenario.mount,
        consent=scenario.consent,
        chase=scenario.chase,
        envelope=scenario.envelope,
        ground=scenario.ground,
        tracker=scenario.tracker,
        companion=companion or scenario.companion,
    )


def truth_fence(scenario: Scenario) -> Geofence:
    """The fence itself, for scoring: the companion's configured shapes and what the
    simulated flight controller enforces (FENCE_RADIUS, the uploaded fence items)."""
    h = scenario.home
    home = (h.lat_deg, h.lon_deg, h.alt_amsl_m)
    shapes, _ = config_shapes(scenario.envelope, home)
    p = {**DEFAULTS, **scenario.vehicle.params}
    params = {k: float(v) for k, v in p.items() if k.startswith("FENCE_")}
    fc = FcFence(0.0, params, tuple(fence_items(scenario.vehicle.fence, home)))
    return Geofence(shapes + fc_shapes(fc, home), 0.0)


def survey_terrain(world: World, scenario: Scenario, path: Path, spacing_m: float) -> Path:
    """Write the world's terrain over the fence (plus 50 m) as a terrain-map file."""
    import pymap3d

    half = scenario.envelope.fence_radius_m + 50.0
    k = int(round(2 * half / spacing_m)) + 1
    ax = -half + spacing_m * np.arange(k)
    nn, ee = np.meshgrid(ax, ax, indexing="ij")
    h = scenario.home
    heights = world.terrain.height_m(nn, ee) + h.alt_amsl_m
    lat0, lon0, _ = pymap3d.ned2geodetic(-half, -half, 0.0, h.lat_deg, h.lon_deg, h.alt_amsl_m)
    return write_terrain_map(path, heights, float(lat0), float(lon0), spacing_m)


def run(
    scenario: Scenario,
    seed: int,
    duration_s: float | None = None,
    on_status: Callable[[Status], None] | None = None,
    status_period_s: float = 1.0,
    on_start: Callable[[Bus, Companion], None] | None = None,
    frame_filter: Callable[[Frame], Frame] | None = None,
    record: RecordRequest | None = None,
) -> tuple[Metrics, Companion, Simulation]:
    """Run ``scenario`` with ``seed`` for ``duration_s`` (default: the scenario's).

    ``frame_filter`` changes what the camera sees (e.g. blinds it for a while).
    ``record`` records the run (``chasecam sim --record``); the recording is closed with
    the metrics, the wall time and the per-frame pipeline cost in its summary.
    Returns the ground-truth metrics, and the companion and simulation for inspection.
    """
    duration = scenario.duration_s if duration_s is None else duration_s
    loop = ClosedLoop(scenario, seed, frame_filter)
    bus, sim, companion = loop.bus, loop.sim, loop.companion
    scorer = Scorer(
        bus,
        scenario.chase,
        scenario.envelope,
        scenario.ground.target_height_m,
        scenario.scoring.warmup_s,
        sim.world.ground_height_m,
        truth_fence=truth_fence(scenario),
    )
    if on_start is not None:  # lets recorders and evaluators subscribe before the run
        on_start(bus, companion)
    if record is not None:
        record.recorder = loop.start_recording(
            record.parent, record.options, seed, record.scenario_file
        )
    next_status = 0.0
    wall0 = time.perf_counter()
    try:
        while sim.t_s < duration - 1e-9:
            loop.step()
            if on_status is not None and sim.t_s >= next_status:
                next_status += status_period_s
                n = scorer.scored_frames
                pct = 100.0 * scorer.in_frame / n if n else 0.0
                s = companion.supervisor
                on_status(Status(sim.t_s, duration, s.state, s.reason, pct, scorer.received))
        bus.raise_errors()
    except BaseException as exc:
        if loop.recorder is not None:  # interrupted or failed: close what was recorded
            loop.recorder.close({"error": repr(exc)})
        raise
    wall = time.perf_counter() - wall0
    metrics = scorer.metrics(
        scenario=scenario.name,
        mode=scenario.companion.mode,
        seed=seed,
        sim_duration_s=sim.t_s,
        wall_s=wall,
        pipeline_ms=companion.pipeline_ms,
    )
    if loop.recorder is not None:
        loop.recorder.close(
            {"metrics": metrics.as_dict(), "wall_s": wall, "pipeline_ms": companion.pipeline_ms}
        )
    return metrics, companion, sim
