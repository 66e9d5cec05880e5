"""Renderer benchmark (prints numbers; not a test).

1. Median time of one 640×480 frame with 10 actors and trees (flat ground, ideal lens,
   and again through a distorted lens), on one OpenCV thread.
2. Real-time factor of rendering a 60 s scenario at 30 fps: the world is stepped at the
   simulation rate and every frame rendered from a camera that follows the subject (no
   vehicle or companion: this is the renderer's share of a closed-loop run).

Both wall-clock and CPU (process) time are printed: the CPU figure is the steadier one on
a shared machine (per frame both its mean and its median; the median is the goal's
figure, the mean also carries the frames another process's load slowed). Each figure is
also given as a ratio to a reference measured through the same run (as ``chasecam bench
--perf`` does): the CPU time of one ``cv2.cvtColor`` (BGR→HSV) of a 640×480 frame, timed
between the frames, so that runs on a loaded or a different machine compare.
Each timing starts after one warm-up frame (the first frame of a renderer also loads the
compiled loops of ``sim/render/kernels.py``: that one-off cost is printed on its own).

``--against DIR`` instead compares this checkout's renderer with another checkout's (for
example ``main``): both are loaded into this one process, build the same scenes, and render
them frame by frame alternately (2 × ``--frames`` frames each), so that the load of a shared
machine falls on both alike; it prints both medians (CPU ms a frame) and their ratio.

Usage: ``python benchmarks/bench_render.py [--frames N] [--seconds S] [--against DIR]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import cv2
import numpy as np

from chasecam.app.scenario import load_scenario
from chasecam.geometry import R_NC_from_gimbal
from chasecam.sim.config import ActorConfig, CameraConfig, TreesConfig, WorldConfig
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.world import World


def _pose_behind(target: np.ndarray, back_m: float = 14.0) -> tuple[np.ndarray, np.ndarray]:
    pos = target + np.array([-back_m, -4.0, -11.0])
    d = target - pos
    return pos, R_NC_from_gimbal(math.atan2(d[1], d[0]), math.atan2(-d[2], math.hypot(d[0], d[1])))


_REF_IMG = np.full((480, 640, 3), 90, np.uint8)
_ref_cpu: list[float] = []


def _reference() -> None:
    """Time the reference op (cvtColor BGR→HSV of 640×480) once, CPU s, into ``_ref_cpu``."""
    c0 = time.process_time()
    for _ in range(4):
        cv2.cvtColor(_REF_IMG, cv2.COLOR_BGR2HSV)
    _ref_cpu.append((time.process_time() - c0) / 4)


def frame_times(
    k1: float, frames: int, n_actors: int = 10, n_trees: int = 60
) -> tuple[float, float, float, int]:
    """Median wall, mean CPU and median CPU ms per frame of ``n_actors`` among ``n_trees``
    trees, and how many actors are in view."""
    cfg = WorldConfig(trees=TreesConfig(count=n_trees, radius_m=45.0, clear_radius_m=0.0))
    actors = [
        ActorConfig(
            start_n_m=15.0 + 2.0 * (i % 5),
            start_e_m=-6.0 + 3.0 * (i // 5),
            heading_deg=36.0 * i,
            is_subject=i == 0,
        )
        for i in range(n_actors)
    ]
    world = World(actors, np.random.default_rng(1), cfg)
    cam_cfg = CameraConfig(k1=k1)
    r = Renderer(camera_from_config(cam_cfg), np.random.default_rng(2), cam_cfg, cfg)
    wall, cpu = [], []
    in_view = 0
    r.render(*_pose_behind(np.zeros(3)), world.actors, world.trees)  # warm-up
    for _ in range(frames):
        world.step(1 / 30)
        middle = np.mean([a.centre_ned_m() for a in world.actors], axis=0)
        pos, R_NC = _pose_behind(middle, back_m=24.0)
        w0, c0 = time.perf_counter(), time.process_time()
        _, truths = r.render(pos, R_NC, world.actors, world.trees)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
        in_view = sum(t.in_image for t in truths)
        _reference()
    return (
        statistics.median(wall) * 1e3,
        statistics.mean(cpu) * 1e3,
        statistics.median(cpu) * 1e3,
        in_view,
    )


def realtime_factor(name: str, seconds: float) -> tuple[float, float, int]:
    """(wall, CPU) real-time factor of stepping and rendering ``name`` for ``seconds``."""
    sc = load_scenario(name)
    world = World(sc.actors, np.random.default_rng(1), sc.world)
    r = Renderer(camera_from_config(sc.camera), np.random.default_rng(2), sc.camera, sc.world)
    dt, fps = 0.01, sc.camera.fps
    r.render(*_pose_behind(world.subject.centre_ned_m()), world.present_actors(), world.trees)
    w0, c0 = time.perf_counter(), time.process_time()
    frames = 0
    t = 0.0
    next_frame = 0.0
    while t < seconds:
        world.step(dt)
        t += dt
        if t + 1e-9 >= next_frame:
            next_frame += 1 / fps
            pos, R_NC = _pose_behind(world.subject.centre_ned_m())
            r.render(pos, R_NC, world.present_actors(), world.trees, t)
            frames += 1
            if frames % 10 == 0:  # outside the timed loop's share: subtracted below
                p0, q0 = time.perf_counter(), time.process_time()
                _reference()
                w0 += time.perf_counter() - p0
                c0 += time.process_time() - q0
    return seconds / (time.perf_counter() - w0), seconds / (time.process_time() - c0), frames


def first_frame_s() -> float:
    """CPU s of a new renderer's first frame beyond a later one's (the compiled loops
    loaded from their cache, or compiled if there is none)."""
    cfg = WorldConfig(terrain="hills", trees=TreesConfig(count=10, radius_m=20.0))
    world = World([ActorConfig(start_n_m=10.0, is_subject=True)], np.random.default_rng(1), cfg)
    cam_cfg = CameraConfig(k1=-0.08)
    r = Renderer(camera_from_config(cam_cfg), np.random.default_rng(2), cam_cfg, cfg)
    pose = _pose_behind(world.subject.centre_ned_m())
    c0 = time.process_time()
    r.render(*pose, world.actors, world.trees)
    c1 = time.process_time()
    r.render(*pose, world.actors, world.trees)
    return (c1 - c0) - (time.process_time() - c1)


def _load_other(root: str):
    """This script's module as loaded from checkout ``root`` (its own chasecam package)."""
    import importlib.util
    import sys
    from pathlib import Path

    src = str(Path(root, "src").resolve())
    here = {k: v for k, v in sys.modules.items() if k == "chasecam" or k.startswith("chasecam.")}
    for k in here:
        del sys.modules[k]
    sys.path.insert(0, src)
    try:
        spec = importlib.util.spec_from_file_location(
            "bench_render_other", Path(root, "benchmarks", "bench_render.py")
        )
        if spec is None or spec.loader is None:
            raise SystemExit(f"--against: no benchmarks/bench_render.py under {root}")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(src)
        for k in [k for k in sys.modules if k == "chasecam" or k.startswith("chasecam.")]:
            del sys.modules[k]
        sys.modules.update(here)
    got = mod.Renderer.render.__code__.co_filename
    if not got.startswith(src):
        raise SystemExit(f"--against: loaded the renderer from {got}, not from {src}")
    return mod


def _scene(mod, what):
    """A world and renderer built by ``mod`` (this script as loaded from one checkout):
    ``what`` is (k1, actors, trees) for the benchmark scene, or a scenario name."""
    if isinstance(what, str):
        sc = mod.load_scenario(what)
        world = mod.World(sc.actors, np.random.default_rng(1), sc.world)
        cam_cfg, world_cfg = sc.camera, sc.world
    else:
        k1, n_actors, n_trees = what
        world_cfg = mod.WorldConfig(
            trees=mod.TreesConfig(count=n_trees, radius_m=45.0, clear_radius_m=0.0)
        )
        actors = [
            mod.ActorConfig(
                start_n_m=15.0 + 2.0 * (i % 5),
                start_e_m=-6.0 + 3.0 * (i // 5),
                heading_deg=36.0 * i,
                is_subject=i == 0,
            )
            for i in range(n_actors)
        ]
        world = mod.World(actors, np.random.default_rng(1), world_cfg)
        cam_cfg = mod.CameraConfig(k1=k1)
    cam = mod.camera_from_config(cam_cfg)
    return world, mod.Renderer(cam, np.random.default_rng(2), cam_cfg, world_cfg)


def _step_and_render(mod, world, r, what, i: int) -> float:
    """One frame of ``what`` (as :func:`frame_times` / :func:`realtime_factor` step and
    render it), CPU s."""
    c0 = time.thread_time()
    if isinstance(what, str):
        for _ in range(3):  # 100 Hz world, 30 fps camera
            world.step(0.01)
        pos, R_NC = mod._pose_behind(world.subject.centre_ned_m())
        r.render(pos, R_NC, world.present_actors(), world.trees, i / 30)
    else:
        world.step(1 / 30)
        middle = np.mean([a.centre_ned_m() for a in world.actors], axis=0)
        pos, R_NC = mod._pose_behind(middle, back_m=24.0)
        r.render(pos, R_NC, world.actors, world.trees)
    return time.thread_time() - c0


def against(root: str, frames: int) -> None:
    """This checkout's renderer against ``root``'s, frame by frame: both build the same
    scene, and each frame is rendered by one then the other (order alternating), so that
    the load of a shared machine falls on both alike. Prints median CPU ms a frame (world
    steps included) for both and their ratio."""
    import sys

    other = _load_other(root)
    this = sys.modules[__name__]
    cases = [
        ("640x480 10 actors + 60 trees, ideal lens", (0.0, 10, 60)),
        ("same, distorted lens (k1 -0.08)", (-0.08, 10, 60)),
        ("1 actor, no trees", (0.0, 1, 0)),
    ] + [
        (f"scenario {n!r} (3 world steps + 1 frame)", n) for n in ("walk", "trees", "crowd", "run")
    ]
    print(f"median CPU ms a frame over {frames} frames, rendered alternately; other = {root}")
    for name, what in cases:
        built = [(m, *_scene(m, what)) for m in (other, this)]
        for m, world, r in built:  # warm-up (compiled loops loaded, lazy maps built)
            _step_and_render(m, world, r, what, 0)
        ts: list[list[float]] = [[], []]
        for i in range(frames):
            for k in (0, 1) if i % 2 == 0 else (1, 0):
                ts[k].append(_step_and_render(*built[k], what, i + 1))
        a, b = statistics.median(ts[0]) * 1e3, statistics.median(ts[1]) * 1e3
        extra = (
            f", {1e3 / 30 / b:.1f}x vs {1e3 / 30 / a:.1f}x real time"
            if isinstance(what, str)
            else ""
        )
        print(f"{name}: other {a:.2f} ms, this {b:.2f} ms; this / other {b / a:.3f}{extra}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=300, help="frames per timing (default 300)")
    p.add_argument("--seconds", type=float, default=60.0, help="scenario seconds (default 60)")
    p.add_argument("--against", metavar="DIR", help="compare with the checkout at DIR")
    args = p.parse_args()
    cv2.setNumThreads(1)
    if args.against:
        against(args.against, 2 * args.frames)
        return
    print(f"first frame of a renderer (compiled loops loaded): +{first_frame_s() * 1e3:.0f} ms CPU")

    def ref_ms() -> float:
        return statistics.median(_ref_cpu) * 1e3

    for k1, lens in ((0.0, "ideal lens"), (-0.08, "distorted lens (k1 -0.08)")):
        wall, cpu, cpu_med, seen = frame_times(k1, args.frames)
        print(
            f"640x480, 10 actors ({seen} in view) + 60 trees, {lens}: median {wall:.2f} ms "
            f"wall, mean {cpu:.2f} ms CPU, median {cpu_med:.2f} ms CPU per frame = "
            f"{cpu / ref_ms():.1f} x reference (mean), {cpu_med / ref_ms():.1f} x (median)"
        )
    wall, cpu, cpu_med, _ = frame_times(0.0, args.frames, n_actors=1, n_trees=0)
    print(
        f"640x480, 1 actor, no trees (the walk): median {wall:.2f} ms wall, mean {cpu:.2f} ms "
        f"CPU, median {cpu_med:.2f} ms CPU per frame = {cpu / ref_ms():.1f} x reference"
    )
    for name in ("walk", "trees", "crowd", "run"):
        rt_wall, rt_cpu, frames = realtime_factor(name, args.seconds)
        per_frame = args.seconds / rt_cpu / frames * 1e3
        print(
            f"scenario {name!r}: {args.seconds:.0f} s at 30 fps ({frames} frames) rendered at "
            f"{rt_wall:.1f}x real time wall, {rt_cpu:.1f}x CPU ({per_frame:.2f} ms CPU a frame "
            f"with the world's steps = {per_frame / ref_ms():.1f} x reference)"
        )
    print(
        f"reference (cvtColor BGR->HSV 640x480, CPU, median of {len(_ref_cpu)}): {ref_ms():.3f} ms"
    )


if __name__ == "__main__":
    main()
