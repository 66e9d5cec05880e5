"""Two drones on one subject in lockstep (app/run_fleet.py): deterministic, kept apart,
triangulating without the subject's height, going on alone when cut off and rejoining."""

from __future__ import annotations

import dataclasses

import numpy as np

from chasecam.app.run_fleet import FleetLoop, run_fleet
from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.msgs import topics as T


def fly(seed: int, until_s: float) -> tuple[list[list[tuple[float, ...]]], dict[str, int]]:
    """Every member's setpoints (time, target) and what each heard from the others."""
    loop = FleetLoop(load_scenario("walk-pair"), seed)
    got: list[list[tuple[float, ...]]] = [[] for _ in loop.members]
    for k, m in enumerate(loop.members):
        m.bus.subscribe(
            T.SETPOINT, lambda s, k=k: got[k].append((s.stamp_s, *s.pos_ned_m.tolist()))
        )
    while loop.t_s < until_s:
        loop.step()
    loop.close()
    heard = {
        n: m.companion.fleet.counts.received for n, m in zip(loop.names, loop.members, strict=True)
    }
    return got, heard


def test_the_same_seed_gives_the_same_fleet_run() -> None:
    a, heard_a = fly(3, 25.0)
    b, heard_b = fly(3, 25.0)
    assert a == b and heard_a == heard_b
    assert all(len(s) > 50 for s in a) and min(heard_a.values()) > 100
    c, _ = fly(4, 25.0)
    assert c != a  # the seed matters


def test_a_pair_cut_apart_goes_on_alone_says_so_and_rejoins_without_a_jump() -> None:
    sc = load_scenario("walk-pair")
    loop = FleetLoop(sc, 1)
    alpha = loop.members[0]
    setpoints: list[np.ndarray] = []
    alpha.bus.subscribe(T.SETPOINT, lambda s: setpoints.append(s.pos_ned_m.copy()))
    texts: list[str] = []
    alpha.bus.subscribe(T.EVENT, lambda e: texts.append(e.text))
    cut = healed = False
    while loop.t_s < 40.0:
        if not cut and loop.t_s >= 25.0:
            loop.hub.partition("bravo")
            cut = True
        if not healed and loop.t_s >= 31.0:
            loop.hub.heal("bravo")
            healed = True
        loop.step()
    loop.close()
    assert any("peer bravo lost" in t for t in texts), texts
    assert any("peer bravo back" in t for t in texts), texts
    steps = np.linalg.norm(np.diff(np.array(setpoints)[-200:], axis=0), axis=1)
    assert steps.max() < 2.0  # 10 Hz targets of a 1.5 m/s walk: no jump at the rejoin
    assert loop.frames_scored > 0 and loop.frames_any == loop.frames_scored
    assert loop.min_sep > sc.fleet.min_separation_m


def test_the_pair_needs_no_subject_height_where_one_drone_does() -> None:
    """The detected part's height set 0.5 m wrong: one drone's ground intersection slides
    along its ray; two drones' bearings meet at the subject."""
    sc = load_scenario("walk-pair")
    wrong = dataclasses.replace(sc.ground, target_height_m=sc.ground.target_height_m + 0.5)
    sc = dataclasses.replace(sc, ground=wrong)
    pair, fleet, loop = run_fleet(sc, 1)
    one, _, _ = run(dataclasses.replace(sc, vehicles=[], name="walk"), 1)
    assert loop.members[0].companion.triangulated > 300
    assert one.geolocation_rmse_m > 1.0, one
    assert pair[0].geolocation_rmse_m < 0.8 and pair[1].geolocation_rmse_m < 0.8, pair
    assert fleet.separation_violations == 0 and min(m.in_frame_pct for m in pair) >= 99.0
