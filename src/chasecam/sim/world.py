"""The simulated world: flat ground and actors with motion models.

Actors are people modelled as three stacked boxes (trousers, shirt, head) of a person's
size (about 0.5 × 0.3 × 1.75 m). Their reference point, the one the camera should
frame, is the body centre at half the standing height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs.truth import ActorTruth
from chasecam.sim.config import COLOURS_BGR, ActorConfig

SKIN_BGR = (120, 150, 200)


@dataclass(frozen=True)
class Part:
    """A coloured box in the actor's body frame (x forward, y right, z up), m."""

    x_half_m: float
    y_half_m: float
    z_lo_m: float
    z_hi_m: float
    bgr: tuple[int, int, int]


class Walker:
    """A person walking at constant speed with random turns at a limited turn rate.

    Turns come at exponentially distributed intervals (mean ``turn_interval_s``) with a
    uniformly random size up to ``turn_max_deg``; beyond ``roam_radius_m`` from home the
    walker turns back toward it.
    """

    def __init__(self, actor_id: int, cfg: ActorConfig, rng: np.random.Generator) -> None:
        self.actor_id = actor_id
        self.cfg = cfg
        self.rng = rng
        self.pos_ne_m = np.array([cfg.start_n_m, cfg.start_e_m], dtype=float)
        self.heading_rad = math.radians(cfg.heading_deg)
        self.target_heading_rad = self.heading_rad
        self.next_turn_s = float(rng.exponential(cfg.turn_interval_s))
        self.t_s = 0.0
        h = cfg.height_m
        self.parts = (
            Part(0.12, 0.2, 0.0, 0.47 * h, COLOURS_BGR[cfg.trousers]),
            Part(0.15, 0.25, 0.47 * h, 0.84 * h, COLOURS_BGR[cfg.shirt]),
            Part(0.1, 0.1, 0.86 * h, h, SKIN_BGR),
        )

    def step(self, dt_s: float) -> None:
        """Advance the walker by ``dt_s``."""
        c = self.cfg
        self.t_s += dt_s
        if self.t_s >= self.next_turn_s:
            turn = math.radians(c.turn_max_deg) * float(self.rng.uniform(-1.0, 1.0))
            self.target_heading_rad = self.heading_rad + turn
            self.next_turn_s = self.t_s + float(self.rng.exponential(c.turn_interval_s))
        r = float(np.hypot(*self.pos_ne_m))
        if r > c.roam_radius_m:
            home_dir = math.atan2(-self.pos_ne_m[1], -self.pos_ne_m[0])
            err_home = (home_dir - self.target_heading_rad + math.pi) % (2 * math.pi) - math.pi
            if abs(err_home) > math.pi / 2:
                self.target_heading_rad = home_dir
        err = (self.target_heading_rad - self.heading_rad + math.pi) % (2 * math.pi) - math.pi
        max_turn = math.radians(c.turn_rate_deg_s) * dt_s
        self.heading_rad += max(-max_turn, min(max_turn, err))
        self.pos_ne_m = self.pos_ne_m + c.speed_m_s * dt_s * self.velocity_dir()

    def velocity_dir(self) -> NDArray[np.float64]:
        """Unit direction of travel (north, east)."""
        return np.array([math.cos(self.heading_rad), math.sin(self.heading_rad)])

    def truth(self) -> ActorTruth:
        """True centre (body centre, half height above ground) and velocity."""
        v = self.cfg.speed_m_s * self.velocity_dir()
        centre = np.array([self.pos_ne_m[0], self.pos_ne_m[1], -self.cfg.height_m / 2])
        torso = self.parts[1]
        torso_ned = np.array([centre[0], centre[1], -(torso.z_lo_m + torso.z_hi_m) / 2])
        return ActorTruth(
            self.actor_id,
            self.cfg.motion,
            self.cfg.is_subject,
            centre,
            np.array([v[0], v[1], 0.0]),
            self.heading_rad,
            torso_ned,
        )

    def corners_ned(self, part: Part) -> NDArray[np.float64]:
        """The 8 corners of ``part`` in NED, shape (8, 3)."""
        xs = np.array([-1, 1, 1, -1, -1, 1, 1, -1], dtype=float) * part.x_half_m
        ys = np.array([-1, -1, 1, 1, -1, -1, 1, 1], dtype=float) * part.y_half_m
        zs = np.array([part.z_lo_m] * 4 + [part.z_hi_m] * 4)
        ch, sh = math.cos(self.heading_rad), math.sin(self.heading_rad)
        n = self.pos_ne_m[0] + ch * xs - sh * ys
        e = self.pos_ne_m[1] + sh * xs + ch * ys
        return np.stack([n, e, -zs], axis=1)


class World:
    """Flat ground plus actors; advances them and reports their truth."""

    def __init__(self, actors: list[ActorConfig], rng: np.random.Generator) -> None:
        self.actors = [Walker(i + 1, cfg, rng) for i, cfg in enumerate(actors)]
        self.t_s = 0.0

    def step(self, dt_s: float) -> None:
        """Advance every actor by ``dt_s``."""
        self.t_s += dt_s
        for a in self.actors:
            a.step(dt_s)

    def truth(self) -> tuple[ActorTruth, ...]:
        """Every actor's truth, in id order."""
        return tuple(a.truth() for a in self.actors)

    @staticmethod
    def ground_height_m(n_m: float, e_m: float) -> float:
        """Ground height above home at (n, e): flat ground here, m."""
        del n_m, e_m
        return 0.0
