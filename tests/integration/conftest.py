"""Fixtures of the integration tests."""

import dataclasses

import numpy as np
import pytest

from chasecam.app.fault_probe import TruthProbe
from chasecam.app.run_sim import run
from chasecam.sim.world.terrain import Terrain


def _run_probed(sc, seed, duration_s, blind=None, on_start=None):
    """(metrics, companion, probe) of one run; ``blind`` = (t0, t1) blacks the camera out;
    ``on_start(bus, companion)`` subscribes more watchers."""
    terrain = Terrain(sc.world)
    probes = []
    extra = on_start

    def on_start(bus, companion):
        probes.append(TruthProbe(bus, lambda n, e: float(terrain.height_m(n, e))))
        if extra is not None:
            extra(bus, companion)

    def blinder(f):
        if blind[0] <= f.stamp_s < blind[1]:
            return dataclasses.replace(f, image=np.zeros_like(f.image))
        return f

    m, comp, _ = run(
        sc, seed, duration_s, on_start=on_start, frame_filter=blinder if blind else None
    )
    return m, comp, probes[0]


@pytest.fixture(scope="session")
def run_probed():
    """A closed-loop run with a truth probe (see ``_run_probed``)."""
    return _run_probed
