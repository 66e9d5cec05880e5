"""The simulated world: terrain, road, trees, actors (modelled or recorded) and a beacon."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs.truth import ActorTruth
from chasecam.sim.config import ActorConfig, WorldConfig
from chasecam.sim.world.actors import PEDESTRIANS, Actor, RecordedPath
from chasecam.sim.world.avoid import Crowd
from chasecam.sim.world.bodies import Part, box_corners
from chasecam.sim.world.terrain import Road, Terrain

SIM_RATE_HZ = 100.0  # recorded tracks are resampled to this rate


@lru_cache(maxsize=4096)
def _trunk_corners(
    n_m: float,
    e_m: float,
    ground_m: float,
    height_m: float,
    canopy_radius_m: float,
    trunk_half_m: float,
) -> NDArray[np.float64]:
    top = max(height_m - 1.5 * canopy_radius_m, 0.5)
    c = box_corners((Part(trunk_half_m, trunk_half_m, 0.0, top, (0, 0, 0)),))[0]
    out = np.stack([n_m + c[:, 0], e_m + c[:, 1], -(ground_m + c[:, 2])], axis=1)
    out.setflags(write=False)
    return out


def _drawn_height(cfg: ActorConfig, rng: np.random.Generator) -> ActorConfig:
    """The actor with its height drawn around ``height_m`` (σ ``height_spread_m``)."""
    z = float(rng.standard_normal())  # drawn for every actor: ids keep their draws
    if cfg.height_spread_m <= 0.0:
        return cfg
    h = min(max(cfg.height_m + cfg.height_spread_m * z, 0.5), 2.5)
    return dataclasses.replace(cfg, height_m=h)


@dataclass(frozen=True)
class Tree:
    """A tree: trunk (a box) under a round canopy (a sphere), NED about its foot."""

    n_m: float
    e_m: float
    ground_m: float
    height_m: float
    canopy_radius_m: float
    trunk_half_m: float = 0.18

    @property
    def canopy_centre_ned_m(self) -> NDArray[np.float64]:
        """Centre of the canopy sphere, NED m."""
        return np.array(
            [self.n_m, self.e_m, -(self.ground_m + self.height_m - self.canopy_radius_m)]
        )

    def trunk_corners_ned(self) -> NDArray[np.float64]:
        """The trunk box's 8 corners (see ``bodies.box_corners``), NED m, shape (8, 3)."""
        return _trunk_corners(
            self.n_m,
            self.e_m,
            self.ground_m,
            self.height_m,
            self.canopy_radius_m,
            self.trunk_half_m,
        )


class World:
    """Everything that moves or stands in the world, advanced by :meth:`step`.

    Parameters
    ----------
    actors : list of ActorConfig
        The subject and the other actors (order gives ids 1, 2, …).
    rng : numpy.random.Generator
        The world's random stream (trees, motion models, beacon).
    cfg : WorldConfig, optional
        Terrain, road, trees, recorded crowd; default flat grass.
    """

    def __init__(
        self, actors: list[ActorConfig], rng: np.random.Generator, cfg: WorldConfig | None = None
    ) -> None:
        self.cfg = cfg or WorldConfig()
        self.rng = rng
        self.terrain = Terrain(self.cfg)
        self.road = Road(self.cfg.road) if self.cfg.road.kind != "none" else None
        actor_cfgs = list(actors)
        paths: list[RecordedPath | None] = [None] * len(actor_cfgs)
        if any(a.motion == "recorded" for a in actor_cfgs) or self.cfg.sdd.crowd_video:
            actor_cfgs, paths = self._recorded(actor_cfgs)
        # each actor's height is drawn from its own child stream, so the spread does not
        # change the motion models' random sequence
        hrng = rng.spawn(1)[0]
        actor_cfgs = [_drawn_height(c, hrng) for c in actor_cfgs]
        self.actors = [
            Actor(i + 1, c, rng, self.terrain, self.road, p)
            for i, (c, p) in enumerate(zip(actor_cfgs, paths, strict=True))
        ]
        for a in self.actors:
            if a.path is not None and self.cfg.sdd.loop:
                a.pingpong = True
                a.pos_ne_m, a.present = a.path.at(0.0, True)
        self.subject = next((a for a in self.actors if a.cfg.is_subject), None)
        self._avoiders = len(self.actors) > 1 and any(
            a.cfg.motion in PEDESTRIANS and a.cfg.personal_radius_m > 0.0 for a in self.actors
        )
        self._gappers = [a for a in self.actors if a.road is not None and a.cfg.gap_m > 0.0]
        self.trees = self._trees()
        self.t_s = 0.0
        self._beacon_err: NDArray[np.float64] | None = None  # drawn on first use
        self._glitch_dir = 0.0

    def _recorded(
        self, cfgs: list[ActorConfig]
    ) -> tuple[list[ActorConfig], list[RecordedPath | None]]:
        from chasecam.sim import sdd  # only scenarios with recorded tracks need the data

        s = self.cfg.sdd
        root = sdd.resolve_data_dir(s.data_dir)
        placement = sdd.Placement(s.origin_n_m, s.origin_e_m, s.rotation_deg)
        paths: list[RecordedPath | None] = []
        used: dict[str, set[int]] = {}
        out = []
        for c in cfgs:
            if c.motion != "recorded":
                out.append(c)
                paths.append(None)
                continue
            scene = sdd.load_video(root, c.track.video)
            tid = c.track.track_id if c.track.track_id >= 0 else scene.longest(c.track.label)
            used.setdefault(c.track.video, set()).add(tid)
            out.append(dataclasses.replace(c, kind=c.kind or scene.label(tid).lower()))
            path = scene.path(tid, placement, SIM_RATE_HZ, s.smooth_s, s.start_s)
            if c.is_subject:
                path.t0_s = 0.0  # the subject is there from the start
            paths.append(path)
        if s.crowd_video:
            scene = sdd.load_video(root, s.crowd_video)
            subj = next((c for c in cfgs if c.is_subject), cfgs[0] if cfgs else ActorConfig())
            ids = scene.busy_tracks(
                s.crowd_labels, s.start_s, s.crowd_max, exclude=used.get(s.crowd_video, set())
            )
            for k, tid in enumerate(ids):
                lab = scene.label(tid)
                look = k < s.crowd_lookalikes
                shirt = subj.shirt if look else ("white", "yellow", "green", "cyan")[k % 4]
                motion_shape = "cyclist" if lab == "Biker" else "person"
                out.append(
                    ActorConfig(
                        motion="recorded",
                        shape=motion_shape,
                        shirt=shirt,
                        trousers=subj.trousers
                        if look
                        else ("brown", "purple", "white", "orange")[k % 4],
                        is_subject=False,
                        kind=lab.lower(),
                    )
                )
                paths.append(scene.path(tid, placement, SIM_RATE_HZ, s.smooth_s, s.start_s))
        return out, paths

    def _trees(self) -> list[Tree]:
        tc = self.cfg.trees
        spots: list[tuple[float, float]] = [tuple(p) for p in tc.at_ne_m]  # type: ignore[misc]
        tries = 0
        while len(spots) < len(tc.at_ne_m) + tc.count and tries < 20 * tc.count + 20:
            tries += 1
            r = tc.radius_m * math.sqrt(float(self.rng.uniform()))
            a = float(self.rng.uniform(0, 2 * math.pi))
            n, e = tc.centre_n_m + r * math.cos(a), tc.centre_e_m + r * math.sin(a)
            if math.hypot(n, e) < tc.clear_radius_m:
                continue
            if self.road is not None:
                near = self.road.pose(self.road.nearest_s(n, e))[0]
                if math.hypot(n - near[0], e - near[1]) < self.cfg.road.width_m:
                    continue
            spots.append((n, e))
        trees = []
        for n, e in spots:
            h = tc.height_m * float(self.rng.uniform(0.8, 1.2))
            r = min(tc.canopy_radius_m * float(self.rng.uniform(0.8, 1.2)), 0.45 * h)
            trees.append(Tree(n, e, float(self.terrain.height_m(n, e)), h, r))
        return trees

    def step(self, dt_s: float) -> None:
        """Advance every actor by ``dt_s``.

        Pedestrians that keep a personal radius decide from where everyone is at the start
        of the step (a :class:`~chasecam.sim.world.avoid.Crowd`), so the order in which the
        actors are stepped does not matter to them.
        """
        self.t_s += dt_s
        crowd = self._crowd(dt_s) if self._avoiders else None
        if self._gappers:
            self._road_neighbours()
        for a in self.actors:
            a.step(dt_s, self.subject, crowd)

    def _road_neighbours(self) -> None:
        """Tell each road user that keeps a gap who is near it now (``Actor.near``)."""
        here = [a for a in self.actors if a.present]
        for a in self._gappers:
            reach = 3.0 * a.cfg.gap_m + 10.0
            ch, sh = math.cos(a.heading_rad), math.sin(a.heading_rad)
            near = []
            for o in here:
                if o is a:
                    continue
                dn, de = o.pos_ne_m - a.pos_ne_m
                if dn * dn + de * de > reach * reach:
                    continue
                v = float(o.vel_ne_m_s[0] * ch + o.vel_ne_m_s[1] * sh)
                near.append((float(dn * ch + de * sh), float(-dn * sh + de * ch), v))
            a.near = near

    def _crowd(self, dt_s: float) -> Crowd | None:
        """Every present actor now, or None when no pedestrian has anyone to avoid."""
        here = [a for a in self.actors if a.present]
        if len(here) < 2:
            return None
        return Crowd(
            tuple(a.actor_id for a in here),
            tuple((float(a.pos_ne_m[0]), float(a.pos_ne_m[1])) for a in here),
            tuple((float(a.vel_ne_m_s[0]), float(a.vel_ne_m_s[1])) for a in here),
            tuple(a.extra_m for a in here),
            tuple(a.crossing(self.subject, dt_s) for a in here),
        )

    def present_actors(self) -> list[Actor]:
        """Actors in the scene now (recorded crowd members come and go)."""
        return [a for a in self.actors if a.present]

    def truth(self) -> tuple[ActorTruth, ...]:
        """Every present actor's truth, in id order."""
        return tuple(a.truth() for a in self.actors if a.present)

    def ground_height_m(self, n_m: float, e_m: float) -> float:
        """Ground height above home at (n, e), m."""
        return float(self.terrain.height_m(n_m, e_m))

    def beacon_fix_ne_m(self) -> NDArray[np.float64] | None:
        """The subject's phone GPS fix now (noise, glitch), (n, e) m; None without a subject.

        The error is a slowly wandering Gauss–Markov process of σ ``beacon.noise_m`` plus
        the configured jump during the glitch window.
        """
        if self.subject is None:
            return None
        b = self.cfg.beacon
        if self._beacon_err is None:  # first use: no draws (and no change to the motion) before
            self._beacon_err = self.rng.standard_normal(2) * b.noise_m
            self._glitch_dir = float(self.rng.uniform(0, 2 * math.pi))
        self._beacon_err = 0.95 * self._beacon_err + math.sqrt(
            1 - 0.95**2
        ) * b.noise_m * self.rng.standard_normal(2)
        fix = self.subject.pos_ne_m + self._beacon_err
        if b.glitch_start_s >= 0 and b.glitch_start_s <= self.t_s < (
            b.glitch_start_s + b.glitch_duration_s
        ):
            fix = fix + b.glitch_offset_m * np.array(
                [math.cos(self._glitch_dir), math.sin(self._glitch_dir)]
            )
        return fix
