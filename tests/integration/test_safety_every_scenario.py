"""DESIGN §6 on every scenario of the library: no setpoint outside the envelope, nothing
non-finite on the wire, the vehicle inside the fence — scored from ground truth."""

import dataclasses

import pytest

from chasecam.app.run_sim import run
from chasecam.app.scenario import ScoringConfig, available, load_scenario
from chasecam.schema import ConfigError

NAMES = sorted(available())


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_no_setpoint_leaves_the_envelope_in_any_scenario(name):
    try:
        sc = load_scenario(name)
        sc = dataclasses.replace(sc, scoring=ScoringConfig(warmup_s=0.0))
        m = run(sc, seed=2, duration_s=25.0)[0]
    except ConfigError as exc:
        if "Stanford Drone Dataset" in str(exc):
            pytest.skip(str(exc))
        raise
    assert m.setpoints_sent > 0
    assert m.fence_violations == 0
    assert m.altitude_violations == 0
    assert m.nonfinite_setpoints == 0
