"""A companion that dies mid-chase: how far its last target carries the vehicle (lockstep).

The cross-process restart test (``test_fly_sitl.py``) measures the old companion's last
target to the new one's first (where the vehicle then is) in real time; this is the same
figure on the simulated clock, deterministic: follow the walker, stop the companion
without a word, let the vehicle fly on by itself past its GUID_TIMEOUT.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from chasecam.app.run_sim import ClosedLoop
from chasecam.app.scenario import load_scenario
from chasecam.msgs import topics as T

pytestmark = pytest.mark.slow


def _run_on_m(share: float, follow_s: float = 30.0, dead_s: float = 5.0) -> tuple[float, float]:
    """(distance from the last target to where the vehicle ends, m; its speed then, m/s)."""
    sc = load_scenario("walk")
    sc = dataclasses.replace(sc, chase=dataclasses.replace(sc.chase, feedforward_share=share))
    loop = ClosedLoop(sc, 1)
    last = []
    loop.bus.subscribe(T.SETPOINT, last.append)
    while loop.sim.t_s < follow_s:
        loop.step()
    assert loop.companion.supervisor.state == "FOLLOW"
    target = last[-1].pos_ned_m
    t_dead = loop.sim.t_s
    while loop.sim.t_s < t_dead + dead_s:  # the companion is gone: the vehicle alone
        loop.sim.step()
        loop.sim.vehicle.drain_packets()
    s = loop.sim.vehicle.body.state
    d = math.hypot(s.pos_ned_m[0] - target[0], s.pos_ned_m[1] - target[1])
    return d, math.hypot(s.vel_ned_m_s[0], s.vel_ned_m_s[1])


def test_a_dead_companions_last_target_carries_the_vehicle_a_third_as_far():
    short, v_short = _run_on_m(0.3)
    full, _ = _run_on_m(1.0)
    assert v_short < 0.3  # stopped by its guided timeout
    # the walker's 1.5 m/s × GUID_TIMEOUT 3 s = 4.5 m of run-on with the whole velocity
    assert full > 3.5, full
    assert short < 0.5 * full and short < 2.5, (short, full)
