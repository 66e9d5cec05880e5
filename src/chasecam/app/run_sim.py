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
from chasecam.msgs import Frame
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
        )
        self.companion = Companion(
            self.bus,
            self.clock,
            self.sim.camera,
            scenario.chase,
            scenario.envelope,
            scenario.ground,
            scenario.tracker,
        )
        vc = scenario.vehicle
        self.radio: Radio | None = None
        if vc.radio_loss_pct > 0 or vc.radio_outages_s:
            # The radio's own random stream, so the rest of the run is unchanged by it.
            self.radio = Radio(
                vc.radio_loss_pct,
                tuple(vc.radio_outages_s),
                np.random.default_rng(np.random.SeedSequence([seed, RADIO_STREAM])),
            )

    def _carry(self, packets: list[bytes]) -> bytes:
        radio = self.radio
        if radio is None:
            return b"".join(packets)
        return b"".join(p for p in packets if radio.passes(self.sim.t_s))

    def step(self) -> Frame | None:
        """Advance one physics step; the camera frame rendered in it, if one was due."""
        sim, link = self.sim, self.companion.link
        frame_due = sim.step()
        self.clock.set(sim.t_s)
        link.receive(self._carry(sim.vehicle.drain_packets()))
        frame = None
        if frame_due:
            frame = sim.render()
            if self.frame_filter is not None:
                frame = self.frame_filter(frame)
            self.bus.publish(T.FRAME, frame)
        self.companion.scheduler.run_due(self.clock.now_s())
        sim.vehicle.receive(self._carry(link.drain_packets()))
        return frame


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
    loop = ClosedLoop(scenario, seed)
    bus, sim, companion = loop.bus, loop.sim, loop.companion
    scorer = Scorer(
        bus,
        scenario.chase,
        scenario.envelope,
        scenario.ground.target_height_m,
        scenario.scoring.warmup_s,
    )
    if on_start is not None:  # lets recorders and evaluators subscribe before the run
        on_start(bus, companion)
    next_status = 0.0
    wall0 = time.perf_counter()
    while sim.t_s < duration - 1e-9:
        loop.step()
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
