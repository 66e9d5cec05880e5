"""Actors and their motion models.

- walker / runner: cruise speed (varied by ``speed_spread_m_s`` at each turn, reached
  within the accel/brake limits), random turns at exponential intervals, a turn-rate limit
  (a runner's 90° turn within 2 s is ``turn_max_deg: 90``, ``turn_rate_deg_s`` ≥ 45), and
  a turn back toward home beyond ``roam_radius_m``.
- cyclist / car (and a walker or runner with ``on_road``): follow the world's road,
  ``lane_m`` right of its centre line; slow down for bends to keep the lateral
  acceleration under ``lateral_accel_m_s2`` (looking 3 s ahead), brake at ``brake_m_s2``,
  and now and then brake hard for a hazard. With ``gap_m`` a road user keeps that far
  behind the one ahead in its lane (matching its speed), or with ``overtake`` passes a
  slower one: it moves ``overtake_offset_m`` left (at 1 m/s sideways), keeps its own
  speed, and moves back in once nobody is within ``gap_m`` in its lane (the world tells
  each road user who is near: :meth:`chasecam.sim.world.World.step`). On an open trail they
  turn round at the ends. Without a road they turn at random.
- skier: carves S-turns of ±``carve_deg`` about a line ``carve_axis_deg`` from the fall
  line of the slope (0: straight down; ±70: a traverse across the others' lines).
- crosser: a look-alike that walks at random until ``start_s``, then crosses the
  subject's path, passing ahead of or behind it at a drawn miss distance
  (``cross_miss_min_m``–``cross_miss_max_m``, centre to centre: people do not walk
  through each other), walks on ``cross_pass_m`` beyond it, and turns back to cross again.
- recorded: follows a real track (``sim.sdd``), played forward then backward.
- static: stands still.

Personal space (``sim.world.avoid``): a walker, runner or crosser keeps
``personal_radius_m`` (default 0.7 m, centre to centre; more from a car or bike by its
extra size; 0 off) from every other present actor. When the velocity its motion model
wants would, on its turn-rate- and accel-limited path, come that close to someone within
``avoid_horizon_s`` (others assumed to keep their velocity), it aims this step for the
nearest collision-free heading and speed instead (turning before slowing, passing on the
right on a tie); the motion model's own target is untouched. Recorded, static, road and
skier actors follow their own paths and do not yield: they are obstacles. A crosser on its
way across passes the subject at its drawn miss (it keeps min(``personal_radius_m``,
0.9 × miss) from it, so the tangent it aims along stays free), and the subject leaves that
spacing to it. Everyone decides from the world
as it was at the start of the step (``world.World.step``), so the stepping order does not
matter; no random numbers are drawn, and with no one within reach nothing changes (a
scenario with one pedestrian is byte-identical to one without personal space).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import wrap_pi
from chasecam.msgs.truth import ActorTruth
from chasecam.sim.config import COLOURS_BGR, ActorConfig
from chasecam.sim.world.avoid import PERSON_HALF_M, Crowd, Mover, steer
from chasecam.sim.world.bodies import Part, body_parts, box_corners, marker_bits
from chasecam.sim.world.terrain import Road, Terrain

PEDESTRIANS = ("walker", "runner", "crosser")  # the motion models that keep a personal radius


class RecordedPath:
    """A track sampled at a fixed rate: positions (n, e) m every ``dt_s`` from ``t0_s``."""

    def __init__(self, t0_s: float, dt_s: float, ne_m: NDArray[np.float64]) -> None:
        if len(ne_m) < 2:
            raise ValueError("a recorded path needs at least two samples")
        self.t0_s, self.dt_s, self.ne_m = t0_s, dt_s, ne_m
        self.duration_s = (len(ne_m) - 1) * dt_s

    def at(self, t_s: float, pingpong: bool) -> tuple[NDArray[np.float64], bool]:
        """Position at world time ``t_s`` and whether the actor is present then.

        Before its start the actor is absent; after its end it is absent, or with
        ``pingpong`` it walks its track back and forth (a short video fills a long run).
        """
        tau = t_s - self.t0_s
        if tau < 0:
            return self.ne_m[0], False
        if pingpong:
            period = 2 * self.duration_s
            tau = tau % period
            if tau > self.duration_s:
                tau = period - tau
        elif tau > self.duration_s:
            return self.ne_m[-1], False
        x = tau / self.dt_s
        i = min(int(x), len(self.ne_m) - 2)
        f = x - i
        return self.ne_m[i] + f * (self.ne_m[i + 1] - self.ne_m[i]), True


class Actor:
    """One actor: body, pose on the terrain and a motion model.

    Parameters
    ----------
    actor_id : int
        Id in ground truth (1-based).
    cfg : ActorConfig
        Motion, body and colours.
    rng : numpy.random.Generator
        The world's random stream.
    terrain : Terrain
        Ground heights.
    road : Road or None
        The road that cyclists and cars follow.
    path : RecordedPath or None
        For ``motion: recorded``.
    """

    def __init__(
        self,
        actor_id: int,
        cfg: ActorConfig,
        rng: np.random.Generator,
        terrain: Terrain,
        road: Road | None = None,
        path: RecordedPath | None = None,
    ) -> None:
        self.actor_id = actor_id
        self.cfg = cfg
        self.rng = rng
        self.terrain = terrain
        self.road = road if cfg.motion in ("cyclist", "car") or cfg.on_road else None
        self.path = path
        self.pingpong = cfg.is_subject
        self.kind = cfg.kind or cfg.motion
        self.parts = body_parts(cfg)
        self.corners_body = box_corners(self.parts)
        self.marker = marker_bits(cfg)
        # how far the body reaches beyond half a person's width, m (what others keep extra)
        self.extra_m = max(0.0, float(np.abs(self.corners_body[..., :2]).max()) - PERSON_HALF_M)
        shirt = COLOURS_BGR[cfg.shirt]
        self.marker_part = next((i for i, p in enumerate(self.parts) if p.bgr == shirt), 0)
        self.pos_ne_m = np.array([cfg.start_n_m, cfg.start_e_m], dtype=float)
        self.heading_rad = math.radians(cfg.heading_deg)
        self.target_heading_rad = self.heading_rad
        self.speed_m_s = cfg.speed_m_s
        self.cruise_m_s = cfg.speed_m_s
        self.vel_ne_m_s = np.zeros(2)
        self.present = True
        self.t_s = 0.0
        self.next_turn_s = float(rng.exponential(cfg.turn_interval_s))
        self.hazard_until_s = -1.0
        self.road_s_m = cfg.start_road_m
        self.lane_m = cfg.lane_m  # lateral offset now (moves out to overtake), m
        self.near: list[tuple[float, float, float]] = []  # others (along, right, speed)
        self.passing = False
        self._passed_at: NDArray[np.float64] | None = None
        self._miss_m: float | None = None  # this crossing's signed miss distance
        if self.road is not None:
            self._place_on_road()
        if path is not None:
            self.pos_ne_m, self.present = path.at(0.0, pingpong=self.pingpong)
            self.pos_ne_m = self.pos_ne_m.copy()
        self.ground_m = float(terrain.height_m(*self.pos_ne_m))
        self.vel_up_m_s = 0.0

    # --- motion -------------------------------------------------------------------------

    def step(self, dt_s: float, subject: Actor | None, crowd: Crowd | None = None) -> None:
        """Advance the actor by ``dt_s``.

        ``subject`` is what crossers aim at; ``crowd``, every present actor at the start of
        the step, is what a pedestrian keeps its personal radius from (None: no one to avoid).
        """
        self.t_s += dt_s
        prev = self.pos_ne_m.copy()
        m = self.cfg.motion
        if m == "recorded" and self.path is not None:
            p, self.present = self.path.at(self.t_s, pingpong=self.pingpong)
            self.pos_ne_m = p.copy()
            d = self.pos_ne_m - prev
            if float(np.hypot(*d)) > 1e-4:
                self.heading_rad = math.atan2(d[1], d[0])
        elif m == "static":
            pass
        elif self.road is not None:
            self._follow_road(dt_s)
        elif m == "skier":
            self._carve(dt_s)
        else:
            if m == "crosser" and subject is not None and self.t_s >= self.cfg.start_s:
                self._aim_at(subject)
            else:
                self._random_turns()
            heading, speed = self.target_heading_rad, self.cruise_m_s
            if crowd is not None and self.cfg.personal_radius_m > 0.0:
                dodge = self._dodge(crowd, subject)
                if dodge is not None:  # (none while the way is clear: the walk is unchanged)
                    heading, speed = dodge
            self._turn_and_go(dt_s, heading, speed)
        self.vel_ne_m_s = (self.pos_ne_m - prev) / dt_s
        ground_m = float(self.terrain.height_m(*self.pos_ne_m))
        self.vel_up_m_s = (ground_m - self.ground_m) / dt_s  # climbing or sinking with the ground
        self.ground_m = ground_m

    def _change_speed(self, target_m_s: float, dt_s: float) -> None:
        c = self.cfg
        dv = max(-c.brake_m_s2 * dt_s, min(c.accel_m_s2 * dt_s, target_m_s - self.speed_m_s))
        self.speed_m_s = max(0.0, self.speed_m_s + dv)

    def _new_cruise(self) -> None:
        c = self.cfg
        if c.speed_spread_m_s > 0:  # no draw without a spread: the RNG stream stays put
            self.cruise_m_s = c.speed_m_s + c.speed_spread_m_s * float(self.rng.uniform(-1, 1))

    def _random_turns(self) -> None:
        c = self.cfg
        if self.t_s >= self.next_turn_s:
            turn = math.radians(c.turn_max_deg) * float(self.rng.uniform(-1.0, 1.0))
            self.target_heading_rad = self.heading_rad + turn
            self.next_turn_s = self.t_s + float(self.rng.exponential(c.turn_interval_s))
            self._new_cruise()
        r = float(np.hypot(*self.pos_ne_m))
        if r > c.roam_radius_m:
            home_dir = math.atan2(-self.pos_ne_m[1], -self.pos_ne_m[0])
            if abs(wrap_pi(home_dir - self.target_heading_rad)) > math.pi / 2:
                self.target_heading_rad = home_dir

    def _aim_at(self, subject: Actor) -> None:
        """Head across the subject's path so as to pass it at this crossing's miss distance.

        Each crossing draws how close (``cross_miss_min_m``–``cross_miss_max_m``, centre to
        centre) and on which side. In the subject's frame the crosser steers its relative
        velocity along the tangent that passes the subject at that distance (re-aimed every
        step), at its own speed; once the closest approach is behind it walks straight on.
        """
        c = self.cfg
        r = self.pos_ne_m - subject.pos_ne_m  # subject → crosser
        dist = float(np.hypot(*r))
        if self._passed_at is not None:
            far = max(4.0, 2.0 * c.cross_miss_max_m)  # room to turn without walking into it
            if float(np.hypot(*(self.pos_ne_m - self._passed_at))) > c.cross_pass_m and dist > far:
                self._passed_at = None  # far enough past: turn back for another crossing
            return
        if self._miss_m is None:  # a new crossing: how close, and on which side
            side = 1.0 if float(self.rng.uniform()) < 0.5 else -1.0
            self._miss_m = side * float(self.rng.uniform(c.cross_miss_min_m, c.cross_miss_max_m))
        miss = abs(self._miss_m)
        closing = float(np.dot(r, self.vel_ne_m_s - subject.vel_ne_m_s))
        if dist < miss + 1.5 and closing > 0.0:  # moving apart: closest approach is behind
            self._passed_at = self.pos_ne_m.copy()
            self._miss_m = None
            return
        # relative direction u: from -r̂ turned by asin(miss / dist) toward this side, and
        # inside the miss circle (the subject turned into it) on round to straight away
        if dist > miss:
            turn = math.asin(miss / dist)
        else:  # (miss 0 and on the spot: straight away)
            turn = math.pi / 2 * (2.0 - dist / miss) if miss > 0.0 else math.pi
        a = math.atan2(-r[1], -r[0]) + math.copysign(turn, self._miss_m)
        u = np.array([math.cos(a), math.sin(a)])
        vs = subject.vel_ne_m_s
        speed = max(self.cruise_m_s, 0.1)
        b = float(np.dot(vs, u))
        disc = b * b - float(np.dot(vs, vs)) + speed * speed
        v = vs + (-b + math.sqrt(disc)) * u if disc >= 0.0 else u  # own speed, relative ∥ u
        self.target_heading_rad = math.atan2(v[1], v[0])

    def crossing(self, subject: Actor | None, dt_s: float) -> bool:
        """Whether, in the step of ``dt_s`` about to be taken, this crosser aims at the subject."""
        return (
            self.cfg.motion == "crosser"
            and subject is not None
            and subject is not self
            and self.t_s + dt_s >= self.cfg.start_s
            and self._passed_at is None
        )

    def _dodge(self, crowd: Crowd, subject: Actor | None) -> tuple[float, float] | None:
        """Heading and speed that keep the personal radius (``avoid.steer``), or None."""
        c = self.cfg
        # on its way across, a crosser passes the subject at the drawn miss (keeping less
        # from it), and the subject leaves that spacing to the crosser
        miss = abs(self._miss_m) if self._miss_m is not None and subject is not None else None
        n, e = float(self.pos_ne_m[0]), float(self.pos_ne_m[1])
        rows = []
        for k, i in enumerate(crowd.ids):
            if i == self.actor_id or (c.is_subject and crowd.crossing[k]):
                continue
            keep = c.personal_radius_m + crowd.extra_m[k]
            if miss is not None and subject is not None and i == subject.actor_id:
                keep = min(keep, 0.9 * miss)
            (p_n, p_e), (v_n, v_e) = crowd.pos_ne_m[k], crowd.vel_ne_m_s[k]
            rows.append((p_n - n, p_e - e, v_n, v_e, keep))
        me = Mover(
            self.heading_rad,
            self.speed_m_s,
            self.target_heading_rad,
            self.cruise_m_s,
            math.radians(c.turn_rate_deg_s),
            c.accel_m_s2,
            c.brake_m_s2,
            c.avoid_horizon_s,
        )
        return steer(me, rows)

    def _turn_and_go(self, dt_s: float, heading_rad: float, speed_m_s: float) -> None:
        err = wrap_pi(heading_rad - self.heading_rad)
        max_turn = math.radians(self.cfg.turn_rate_deg_s) * dt_s
        self.heading_rad += max(-max_turn, min(max_turn, err))
        self._change_speed(speed_m_s, dt_s)
        self.pos_ne_m = self.pos_ne_m + self.speed_m_s * dt_s * np.array(
            [math.cos(self.heading_rad), math.sin(self.heading_rad)]
        )

    def _follow_road(self, dt_s: float) -> None:
        c, road = self.cfg, self.road
        assert road is not None
        if self.t_s >= self.next_turn_s:  # a new cruise speed, sometimes a hazard
            self.next_turn_s = self.t_s + float(self.rng.exponential(c.turn_interval_s))
            self._new_cruise()
            if self.rng.uniform() < 0.25:
                self.hazard_until_s = self.t_s + 2.0
        k = road.max_curvature_ahead(self.road_s_m, 3.0 * max(self.speed_m_s, 1.0))
        v_bend = math.sqrt(c.lateral_accel_m_s2 / max(k, 1e-6))
        target = min(self.cruise_m_s, v_bend)
        if self.t_s < self.hazard_until_s:
            target = 0.3 * target
        target = self._keep_gap(target, dt_s)
        self._change_speed(target, dt_s)
        self.road_s_m += self.speed_m_s * dt_s
        self._place_on_road()

    def _keep_gap(self, target_m_s: float, dt_s: float) -> float:
        """The speed to aim for given the road users near (``self.near``), and the lane.

        ``self.near`` holds (along, right, speed along my heading) of the others, m, m,
        m/s, relative to me now. One is in my lane when it is within 1 m of my lane's
        line; the nearest such one ahead within ``gap_m`` that is slower makes me slow to
        its speed, or with ``overtake`` pull out; I pull back in when nobody is in my lane
        within ``gap_m`` ahead of or behind me.
        """
        c = self.cfg
        if c.gap_m <= 0.0:
            return target_m_s
        home, out = c.lane_m, c.lane_m - c.overtake_offset_m
        shift = self.lane_m - home  # where my lane's line is, right of me: −shift
        in_lane = [(a, v) for a, r, v in self.near if abs(r + shift) < 1.0]
        ahead = [(a, v) for a, v in in_lane if 0.0 < a < c.gap_m]
        if ahead:
            gap, v_ahead = min(ahead)
            if v_ahead < target_m_s:
                if c.overtake:
                    self.passing = True
                elif not self.passing:
                    target_m_s = min(target_m_s, max(0.0, v_ahead * gap / c.gap_m))
        if self.passing and not any(-c.gap_m < a < c.gap_m for a, _ in in_lane):
            self.passing = False
        want = out if self.passing else home
        step = 1.0 * dt_s  # sideways at 1 m/s
        self.lane_m += max(-step, min(step, want - self.lane_m))
        return target_m_s

    def _place_on_road(self) -> None:
        """Position and heading from the arc length and the lane offset."""
        assert self.road is not None
        p, h, _ = self.road.pose(self.road_s_m)
        right = np.array([-math.sin(h), math.cos(h)])
        self.pos_ne_m, self.heading_rad = p + self.lane_m * right, h

    def _carve(self, dt_s: float) -> None:
        c = self.cfg
        fall = math.atan2(self.terrain.downhill_ne[1], self.terrain.downhill_ne[0])
        fall += math.radians(c.carve_axis_deg)
        self.heading_rad = fall + math.radians(c.carve_deg) * math.sin(
            2 * math.pi * self.t_s / c.carve_period_s
        )
        if self.t_s >= self.next_turn_s:
            self.next_turn_s = self.t_s + float(self.rng.exponential(c.turn_interval_s))
            self._new_cruise()
        self._change_speed(self.cruise_m_s, dt_s)
        self.pos_ne_m = self.pos_ne_m + self.speed_m_s * dt_s * np.array(
            [math.cos(self.heading_rad), math.sin(self.heading_rad)]
        )

    # --- geometry and truth -------------------------------------------------------------

    def centre_ned_m(self) -> NDArray[np.float64]:
        """The point to frame: body centre, half the height above the ground, NED m."""
        top = float(self.corners_body[:, :, 2].max())
        return np.array([self.pos_ne_m[0], self.pos_ne_m[1], -(self.ground_m + top / 2)])

    def corners_ned(self, part: Part | None = None) -> NDArray[np.float64]:
        """Corners of every body part in NED, shape (P, 8, 3); of one ``part``, (8, 3)."""
        if part is not None:
            return self.corners_ned()[self.parts.index(part)]
        cb = self.corners_body
        ch, sh = math.cos(self.heading_rad), math.sin(self.heading_rad)
        out = np.empty_like(cb)
        out[..., 0] = self.pos_ne_m[0] + ch * cb[..., 0] - sh * cb[..., 1]
        out[..., 1] = self.pos_ne_m[1] + sh * cb[..., 0] + ch * cb[..., 1]
        out[..., 2] = -(self.ground_m + cb[..., 2])
        return out

    def truth(self) -> ActorTruth:
        """True centre, velocity, heading and torso (the shirt's centre, NED m)."""
        v = self.vel_ne_m_s
        shirt = self.parts[self.marker_part]
        ch, sh = math.cos(self.heading_rad), math.sin(self.heading_rad)
        torso = np.array(
            [
                self.pos_ne_m[0] + ch * shirt.x_off_m,
                self.pos_ne_m[1] + sh * shirt.x_off_m,
                -(self.ground_m + 0.5 * (shirt.z_lo_m + shirt.z_hi_m)),
            ]
        )
        return ActorTruth(
            self.actor_id,
            self.kind,
            self.cfg.is_subject,
            self.centre_ned_m(),
            np.array([v[0], v[1], -self.vel_up_m_s]),
            self.heading_rad,
            torso,
        )
