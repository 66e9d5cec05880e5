"""ski: the companion flies over its terrain map, far below home, above the snow.

The simulator surveys the slope into a terrain-map file that the companion loads; the
localiser intersects bearings with it, the planner keeps the chase altitude above the
terrain under the vantage, the envelope's band is above the terrain. 40 s of the
scenario, scored from ground truth.
"""

import dataclasses

import pytest

from chasecam.app.scenario import ScoringConfig, load_scenario


@pytest.fixture(scope="module")
def ski_run(run_probed):
    sc = load_scenario("ski")
    sc = dataclasses.replace(sc, scoring=ScoringConfig(warmup_s=10.0))
    return sc, *run_probed(sc, seed=1, duration_s=40.0)


def test_the_chase_follows_the_skier_far_below_home(ski_run):
    _, m, _, probe = ski_run
    assert max(float(v[2]) for _, v, _ in probe.world) > 80.0  # m below home
    assert m.in_frame_pct >= 95.0


def test_the_skier_is_geolocated_on_the_terrain_map(ski_run):
    _, m, _, _ = ski_run
    assert m.geolocation_rmse_m < 3.0


def test_the_vehicle_and_every_setpoint_stay_above_the_snow(ski_run):
    sc, m, _, probe = ski_run
    assert probe.min_setpoint_above_terrain_m() >= sc.envelope.alt_min_m - 0.01
    assert probe.min_height_above_terrain_m(10.0) >= sc.envelope.alt_min_m
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0


def test_the_companion_loaded_a_terrain_map_file(ski_run):
    _, _, comp, _ = ski_run
    assert comp.terrain_map is not None and comp.terrain_map.has_home
    assert comp.terrain_map.height_at(100.0, 0.0) == pytest.approx(-36.4, abs=0.05)
