"""Performance benchmarks of the pipeline's stages, printed as numbers (not timed tests).

Each figure is a median over repeats on this machine. Because shared machines vary,
each is also given as a ratio to a reference measured in the same run: the cost of one
``cv2.cvtColor(BGR→HSV)`` of a 640×480 frame, a fixed piece of work every machine does.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import cv2
import numpy as np

from chasecam.geometry import R_NC_from_gimbal
from chasecam.localisation import CameraPose, GroundLocaliser
from chasecam.msgs import Detection, Frame, Observation, ObservationSet
from chasecam.perception import ColourBlobDetector
from chasecam.sim.config import ActorConfig
from chasecam.sim.render import Renderer
from chasecam.sim.vehicle import Home, SimVehicle
from chasecam.sim.world import World
from chasecam.tracking import MultiTargetTracker


def _median_s(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run_perf(repeats: int = 200) -> dict[str, float]:
    """Measure every stage; returns name → value (ms per call unless the name says)."""
    from chasecam.geometry import PinholeCamera

    cam = PinholeCamera.from_hfov(640, 480, 70.0)
    rng = np.random.default_rng(0)
    renderer = Renderer(cam, rng, 3.0)
    world = World(
        [
            ActorConfig(start_n_m=15.0 + 2 * i, start_e_m=-5.0 + i, is_subject=i == 0)
            for i in range(10)
        ],
        rng,
    )
    pos = np.array([0.0, 0.0, -12.0])
    R = R_NC_from_gimbal(0.0, math.radians(-35))
    img, _ = renderer.render(pos, R, world.actors)
    frame = Frame(0.0, img, 1)
    ref = _median_s(lambda: cv2.cvtColor(img, cv2.COLOR_BGR2HSV), repeats)
    out: dict[str, float] = {"reference_cvtColor_ms": ref * 1e3}
    out["render_10_actors_ms"] = (
        _median_s(lambda: renderer.render(pos, R, world.actors), repeats) * 1e3
    )
    det = ColourBlobDetector()
    out["colour_detector_ms"] = _median_s(lambda: det.detect(frame), repeats) * 1e3
    loc = GroundLocaliser(cam)
    pose = CameraPose(0.0, pos, np.eye(3) * 0.09, 0.0, math.radians(-35), 0.0, 0.017, 0.017, 0.017)
    dets = tuple(
        Detection(
            0.0, 1, np.array([100.0 + 4 * i, 300.0 + i]), np.eye(2), np.zeros(4), 1.0, "bench"
        )
        for i in range(100)
    )
    out["localise_100_detections_us_per_det"] = (
        _median_s(lambda: loc.localise(dets, pose), max(20, repeats // 5)) * 1e6 / 100
    )
    trk = MultiTargetTracker()  # the tracker the companion runs
    k = [0]

    def step() -> None:
        k[0] += 1
        t = k[0] / 30
        trk.step(
            ObservationSet(
                t, (Observation(t, np.array([t, 0.0, -1.0]), np.eye(3) * 0.1, "camera"),)
            )
        )

    out["tracker_step_us"] = _median_s(step, repeats) * 1e6
    vehicle = SimVehicle(Home(-31.98, 115.82, 20.0), np.random.default_rng(1))
    t0 = time.perf_counter()
    for _ in range(6000):  # 60 s at 100 Hz, telemetry off but heartbeat
        vehicle.step(0.01)
        vehicle.drain()
    out["vehicle_alone_realtime_factor_x"] = 60.0 / (time.perf_counter() - t0)
    for key in list(out):
        if key.endswith("_ms") and key != "reference_cvtColor_ms":
            out[key.replace("_ms", "_per_reference")] = out[key] / out["reference_cvtColor_ms"]
    return out
