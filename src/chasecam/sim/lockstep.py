"""Everything outside the companion computer, stepped in lockstep on the simulated clock.

One :class:`Simulation` holds the world, the vehicle (MAVLink bytes in and out) and the
camera. It publishes ground truth on the ``truth/*`` topics and hands rendered frames to
whoever drives it. Its three random streams (world, vehicle sensors, camera) are spawned
from one seed, so a scenario and seed give the same run every time.
"""

from __future__ import annotations

import numpy as np

from chasecam.bus import Bus
from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.msgs import Frame
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, WorldTruth
from chasecam.sim.config import ActorConfig, CameraConfig, HomeConfig, VehicleConfig
from chasecam.sim.render import Renderer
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
    """

    def __init__(
        self,
        home: HomeConfig,
        actors: list[ActorConfig],
        camera: CameraConfig,
        vehicle: VehicleConfig,
        seed: int,
        bus: Bus,
    ) -> None:
        self.bus = bus
        r_world, r_vehicle, r_camera = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
        )
        self.vehicle = SimVehicle(
            Home(home.lat_deg, home.lon_deg, home.alt_amsl_m, home.heading_deg),
            r_vehicle,
            vehicle.params,
            on_setpoint=lambda m: bus.publish(T.TRUTH_SETPOINT_RX, m),
        )
        self.world = World(actors, r_world)
        self.camera_cfg = camera
        self.camera = PinholeCamera.from_hfov(camera.width_px, camera.height_px, camera.hfov_deg)
        self.renderer = Renderer(self.camera, r_camera, camera.noise_sigma)
        substeps = max(1, round(1.0 / (camera.fps * 0.01)))
        self.frame_period_s = 1.0 / camera.fps
        self.dt_s = self.frame_period_s / substeps
        self._substeps = substeps
        self._k = 0
        self.t_s = 0.0
        self.frame_seq = 0
        self._next_truth_s = 0.0

    def step(self) -> bool:
        """Advance one physics step; True when a camera frame is due at the new time."""
        self.world.step(self.dt_s)
        self.vehicle.step(self.dt_s)
        self._k += 1
        self.t_s = self._k * self.dt_s
        if self.t_s + 1e-9 >= self._next_truth_s:
            self.bus.publish(T.TRUTH_WORLD, self.truth())
            self._next_truth_s += TRUTH_PERIOD_S
        return self._k % self._substeps == 0

    def truth(self) -> WorldTruth:
        """True vehicle, gimbal and actors now."""
        s = self.vehicle.body.state
        return WorldTruth(
            self.t_s,
            s.pos_ned_m.copy(),
            s.vel_ned_m_s.copy(),
            s.yaw_rad,
            self.vehicle.gimbal.pitch_rad,
            self.world.truth(),
        )

    def render(self) -> Frame:
        """Render the camera's view now; publishes its FrameTruth and returns the Frame."""
        s = self.vehicle.body.state
        g = self.vehicle.gimbal
        R_NC = R_NC_from_gimbal(s.yaw_rad + g.yaw_rad, g.pitch_rad, g.roll_rad)
        img, pix = self.renderer.render(s.pos_ned_m, R_NC, self.world.actors)
        self.frame_seq += 1
        self.bus.publish(
            T.TRUTH_FRAME,
            FrameTruth(self.t_s, self.frame_seq, self.camera.width_px, self.camera.height_px, pix),
        )
        return Frame(self.t_s, img, self.frame_seq)
