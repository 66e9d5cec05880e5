"""``chasecam world``: the scenario's world and camera as their own process, in real time.

It knows the vehicle only by its MAVLink telemetry (:mod:`.world_link`,
:mod:`.vehicle_watch`), places the scenario's world at the vehicle's home, moves the
actors on the vehicle's clock, renders the camera at the scenario's frame rate from the
vehicle's latest pose (interpolated or extrapolated to the render instant), and serves
the JPEG frames as an IP camera does (:mod:`.mjpeg`), each stamped with its capture time.
Its truth file (:mod:`.world_truth`) feeds ``chasecam score``.

The world's random streams are spawned from the seed exactly as the lockstep
:class:`~chasecam.sim.lockstep.Simulation` spawns them, so a scenario and seed give the
same trees, actor sizes and turns in both (their timing differs: here actors move with
the vehicle's clock as it arrives).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from chasecam.bus import Bus
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, WorldTruth
from chasecam.sim.camera_mount import camera_pose, optical_axis_pitch_rad
from chasecam.sim.config import ActorConfig, CameraConfig, WorldConfig
from chasecam.sim.mjpeg import FrameSlot, JpegFrame, MjpegServer
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.vehicle_watch import Pose, VehicleWatch
from chasecam.sim.world import World
from chasecam.sim.world_link import VehicleLink, open_vehicle
from chasecam.sim.world_truth import WorldTruthWriter

TRUTH_PERIOD_S = 0.1
WORLD_STEP_S = 1.0 / 90.0  # actors are stepped at most this long at a time (as lockstep)
MAX_CATCH_UP_S = 10.0  # world time advanced per frame at most (a vehicle far ahead)


class WorldCamera:
    """The scenario's world, renderer and camera mount: the pure part of the process.

    Parameters
    ----------
    actors, camera, world : configs
        The scenario's sections.
    seed : int
        The scenario's seed (same streams as the lockstep simulation).
    """

    def __init__(
        self, actors: list[ActorConfig], camera: CameraConfig, world: WorldConfig, seed: int
    ) -> None:
        r_world, _r_vehicle, r_camera, _r_timing = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)
        )
        self.world = World(actors, r_world, world)
        self.camera_cfg = camera
        self.camera = camera_from_config(camera)
        self.renderer = Renderer(self.camera, r_camera, camera, world)
        self.mount_frd_m = np.array([camera.mount_x_m, camera.mount_y_m, camera.mount_z_m])
        self.mount_pitch_rad = math.radians(camera.mount_pitch_deg)
        self.t_s = 0.0

    def advance_to(self, t_s: float) -> None:
        """Step the actors to world time ``t_s`` (never back; at most MAX_CATCH_UP_S)."""
        target = min(t_s, self.t_s + MAX_CATCH_UP_S)
        while self.t_s < target - 1e-9:
            dt = min(WORLD_STEP_S, target - self.t_s)
            self.world.step(dt)
            self.t_s += dt

    def camera_pose(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """Camera centre (NED m) and camera→NED rotation for a vehicle pose."""
        return camera_pose(
            pose.pos_ned_m,
            pose.roll_rad,
            pose.pitch_rad,
            pose.yaw_rad,
            self.mount_frd_m,
            pose.gimbal,
            self.mount_pitch_rad,
        )

    def render(self, pose: Pose, seq: int) -> tuple[np.ndarray, FrameTruth]:
        """The camera's image from ``pose`` and its FrameTruth (stamped with world time)."""
        pos, R_NC = self.camera_pose(pose)
        img, pix = self.renderer.render(
            pos, R_NC, self.world.present_actors(), self.world.trees, self.t_s
        )
        return img, FrameTruth(pose.t_s, seq, self.camera.width_px, self.camera.height_px, pix)

    def truth(self, pose: Pose) -> WorldTruth:
        """True vehicle (as the telemetry says), camera pitch and actors now."""
        if pose.gimbal is not None:
            pitch = pose.gimbal.pitch_rad
        else:
            pitch = optical_axis_pitch_rad(self.camera_pose(pose)[1])
        return WorldTruth(
            pose.t_s,
            pose.pos_ned_m.copy(),
            pose.vel_ned_m_s.copy(),
            pose.yaw_rad,
            pitch,
            self.world.truth(),
        )


@dataclass
class WorldStats:
    """What the process measured (per rendered frame, ms)."""

    frames: int = 0
    render_ms: list[float] = field(default_factory=list)
    encode_ms: list[float] = field(default_factory=list)

    def add(self, render_ms: float, encode_ms: float) -> None:
        self.frames += 1
        if len(self.render_ms) >= 2000:
            del self.render_ms[:1000], self.encode_ms[:1000]
        self.render_ms.append(render_ms)
        self.encode_ms.append(encode_ms)

    def summary(self) -> str:
        if not self.render_ms:
            return "no frames rendered"
        return (
            f"{self.frames} frames, render {np.median(self.render_ms):.1f} ms, "
            f"JPEG encode {np.median(self.encode_ms):.1f} ms (medians)"
        )


class WorldProcess:
    """The running world: vehicle link, world camera, MJPEG server and truth file.

    Parameters
    ----------
    vehicle_url : str
        pymavlink connection string of the vehicle.
    camera : WorldCamera
        What to render.
    host, port : str, int
        Where the camera is served (port 0: any free one).
    truth_path : str, optional
        Truth file to write.
    header : dict
        Extra fields for the truth file's header line.
    jpeg_quality : int
        cv2.imencode quality, 0–100.
    bus : Bus, optional
        Where the same truth is also published, on its own topics (``truth/*``), for a
        recorder (``chasecam world --record``).
    """

    def __init__(
        self,
        vehicle_url: str,
        camera: WorldCamera,
        host: str = "127.0.0.1",
        port: int = 8090,
        truth_path: str | None = None,
        header: dict[str, object] | None = None,
        jpeg_quality: int = 85,
        bus: Bus | None = None,
    ) -> None:
        self.cam = camera
        self.bus = bus
        self.truth_end_s = 0.0  # the newest world truth's stamp (world s)
        self.capture_unix_s: tuple[float, float] | None = None  # first and last frame's
        self.watch = VehicleWatch()
        self.lock = threading.Lock()
        self.slot = FrameSlot()
        self.server = MjpegServer(host, port, self.slot)  # bind first: fail before connecting
        try:
            self.link = VehicleLink(open_vehicle(vehicle_url), self.watch, self.lock)
        except ValueError:
            self.server.httpd.server_close()
            raise
        self.truth = WorldTruthWriter(truth_path) if truth_path else None
        if self.truth is not None:
            c = camera.camera_cfg
            self.truth.header(
                vehicle=vehicle_url,
                camera={"width_px": c.width_px, "height_px": c.height_px, "fps": c.fps},
                **(header or {}),
            )
        self.jpeg_quality = int(jpeg_quality)
        self.stats = WorldStats()
        self.seq = 0
        self._origin_written = False
        self._setpoints_written = 0
        self._next_truth_s = 0.0

    @property
    def url(self) -> str:
        """The camera's MJPEG URL."""
        return self.server.url

    def start(self) -> None:
        """Start serving and listening to the vehicle."""
        self.server.start()
        self.link.start()

    def tick(self) -> bool:
        """Render, encode, serve and record one frame now; False if the pose is unknown."""
        wall, epoch = time.monotonic(), time.time()
        with self.lock:
            t_s = self.watch.clock.world_s(wall)
            pose = None if t_s is None else self.watch.pose(t_s, wall)
            origin, source = self.watch.origin, self.watch.origin_source
            new_sp = self.watch.setpoints[self._setpoints_written :]
            self._setpoints_written += len(new_sp)
        if self.truth is not None:
            if origin is not None and not self._origin_written:
                self.truth.origin(*origin, source)
                self._origin_written = True
            for sp in new_sp:
                self.truth.setpoint(sp)
        if self.bus is not None:
            for sp in new_sp:
                self.bus.publish(T.TRUTH_SETPOINT_RX, sp)
        if pose is None:
            return False
        t0 = time.perf_counter()
        self.cam.advance_to(pose.t_s)
        self.seq += 1
        img, ft = self.cam.render(pose, self.seq)
        t1 = time.perf_counter()
        ok, jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        t2 = time.perf_counter()
        published = time.time()
        if ok:
            self.slot.publish(JpegFrame(jpg.tobytes(), epoch, self.seq))
        self.stats.add((t1 - t0) * 1e3, (t2 - t1) * 1e3)
        first = epoch if self.capture_unix_s is None else self.capture_unix_s[0]
        self.capture_unix_s = (first, epoch)
        world = None
        recorded = self.truth is not None or self.bus is not None
        if recorded and pose.t_s + 1e-9 >= self._next_truth_s:
            world = self.cam.truth(pose)
            self.truth_end_s = max(self.truth_end_s, world.stamp_s)
            self._next_truth_s = (math.floor(pose.t_s / TRUTH_PERIOD_S) + 1) * TRUTH_PERIOD_S
        if self.truth is not None:
            self.truth.frame(ft, epoch, published)
            if world is not None:
                self.truth.world(world)
        if self.bus is not None:
            self.bus.publish(T.TRUTH_FRAME, ft)
            if world is not None:
                self.bus.publish(T.TRUTH_WORLD, world)
        return True

    def run(self, should_stop: Callable[[], bool]) -> None:
        """Tick at the camera's frame rate (wall clock) until ``should_stop()``."""
        period = 1.0 / self.cam.camera_cfg.fps
        next_t = time.monotonic()
        while not should_stop():
            self.tick()
            if self.truth is not None:
                self.truth.maybe_flush()
            next_t += period
            now = time.monotonic()
            if next_t < now:  # fell behind: skip the missed ticks, never queue them
                next_t = now + period * 0.25
            time.sleep(max(0.0, next_t - now))

    def close(self) -> None:
        """Stop everything and close the truth file."""
        self.link.stop()
        self.server.stop()
        if self.truth is not None:
            self.truth.close()
