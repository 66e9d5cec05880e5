"""Lockstep run of a fleet: several vehicles, each with its own companion, over one world.

The scenario's own vehicle ("alpha") takes off from home; each of ``vehicles:`` from its
own point (so from its own home: its companion's NED frame differs, as on a real field).
Every physics step: alpha's loop steps the world, its vehicle and phone; then each other
member steps its vehicle over the same world, gets the same phone packets, renders its
own camera and runs its own companion. The companions share their news through an
in-process :class:`~chasecam.fleet.local.LocalHub` — the same encoded bytes as over
Zenoh, delivered deterministically — so the same scenario and seed give the same run.

Scored from truth, per vehicle (each member's own :class:`~chasecam.bench.Scorer`, on
its own bus and frame), and for the fleet: the true horizontal separation between every
pair of airborne vehicles (its minimum, and samples below ``fleet.min_separation_m``),
and the share of frames in which at least one camera has the subject in frame.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from dataclasses import dataclass, field

import numpy as np
import pymap3d

from chasecam.app.run_sim import ClosedLoop, FleetMember
from chasecam.app.scenario import Scenario
from chasecam.bench import Metrics, Scorer
from chasecam.fleet.local import LocalHub, session_factory
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, WorldTruth
from chasecam.sim.config import HomeConfig

FLEET_STREAM = 0xF1EE7


@dataclass
class FleetMetrics:
    """The fleet's own numbers (each vehicle's are its :class:`Metrics`)."""

    vehicles: int
    min_separation_m: float
    separation_violations: int
    any_in_frame_pct: float
    peers_heard: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def member_seed(seed: int, i: int) -> int:
    """Vehicle ``i``'s simulation seed (alpha, i = 0, keeps the scenario's own)."""
    if i == 0:
        return seed
    return int(np.random.SeedSequence([seed, FLEET_STREAM, i]).generate_state(1)[0])


def member_home(sc: Scenario, n_m: float, e_m: float, up_m: float) -> HomeConfig:
    """The home of a vehicle taking off ``n_m``, ``e_m`` from the scenario's."""
    h = sc.home
    lat, lon, alt = pymap3d.ned2geodetic(n_m, e_m, -up_m, h.lat_deg, h.lon_deg, h.alt_amsl_m)
    return dataclasses.replace(h, lat_deg=float(lat), lon_deg=float(lon), alt_amsl_m=float(alt))


class FleetLoop:
    """All the fleet's members in lockstep: one :meth:`step` is one physics step."""

    def __init__(self, scenario: Scenario, seed: int) -> None:
        self.scenario = scenario
        self.hub = LocalHub()
        cfg = dataclasses.replace(scenario.fleet, enabled=True)
        self.names = ["alpha", *(v.name for v in scenario.vehicles)]
        lead = ClosedLoop(
            scenario,
            seed,
            fleet=FleetMember(
                None,
                np.zeros(3),
                dataclasses.replace(cfg, vehicle="alpha"),
                session_factory(self.hub, "alpha"),
            ),
        )
        self.members = [lead]
        world = lead.sim.world
        for i, v in enumerate(scenario.vehicles, start=1):
            up = float(world.ground_height_m(v.home_n_m, v.home_e_m))
            sc = dataclasses.replace(
                scenario, home=member_home(scenario, v.home_n_m, v.home_e_m, up)
            )
            self.members.append(
                ClosedLoop(
                    sc,
                    member_seed(seed, i),
                    fleet=FleetMember(
                        world,
                        np.array([v.home_n_m, v.home_e_m, -up]),
                        dataclasses.replace(cfg, vehicle=v.name),
                        session_factory(self.hub, v.name),
                    ),
                )
            )
        for m in self.members:
            m.companion.fleet.start()  # type: ignore[union-attr]
        self._truth: list[WorldTruth | None] = [None] * len(self.members)
        self._in_frame: list[bool] = [False] * len(self.members)
        for k, m in enumerate(self.members):
            m.bus.subscribe(T.TRUTH_WORLD, lambda w, k=k: self._on_truth(k, w))
            m.bus.subscribe(T.TRUTH_FRAME, lambda f, k=k: self._on_frame(k, f))
        self.min_sep = np.inf
        self.sep_violations = 0
        self.frames_any = self.frames_scored = 0

    @property
    def t_s(self) -> float:
        return self.members[0].sim.t_s

    def _on_truth(self, k: int, w: WorldTruth) -> None:
        self._truth[k] = w

    def _on_frame(self, k: int, f: FrameTruth) -> None:
        self._in_frame[k] = any(a.is_subject and a.in_image and a.in_front for a in f.actors)

    def _score_step(self, warmup_s: float) -> None:
        if self.t_s < warmup_s:
            return
        pos = []
        for m, w in zip(self.members, self._truth, strict=True):
            if w is None:
                return
            pos.append(w.vehicle_pos_ned_m + m.sim.origin_ned_m)
        for a, b in itertools.combinations(pos, 2):
            d = float(np.hypot(*(a[:2] - b[:2])))
            self.min_sep = min(self.min_sep, d)
            if d < self.scenario.fleet.min_separation_m:
                self.sep_violations += 1

    def step(self) -> None:
        """One physics step of every member (alpha first: it steps the world and phone)."""
        lead = self.members[0]
        due = lead.step() is not None
        for m in self.members[1:]:
            m.phone_packets = list(lead.phone_packets)
            due = (m.step() is not None) or due
        self._score_step(self.scenario.scoring.warmup_s)
        if due and self.t_s >= self.scenario.scoring.warmup_s:
            self.frames_scored += 1
            self.frames_any += any(self._in_frame)

    def close(self) -> None:
        for m in self.members:
            if m.companion.fleet is not None:
                m.companion.fleet.close()


def run_fleet(
    scenario: Scenario, seed: int, duration_s: float | None = None
) -> tuple[list[Metrics], FleetMetrics, FleetLoop]:
    """Run a fleet scenario; each vehicle's metrics, the fleet's, and the loop."""
    duration = scenario.duration_s if duration_s is None else duration_s
    loop = FleetLoop(scenario, seed)
    scorers = [
        Scorer(
            m.bus,
            scenario.chase,
            scenario.envelope,
            scenario.ground.target_height_m,
            scenario.scoring.warmup_s,
            m.sim.ground_height_m,
        )
        for m in loop.members
    ]
    wall0 = time.perf_counter()
    try:
        while loop.t_s < duration - 1e-9:
            loop.step()
        for m in loop.members:
            m.bus.raise_errors()
    finally:
        loop.close()
    wall = time.perf_counter() - wall0
    metrics = [
        s.metrics(
            scenario=f"{scenario.name}:{name}",
            mode=scenario.companion.mode,
            seed=seed,
            sim_duration_s=loop.t_s,
            wall_s=wall,
            pipeline_ms=m.companion.pipeline_ms,
        )
        for s, m, name in zip(scorers, loop.members, loop.names, strict=True)
    ]
    scored = loop.frames_scored
    fm = FleetMetrics(
        vehicles=len(loop.members),
        min_separation_m=float(loop.min_sep),
        separation_violations=loop.sep_violations,
        any_in_frame_pct=100.0 * loop.frames_any / scored if scored else 0.0,
        peers_heard={
            n: sum(m.companion.fleet.counts.by_peer.values())  # type: ignore[union-attr]
            for n, m in zip(loop.names, loop.members, strict=True)
        },
    )
    return metrics, fm, loop
