"""Everything outside the companion computer, stepped in lockstep on the simulated clock.

One :class:`Simulation` holds the world, the vehicle (MAVLink bytes in and out) and the
camera. It publishes ground truth on the ``truth/*`` topics and hands rendered frames to
whoever drives it. Its random streams (world, vehicle sensors, camera image, camera
timing) are spawned from one seed, so a scenario and seed give the same run every time.

Camera timing: a frame is due every 1/fps s, shifted by Gaussian jitter (``jitter_ms``,
quantised to the physics step); a due frame is dropped with probability ``drop_pct`` —
its sequence number is used up, so the gap shows downstream, and :meth:`step` reports no
frame. The camera sits at the mount offset (body FRD) from the vehicle's centre, on the
gimbal, or — with vehicle parameter MNT1_TYPE 0 — fixed to the airframe at the camera's
``mount_pitch_deg`` (:mod:`chasecam.sim.camera_mount`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from chasecam.bus import Bus
from chasecam.msgs import Frame
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, WorldTruth
from chasecam.sim.camera_mount import GimbalAngles, camera_pose, optical_axis_pitch_rad
from chasecam.sim.config import ActorConfig, CameraConfig, HomeConfig, VehicleConfig, WorldConfig
from chasecam.sim.fence_upload import fence_items, upload_fence
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.vehicle import Home, SimVehicle
from chasecam.sim.world import World

TRUTH_PERIOD_S = 0.1


class Simulation:
    """World + vehicle + camera.

    Parameters
    ----------
    home, actors, camera, vehicle : configs
        The scenario's sections.
    seed : int
        Seed of every random stream in the simulation.
    bus : Bus
        Where ground truth is published.
    world : WorldConfig, optional
        Terrain, road, trees, recorded crowd; default flat grass.
    shared_world : World, optional
        Another simulation's world (a fleet: several vehicles over one world). This one
        then neither builds nor steps a world of its own: the world's owner steps it
        first, each physics step.
    origin_ned_m : array (3,), optional
        Where this vehicle's home lies in the world's NED frame (a fleet's second vehicle
        takes off elsewhere). The vehicle, the truth published here and the ground under
        the vehicle are in this vehicle's own frame (about its home), as its companion
        sees them; the camera renders the world from the shifted position.
    """

    def __init__(
        self,
        home: HomeConfig,
        actors: list[ActorConfig],
        camera: CameraConfig,
        vehicle: VehicleConfig,
        seed: int,
        bus: Bus,
        world: WorldConfig | None = None,
        shared_world: World | None = None,
        origin_ned_m: np.ndarray | None = None,
    ) -> None:
        self.bus = bus
        self.origin_ned_m = np.zeros(3) if origin_ned_m is None else np.asarray(origin_ned_m, float)
        r_world, r_vehicle, r_camera, r_timing = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)
        )
        self.vehicle = SimVehicle(
            Home(home.lat_deg, home.lon_deg, home.alt_amsl_m, home.heading_deg),
            r_vehicle,
            vehicle.params,
            on_setpoint=lambda m: bus.publish(T.TRUTH_SETPOINT_RX, m),
        )
        if vehicle.fence:  # the user's ground station uploads the fence before the flight
            home_lla = (home.lat_deg, home.lon_deg, home.alt_amsl_m)
            upload_fence(self.vehicle, fence_items(vehicle.fence, home_lla))
        self.world_cfg = world or WorldConfig()
        self.owns_world = shared_world is None
        self.world = (
            World(actors, r_world, self.world_cfg) if shared_world is None else shared_world
        )
        self.camera_cfg = camera
        self.camera = camera_from_config(camera)
        self.renderer = Renderer(self.camera, r_camera, camera, self.world_cfg)
        self._timing_rng = r_timing
        self.mount_frd_m = np.array([camera.mount_x_m, camera.mount_y_m, camera.mount_z_m])
        substeps = max(1, round(1.0 / (camera.fps * 0.01)))
        self.frame_period_s = 1.0 / camera.fps
        self.dt_s = self.frame_period_s / substeps
        self._k = 0
        self._frame_k = 1
        self._next_frame_s = self.frame_period_s
        self.t_s = 0.0
        self.frame_seq = 0
        self.frames_dropped = 0
        self._next_truth_s = 0.0

    def step(self) -> bool:
        """Advance one physics step; True when a camera frame is due (and not dropped)."""
        if self.owns_world:
            self.world.step(self.dt_s)
        self.vehicle.step(self.dt_s)
        self._k += 1
        self.t_s = self._k * self.dt_s
        if self.t_s + 1e-9 >= self._next_truth_s:
            self.bus.publish(T.TRUTH_WORLD, self.truth())
            self._next_truth_s += TRUTH_PERIOD_S
        if self.t_s + 1e-9 < self._next_frame_s:
            return False
        c = self.camera_cfg
        self._frame_k += 1
        jitter = 0.0
        if c.jitter_ms > 0:
            jitter = float(
                np.clip(
                    self._timing_rng.normal(0.0, c.jitter_ms / 1000.0),
                    -0.45 * self.frame_period_s,
                    0.45 * self.frame_period_s,
                )
            )
        self._next_frame_s = self._frame_k * self.frame_period_s + jitter
        if c.drop_pct > 0 and self._timing_rng.uniform() < c.drop_pct / 100.0:
            self.frame_seq += 1
            self.frames_dropped += 1
            return False
        return True

    def truth(self) -> WorldTruth:
        """True vehicle, gimbal and actors now."""
        s = self.vehicle.body.state
        if self.vehicle.has_mount:
            cam_pitch = self.vehicle.gimbal.pitch_rad
        else:  # fixed mount: the optical axis's earth-frame pitch
            cam_pitch = optical_axis_pitch_rad(self.camera_pose()[1])
        actors = self.world.truth()
        if self.origin_ned_m.any():
            o = self.origin_ned_m
            actors = tuple(
                dataclasses.replace(
                    a,
                    centre_ned_m=a.centre_ned_m - o,
                    torso_ned_m=None if a.torso_ned_m is None else a.torso_ned_m - o,
                )
                for a in actors
            )
        return WorldTruth(
            self.t_s,
            s.pos_ned_m.copy(),
            s.vel_ned_m_s.copy(),
            s.yaw_rad,
            cam_pitch,
            actors,
        )

    def ground_height_m(self, n_m: float, e_m: float) -> float:
        """The world's ground height (m, up) under a point of this vehicle's frame."""
        o = self.origin_ned_m
        return float(self.world.ground_height_m(n_m + o[0], e_m + o[1])) + float(o[2])

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Camera centre (NED, m) and camera→NED rotation now."""
        s = self.vehicle.body.state
        g = self.vehicle.gimbal
        gimbal = (
            GimbalAngles(g.pitch_rad, g.roll_rad, s.yaw_rad + g.yaw_rad)
            if self.vehicle.has_mount
            else None
        )
        return camera_pose(
            s.pos_ned_m,
            s.roll_rad,
            s.pitch_rad,
            s.yaw_rad,
            self.mount_frd_m,
            gimbal,
            math.radians(self.camera_cfg.mount_pitch_deg),
        )

    def render(self) -> Frame:
        """Render the camera's view now; publishes its FrameTruth and returns the Frame."""
        pos, R_NC = self.camera_pose()
        pos = pos + self.origin_ned_m
        img, pix = self.renderer.render(
            pos, R_NC, self.world.present_actors(), self.world.trees, self.t_s
        )
        self.frame_seq += 1
        self.bus.publish(
            T.TRUTH_FRAME,
            FrameTruth(self.t_s, self.frame_seq, self.camera.width_px, self.camera.height_px, pix),
        )
        return Frame(self.t_s, img, self.frame_seq)
