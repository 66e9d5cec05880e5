"""Lockstep closed-loop run: simulation and companion on one simulated clock.

Each physics step: the world and vehicle advance; the vehicle's bytes go to the
companion's link; a due camera frame runs through the pipeline; the companion's periodic
tasks run; the companion's bytes go back to the vehicle. Nothing sleeps: the run goes as
fast as the machine allows, and the same scenario and seed give the same result.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chasecam.app.companion import Companion
from chasecam.app.scenario import Scenario
from chasecam.bench import Metrics, Scorer
from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.msgs import SupervisorState
from chasecam.msgs import topics as T
from chasecam.sim.lockstep import Simulation
from chasecam.sim.sitl import Radio

RADIO_STREAM = 0x5AD10


@dataclass
class Status:
    """What the live status line shows."""

    t_s: float
    duration_s: float
    state: str
    reason: str
    in_frame_pct: float
    setpoints: int


def run(
    scenario: Scenario,
    seed: int,
    duration_s: float | None = None,
    on_status: Callable[[Status], None] | None = None,
    status_period_s: float = 1.0,
    on_start: Callable[[Bus, Companion], None] | None = None,
) -> tuple[Metrics, Companion, Simulation]:
    """Run ``scenario`` with ``seed`` for ``duration_s`` (default: the scenario's).

    Returns the ground-truth metrics, and the companion and simulation for inspection.
    """
    duration = scenario.duration_s if duration_s is None else duration_s
    bus = Bus()
    clock = SimClock()
    sim = Simulation(
        scenario.home,
        scenario.actors,
        scenario.camera,
        scenario.vehicle,
        seed,
        bus,
        world=scenario.world,
    )
    scorer = Scorer(
        bus,
        scenario.chase,
        scenario.envelope,
        scenario.ground.target_height_m,
        scenario.scoring.warmup_s,
    )
    companion = Companion(
        bus, clock, sim.camera, scenario.chase, scenario.envelope, scenario.ground, scenario.tracker
    )
    if on_start is not None:  # lets recorders and evaluators subscribe before the run
        on_start(bus, companion)
    sup: list[SupervisorState] = []
    bus.subscribe(T.SUPERVISOR, sup.append)
    vehicle = sim.vehicle
    link = companion.link
    vc = scenario.vehicle
    radio = None
    if vc.radio_loss_pct > 0 or vc.radio_outages_s:
        # The simulated radio between them loses whole packets, each way (own random stream).
        radio = Radio(
            vc.radio_loss_pct,
            tuple(vc.radio_outages_s),
            np.random.default_rng(np.random.SeedSequence([seed, RADIO_STREAM])),
        )
    next_status = 0.0
    wall0 = time.perf_counter()
    while sim.t_s < duration - 1e-9:
        frame_due = sim.step()
        clock.set(sim.t_s)
        if radio is None:
            link.receive(vehicle.drain())
        else:
            link.receive(b"".join(p for p in vehicle.drain_packets() if radio.passes(sim.t_s)))
        if frame_due:
            bus.publish(T.FRAME, sim.render())
        companion.scheduler.run_due(clock.now_s())
        if radio is None:
            vehicle.receive(link.drain())
        else:
            vehicle.receive(b"".join(p for p in link.drain_packets() if radio.passes(sim.t_s)))
        if on_status is not None and sim.t_s >= next_status:
            next_status += status_period_s
            pct = 100.0 * scorer.in_frame / scorer.scored_frames if scorer.scored_frames else 0.0
            s = companion.supervisor
            on_status(Status(sim.t_s, duration, s.state, s.reason, pct, scorer.received))
    wall = time.perf_counter() - wall0
    bus.raise_errors()
    metrics = scorer.metrics(
        scenario=scenario.name,
        mode="vision",
        seed=seed,
        sim_duration_s=sim.t_s,
        wall_s=wall,
        pipeline_ms=companion.pipeline_ms,
    )
    return metrics, companion, sim
