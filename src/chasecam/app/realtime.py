"""``chasecam sim --web``: the lockstep closed loop paced to the wall clock, with the page.

A rehearsal of the field: the simulated vehicle, world and camera and the companion run
on one thread as in ``chasecam sim`` (same scenario, same seed, same pipeline), but each
physics step waits for the wall clock (``speed`` × real time), so a person at the page
sees the chase as it would happen. The operator's commands are drained from the queue
once a step, on that thread, exactly as ``LiveRunner.step`` does.
"""

from __future__ import annotations

import dataclasses
import threading
import time

from chasecam.app.run_sim import ClosedLoop
from chasecam.app.scenario import Scenario
from chasecam.companion.operator import CommandQueue, Operator


class PacedSim:
    """The closed loop at real-time pace, with the operator's command queue.

    Parameters
    ----------
    scenario : Scenario
        What to fly.
    seed : int
        Its seed.
    mode_changes : bool
        Let the operator change modes (hold, RTL, land): the deployment's
        ``consent.mode_changes``.
    """

    def __init__(self, scenario: Scenario, seed: int, mode_changes: bool = False) -> None:
        if mode_changes:
            consent = dataclasses.replace(scenario.consent, mode_changes=True)
            scenario = dataclasses.replace(scenario, consent=consent)
        self.scenario = scenario
        self.loop = ClosedLoop(scenario, seed)
        self.companion = self.loop.companion
        self.operator = Operator(self.companion, self.loop.sim.camera)
        self.commands = CommandQueue()
        self.stop_event = threading.Event()
        self.steps = 0
        self.late_s = 0.0  # how far the loop fell behind the wall clock, at most

    @property
    def t_s(self) -> float:
        """Simulated time, s."""
        return self.loop.sim.t_s

    def step(self) -> None:
        """One physics step, after the operator's queued commands."""
        self.commands.drain(self.operator)
        self.loop.step()
        self.steps += 1

    def fast_forward(self, until_s: float) -> None:
        """Run in lockstep as fast as possible to ``until_s`` (e.g. past take-off)."""
        while self.t_s < until_s and not self.stop_event.is_set():
            self.step()

    def run(self, duration_s: float, speed: float = 1.0) -> None:
        """Run until ``duration_s`` simulated seconds (or :meth:`stop`) at ``speed``."""
        t0_wall, t0_sim = time.monotonic(), self.t_s
        while self.t_s < duration_s and not self.stop_event.is_set():
            self.step()
            ahead = (self.t_s - t0_sim) / speed - (time.monotonic() - t0_wall)
            if ahead > 0.001:
                time.sleep(ahead)
            else:
                self.late_s = max(self.late_s, -ahead)

    def stop(self) -> None:
        """Ask :meth:`run` to return (any thread)."""
        self.stop_event.set()
