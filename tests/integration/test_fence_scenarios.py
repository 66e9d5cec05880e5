"""The envelope's scenarios, scored from the simulator's truth: the drone stops at the
flight controller's polygon fence while the subject walks on and follows it back in, and
detours round an exclusion zone in its path, there and back."""

from __future__ import annotations

import numpy as np
import pytest

from chasecam.app.run_sim import run, truth_fence
from chasecam.app.scenario import load_scenario
from chasecam.msgs import topics as T


def _fly(name: str, seed: int = 1):  # type: ignore[no-untyped-def]
    sc = load_scenario(name)
    log: list[tuple[float, np.ndarray, np.ndarray]] = []
    frames: list[tuple[float, bool, np.ndarray]] = []

    def on_start(bus, comp) -> None:  # type: ignore[no-untyped-def]
        def world(wt) -> None:  # type: ignore[no-untyped-def]
            s = next(a for a in wt.actors if a.is_subject)
            log.append((wt.stamp_s, wt.vehicle_pos_ned_m.copy(), s.centre_ned_m.copy()))

        def frame(ft) -> None:  # type: ignore[no-untyped-def]
            s = next(a for a in ft.actors if a.is_subject)
            frames.append((ft.stamp_s, bool(s.in_image), np.array(s.centre_px)))

        bus.subscribe(T.TRUTH_WORLD, world)
        bus.subscribe(T.TRUTH_FRAME, frame)

    m, comp, sim = run(sc, seed, on_start=on_start)
    return sc, m, comp, sim, log, frames


@pytest.mark.slow
def test_the_drone_stops_at_the_fc_polygon_and_follows_the_subject_back() -> None:
    sc, m, comp, sim, log, frames = _fly("fence-polygon")
    fence = truth_fence(sc)
    assert comp.supervisor.envelope.fc is not None and comp.supervisor.envelope.fc.enabled
    assert len(sim.vehicle.fence_store.items) == 6
    assert m.fence_violations == 0 and m.altitude_violations == 0 and m.nonfinite_setpoints == 0
    beyond = [(t, v) for t, v, s in log if t > 20 and fence.breached(s[:2])]
    assert sum(1 for _ in beyond) * 0.1 > 10.0  # the subject was out for over 10 s
    # the vehicle waited at the fence's north edge (45 m) minus the margin (5 m)
    assert max(v[0] for _, v in beyond) <= 41.0
    assert max(v[0] for _, v in beyond) >= 38.0
    t_back = max(t for t, _ in beyond)
    out = [ok for t, ok, _ in frames if t > 20 and any(abs(t - tb) < 0.05 for tb, _ in beyond)]
    assert np.mean(out) >= 0.99  # the camera kept the subject while it was beyond
    # and it followed again: 20 s after the subject came back it is chasing it south
    later = [(v, s) for t, v, s in log if t_back + 20 < t < t_back + 30]
    assert later and all(v[0] < 20.0 for v, _ in later)
    assert all(10.0 < np.hypot(*(v[:2] - s[:2])) < 21.0 for v, s in later)
    assert "Polygon fence breached" not in sim.vehicle.statustexts


@pytest.mark.slow
def test_the_drone_detours_round_the_exclusion_zone_there_and_back() -> None:
    sc, m, comp, sim, log, frames = _fly("exclusion-zone")
    assert m.fence_violations == 0 and m.altitude_violations == 0 and m.nonfinite_setpoints == 0
    assert m.in_frame_pct >= 99.0
    zone = np.array([[62, -10], [62, 14], [78, 14], [78, -10]], float)
    lo, hi = zone.min(axis=0), zone.max(axis=0)

    def clearance(p: np.ndarray) -> float:
        d = np.maximum(np.maximum(lo - p[:2], p[:2] - hi), 0.0)
        return float(np.hypot(*d))

    assert min(clearance(v) for _, v, _ in log) >= 4.0  # margin 5 m, less the overshoot
    norths = [v[0] for t, v, _ in log]
    assert max(norths) > hi[0] + 5.0  # it went round to the far side
    t_far = next(t for t, v, _ in log if v[0] > hi[0] + 5.0)
    assert any(v[0] < lo[0] - 5.0 for t, v, _ in log if t > t_far)  # and back round
    assert comp.supervisor.envelope.detours > 0
