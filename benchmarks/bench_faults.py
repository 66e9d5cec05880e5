"""Measure the three fault scenarios (drone-glitch, beacon-glitch, ski) from ground truth.

Each row is one closed-loop run (seeded, simulated clock) with the companion as
configured by the scenario, and the ablations that show what each piece buys:

- drone-glitch: as configured (NAV_HOLD + EKF-reset handling); without NAV_HOLD; without
  reset handling (``position_jump_m`` 1000); a 5 s glitch (40–45 s: refused, no reset).
- beacon-glitch: as configured; the camera blinded 38–55 s (over the glitch), with and
  without the beacon.
- ski: with the terrain map (as configured); without it (flat ground, home-relative band).

    .venv/bin/python benchmarks/bench_faults.py [--seed 1] [--only drone-glitch]

Prints one JSON object per run. Wall-clock figures are noisy on a shared machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np

from chasecam.app.fault_probe import TruthProbe
from chasecam.app.run_sim import run
from chasecam.app.scenario import Scenario, load_scenario
from chasecam.msgs import Frame
from chasecam.planning import EnvelopeConfig
from chasecam.sim.world.terrain import Terrain


def _run(sc: Scenario, seed: int, blind: tuple[float, float] | None = None) -> dict[str, object]:
    terrain = Terrain(sc.world)
    probes: list[TruthProbe] = []

    def on_start(bus, companion):  # noqa: ANN001
        probes.append(TruthProbe(bus, lambda n, e: float(terrain.height_m(n, e))))

    def blinder(f: Frame) -> Frame:
        assert blind is not None
        if blind[0] <= f.stamp_s < blind[1]:
            return dataclasses.replace(f, image=np.zeros_like(f.image))
        return f

    m, comp, _ = run(sc, seed, on_start=on_start, frame_filter=blinder if blind else None)
    p = probes[0]
    out = {
        "in_frame_pct": m.in_frame_pct,
        "fence_violations": m.fence_violations,
        "nonfinite_setpoints": m.nonfinite_setpoints,
        "geolocation_rmse_m": m.geolocation_rmse_m,
        "realtime_factor": m.realtime_factor,
    }
    return {"metrics": out, "probe": p, "companion": comp}


def drone_glitch(seed: int) -> None:
    base = load_scenario("drone-glitch")
    variants = {
        "configured": base,
        "no_nav_hold": dataclasses.replace(
            base, chase=dataclasses.replace(base.chase, hold_on_nav_fault=False)
        ),
        "no_reset_handling": dataclasses.replace(
            base, companion=dataclasses.replace(base.companion, position_jump_m=1000.0)
        ),
        "short_glitch_40_45": dataclasses.replace(
            base, faults=[base.faults[0], dataclasses.replace(base.faults[1], at_s=45.0)]
        ),
    }
    for name, sc in variants.items():
        r = _run(sc, seed)
        p: TruthProbe = r["probe"]  # type: ignore[assignment]
        comp = r["companion"]
        holds = p.state_times("NAV_HOLD")
        after = [t for t in p.state_times("FOLLOW") if holds and t > max(holds)]
        last = min(after, default=math.nan)
        row = dict(r["metrics"])  # type: ignore[arg-type]
        row.update(
            scenario="drone-glitch",
            variant=name,
            seed=seed,
            nav_holds=len(p.state_times("NAV_HOLD")),
            resets=[round(float(np.hypot(*d[:2])), 1) for _, d in comp.position_resets],
            last_resume_s=round(last, 2),
            in_frame_glitch_40_70_pct=round(p.in_frame_pct(40.0, 70.0), 2),
            in_frame_after_recovery_pct=round(p.in_frame_pct(last if last == last else 70.0), 2),
            max_vehicle_subject_m_40_70=round(p.max_vehicle_distance_m(40.0, 70.0), 1),
            vehicle_travel_across_reset1_m=round(p.vehicle_travel_m(47.0, 49.5), 2),
            # what the companion's tracker did (not ground truth): a subject track carried
            # across both resets is re-identified 0 times and ends with id 1
            subject_reidentified=comp.tracker.totals.reidentified,
            tracks_born=comp.tracker.totals.births,
            subject_id_at_end=comp.tracker.subject.subject_id,
        )
        print(json.dumps(row))


def beacon_glitch(seed: int) -> None:
    base = load_scenario("beacon-glitch")
    no_beacon = dataclasses.replace(
        base, companion=dataclasses.replace(base.companion, beacon_sysid=-1)
    )
    for name, sc, blind in (
        ("configured", base, None),
        ("blind_38_55_with_beacon", base, (38.0, 55.0)),
        ("blind_38_55_without_beacon", no_beacon, (38.0, 55.0)),
    ):
        r = _run(sc, seed, blind)
        p: TruthProbe = r["probe"]  # type: ignore[assignment]
        comp = r["companion"]
        row = dict(r["metrics"])  # type: ignore[arg-type]
        row.update(
            scenario="beacon-glitch",
            variant=name,
            seed=seed,
            beacon_accepted=comp.beacon_accepted,
            beacon_rejected=comp.beacon_rejected,
            beacon_fused=comp.beacon_fused,
            max_setpoint_from_subject_m_40_47=round(p.max_setpoint_distance_m(40.0, 47.0), 1),
            max_vehicle_from_subject_m_40_47=round(p.max_vehicle_distance_m(40.0, 47.0), 1),
        )
        if blind:
            row.update(
                max_vehicle_from_subject_m_blind=round(p.max_vehicle_distance_m(*blind), 1),
                in_frame_after_blind_pct=round(p.in_frame_pct(blind[1], blind[1] + 10.0), 2),
            )
        print(json.dumps(row))


def ski(seed: int) -> None:
    base = load_scenario("ski")
    flat = dataclasses.replace(
        base,
        companion=dataclasses.replace(base.companion, terrain_file=""),
        envelope=EnvelopeConfig(1000.0, 5.0, 4.0, 100.0, "home"),
    )
    for name, sc in (("terrain_map", base), ("no_terrain_map", flat)):
        r = _run(sc, seed)
        p: TruthProbe = r["probe"]  # type: ignore[assignment]
        row = dict(r["metrics"])  # type: ignore[arg-type]
        row.update(
            scenario="ski",
            variant=name,
            seed=seed,
            min_height_above_terrain_m_after_10s=round(p.min_height_above_terrain_m(10.0), 2),
            min_setpoint_above_terrain_m=round(p.min_setpoint_above_terrain_m(), 2),
            lowest_below_home_m=round(max(float(v[2]) for _, v, _ in p.world), 1),
        )
        print(json.dumps(row))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", choices=("drone-glitch", "beacon-glitch", "ski"))
    a = ap.parse_args()
    for name, fn in (
        ("drone-glitch", drone_glitch),
        ("beacon-glitch", beacon_glitch),
        ("ski", ski),
    ):
        if a.only in (None, name):
            fn(a.seed)


if __name__ == "__main__":
    main()
