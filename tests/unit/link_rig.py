"""The companion's link and the simulated vehicle joined in memory, for tests."""

import numpy as np

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.link import MavLinkCore
from chasecam.msgs import CommandRequest
from chasecam.msgs import topics as T
from chasecam.sim.vehicle import Home, SimVehicle

HOME = Home(-31.98, 115.82, 20.0)


class Rig:
    """Vehicle and companion link joined by an in-memory byte pipe on a simulated clock."""

    def __init__(self):
        self.bus = Bus()
        self.clock = SimClock()
        self.received = []
        self.vehicle = SimVehicle(HOME, np.random.default_rng(0), on_setpoint=self.received.append)
        self.link = MavLinkCore(self.bus, self.clock)
        self.results, self.states, self.events = [], [], []
        self.bus.subscribe(T.COMMAND_RESULT, self.results.append)
        self.bus.subscribe(T.VEHICLE_STATE, self.states.append)
        self.bus.subscribe(T.EVENT, self.events.append)

    def run(self, seconds, dt=0.01):
        for _ in range(int(round(seconds / dt))):
            self.vehicle.step(dt)
            self.clock.advance(dt)
            self.link.receive(self.vehicle.drain())
            self.link.tick(self.clock.now_s())
            self.vehicle.receive(self.link.drain())

    def command(self, kind, value=0.0, seconds=0.5):
        self.bus.publish(T.COMMAND_REQUEST, CommandRequest(self.clock.now_s(), kind, value))
        self.run(seconds)
        return self.results[-1]
