"""Shots: where the vantage sits about the subject (behind, ahead, side, orbit, offset, look).

The cone (:func:`chasecam.planning.vantage.cone_vantage`, the default) keeps the bearing
the vehicle already has from the subject. The other shots place the vantage at a
horizontal distance r from the subject along a world bearing β, at the chase altitude:

    vantage = subject + r (cos β, sin β),   height altitude_m (above the ground under it)

- behind / ahead / side: β = h + φ with h the subject's *smoothed* heading (of its
  velocity low-passed over ``heading_tau_s``, held while slower than
  ``heading_min_speed_m_s``: a walker's steps or a stop do not swing the vantage) and
  φ = 180°, 0°, +90° (right) or −90° (left);
- orbit: β advances at ``orbit_rate_deg_s`` (clockwise = increasing bearing, NED);
- offset: β and r of the fixed north/east offset;
- look: the position where the shot began (hover, frame only).

No jump: a change of shot starts from the vantage as it is, bearing and radius about the
subject, and moves φ (or β) and r toward the shot's at most ``shot_change_speed_m_s``
relative to the subject — round the subject on an arc, never through it — so the
setpoint stream stays within what the vehicle can fly. The first vantage of a chase is
the shot's radius on the vehicle's own bearing (as the cone's), swinging round from there.

The vantage's velocity (the guided target's feed-forward) is the subject's horizontal
velocity plus the rate of the offset r (cos β, sin β), by finite difference between steps.
A vehicle flying a curve about the subject runs wide of its target (its position loop's
lag); the measured distance's error is integrated into r (``shot_trim_s``) to remove
that bias.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from chasecam.planning.vantage import ChaseConfig
from chasecam.schema import ConfigError, load

GroundFn = Callable[[float, float], float]
RESTART_GAP_S = 1.0  # a vantage not asked for this long starts again from the vehicle
_RELATIVE_DEG = {"behind": 180.0, "ahead": 0.0}


def shot_angle_rad(cfg: ChaseConfig) -> float | None:
    """The shot's bearing from the subject relative to its heading (rad), or None for shots
    that are not relative to the heading (cone, orbit, offset, look)."""
    if cfg.shot in _RELATIVE_DEG:
        return math.radians(_RELATIVE_DEG[cfg.shot])
    if cfg.shot == "side":
        return math.radians(90.0 if cfg.shot_side == "right" else -90.0)
    return None


def cone_radius_m(cfg: ChaseConfig, subject_below_m: float) -> float:
    """The cone's horizontal radius for a vantage ``subject_below_m`` above the subject."""
    return max(0.0, subject_below_m) / math.tan(math.radians(cfg.elevation_deg))


def shot_radius_m(cfg: ChaseConfig, subject_below_m: float) -> float:
    """The horizontal distance the shot asks for (m); the cone's radius where it says 0."""
    cone = cone_radius_m(cfg, subject_below_m)
    if cfg.shot == "orbit":
        return cfg.orbit_radius_m or cone
    if cfg.shot == "offset":
        return math.hypot(cfg.offset_n_m, cfg.offset_e_m)
    if cfg.shot in ("behind", "ahead", "side"):
        return cfg.shot_distance_m or cone
    return cone


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


def _toward(x: float, target: float, step: float) -> float:
    return x + min(max(target - x, -step), step)


class HeadingFilter:
    """The subject's smoothed horizontal velocity and heading.

    v_f ← v_f + (1 − e^(−dt/τ)) (v − v_f); heading = atan2(v_f,e, v_f,n) while
    |v_f| ≥ ``min_speed_m_s``, else the last one (None before the subject ever moved).
    """

    def __init__(self, tau_s: float, min_speed_m_s: float) -> None:
        self.tau_s = tau_s
        self.min_speed_m_s = min_speed_m_s
        self.vel_ne_m_s: NDArray[np.float64] | None = None
        self.heading_rad: float | None = None
        self._t: float | None = None

    def step(self, vel_ned_m_s: NDArray[np.float64], now_s: float) -> float | None:
        """Fold in the velocity at ``now_s``; the smoothed heading (rad) or None."""
        v = np.asarray(vel_ned_m_s, float)[:2]
        if not np.all(np.isfinite(v)):
            return self.heading_rad
        if self.vel_ne_m_s is None or self._t is None:
            self.vel_ne_m_s = v.copy()
        else:
            dt = max(0.0, now_s - self._t)
            k = 1.0 if self.tau_s <= 0.0 else 1.0 - math.exp(-dt / self.tau_s)
            self.vel_ne_m_s = self.vel_ne_m_s + k * (v - self.vel_ne_m_s)
        self._t = now_s
        if float(np.hypot(*self.vel_ne_m_s)) >= max(self.min_speed_m_s, 1e-6):
            self.heading_rad = math.atan2(self.vel_ne_m_s[1], self.vel_ne_m_s[0])
        return self.heading_rad


class ShotPlanner:
    """The vantage of the configured shot, moving without jumps when the shot changes.

    Parameters
    ----------
    cfg : ChaseConfig
        The shot and its parameters (``shot``, ``shot_distance_m``, ``orbit_*``, …).
    ground_fn : callable, optional
        Terrain height above home (up, m) at (north, east): the chase altitude is then
        above the ground under the vantage.
    """

    def __init__(self, cfg: ChaseConfig, ground_fn: GroundFn | None = None) -> None:
        self.cfg = cfg
        self.ground_fn = ground_fn
        self.heading = HeadingFilter(cfg.heading_tau_s, cfg.heading_min_speed_m_s)
        self._t: float | None = None
        self._bearing = 0.0  # world bearing subject → vantage, rad
        self._radius = 0.0  # m
        self._rel: float | None = None  # bearing relative to the heading (relative shots)
        self._look: NDArray[np.float64] | None = None
        self._prev_off: NDArray[np.float64] | None = None
        self._prev_up: float | None = None
        self.blending = False  # a change back to the cone still under way
        self._trim_m = 0.0  # radius correction from the measured distance (shot_trim_s)
        self._from_vehicle = False  # start the next vantage from the vehicle (after look)

    def _trim(
        self, veh: NDArray[np.float64], s: NDArray[np.float64], r_target: float, dt: float
    ) -> None:
        """Integrate the measured distance's error into the radius (once the shot's radius
        is reached): trim ← trim − (|vehicle − subject| − r) dt / shot_trim_s, within
        ±25 % of r. A vehicle flying a curve about the subject runs wide of its target by
        its position loop's lag; this takes the bias out without knowing the loop."""
        c = self.cfg
        if c.shot_trim_s <= 0.0 or c.shot in ("cone", "look") or dt <= 0.0:
            self._trim_m = 0.0
            return
        if abs(self._radius - r_target) > 0.05:
            return
        err = float(np.hypot(*(veh[:2] - s[:2]))) - r_target
        lim = 0.25 * r_target
        if abs(err) > 2.0 * lim:
            return  # still getting there (or thrown off): not a bias to take out
        self._trim_m = min(max(self._trim_m - err * dt / c.shot_trim_s, -lim), lim)

    def set_config(self, cfg: ChaseConfig) -> None:
        """A new shot (in flight): the vantage moves to it from where it is now."""
        if cfg.shot == "cone" and self.cfg.shot != "cone" and self._t is not None:
            self.blending = True  # back to the cone: through this planner until it is reached
        self._from_vehicle = self.cfg.shot == "look"  # the vantage was the hover point
        self._radius = max(0.0, self._radius + self._trim_m)  # the trim is kept, not dropped
        self._trim_m = 0.0
        self.cfg = cfg
        self.heading.tau_s = cfg.heading_tau_s
        self.heading.min_speed_m_s = cfg.heading_min_speed_m_s
        self._rel = None
        self._look = None

    @property
    def plain_cone(self) -> bool:
        """Whether the plain cone vantage applies (the cone shot, no transition left)."""
        return self.cfg.shot == "cone" and not self.blending

    def observe(self, vel_ned_m_s: NDArray[np.float64], now_s: float) -> float | None:
        """Fold the subject's velocity into the heading filter; the smoothed heading."""
        return self.heading.step(vel_ned_m_s, now_s)

    def vantage(
        self,
        subject_ned_m: NDArray[np.float64],
        subject_vel_ned_m_s: NDArray[np.float64],
        vehicle_ned_m: NDArray[np.float64],
        now_s: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """The vantage (NED, m) for the subject at ``subject_ned_m`` and its velocity (m/s;
        None: hold there without feed-forward). Call :meth:`observe` first each step."""
        c = self.cfg
        s = np.asarray(subject_ned_m, float)
        veh = np.asarray(vehicle_ned_m, float)
        fresh = self._t is None or now_s - self._t > RESTART_GAP_S
        dt = 0.0 if fresh or self._t is None else max(0.0, now_s - self._t)
        g_s = 0.0 if self.ground_fn is None else float(self.ground_fn(s[0], s[1]))
        below = g_s + c.altitude_m + float(s[2])  # vantage height minus the subject's
        r_target = shot_radius_m(c, below)
        if fresh:
            # As the cone: the vantage at the shot's radius on the vehicle's own bearing
            # (the vehicle flies there from wherever it is); the bearing then swings round.
            d = veh[:2] - s[:2]
            self._bearing = math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-3 else math.pi
            self._radius = r_target
            self._rel = None
            self._prev_off = None
            self._prev_up = None
            self._trim_m = 0.0
            if c.shot != "look":
                self._look = None
        self._t = now_s
        if self._from_vehicle and c.shot != "look":
            # from a hover (look): the vehicle's own bearing and distance, swinging from there
            d = veh[:2] - s[:2]
            self._bearing = math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-3 else math.pi
            self._radius = float(np.hypot(*d))
            self._rel = None
            self._prev_off = None
            self._from_vehicle = False
        if c.shot == "look":
            if self._look is None:
                self._look = veh.copy()
            self._prev_off = None
            return self._look.copy(), None
        step_m = c.shot_change_speed_m_s * dt
        self._radius = _toward(self._radius, r_target, step_m)
        if c.shot == "cone" and abs(self._radius - r_target) < 0.05:
            self.blending = False
        self._trim(veh, s, r_target, dt)
        ang_step = step_m / max(self._radius, 1.0)
        h = self.heading.heading_rad
        rel = shot_angle_rad(c)
        if rel is not None and h is not None:
            if self._rel is None:
                self._rel = _wrap(self._bearing - h)
            self._rel = self._rel + min(max(_wrap(rel - self._rel), -ang_step), ang_step)
            self._bearing = h + self._rel
        else:
            self._rel = None
            if c.shot == "orbit":
                sign = 1.0 if c.orbit_direction == "cw" else -1.0
                self._bearing += sign * math.radians(c.orbit_rate_deg_s) * dt
            elif c.shot == "offset":
                target = math.atan2(c.offset_e_m, c.offset_n_m)
                if c.offset_n_m == 0.0 and c.offset_e_m == 0.0:
                    target = self._bearing
                self._bearing += min(max(_wrap(target - self._bearing), -ang_step), ang_step)
            elif c.shot == "cone":
                d = veh[:2] - s[:2]
                if np.hypot(*d) > 1e-3:
                    self._bearing = math.atan2(d[1], d[0])
        self._bearing = _wrap(self._bearing)
        r = max(0.0, self._radius + self._trim_m)
        off = r * np.array([math.cos(self._bearing), math.sin(self._bearing)])
        xy = s[:2] + off
        up = c.altitude_m + (0.0 if self.ground_fn is None else float(self.ground_fn(*xy)))
        vel = np.zeros(3)
        vel[:2] = np.asarray(subject_vel_ned_m_s, float)[:2]
        if self._prev_off is not None and self._prev_up is not None and dt > 1e-6:
            vel[:2] += (off - self._prev_off) / dt
            vel[2] = -(up - self._prev_up) / dt
        self._prev_off, self._prev_up = off, up
        return np.array([xy[0], xy[1], -up]), vel


# The keys an operator may change in flight with the ``shot`` command.
SHOT_KEYS = (
    "shot",
    "shot_distance_m",
    "shot_side",
    "orbit_radius_m",
    "orbit_rate_deg_s",
    "orbit_direction",
    "offset_n_m",
    "offset_e_m",
    "heading_tau_s",
    "heading_min_speed_m_s",
    "shot_change_speed_m_s",
    "shot_lead_s",
    "shot_trim_s",
    "framing",
    "thirds_switch_m_s",
    "thirds_move_s",
)


def with_shot(cfg: ChaseConfig, changes: dict[str, Any]) -> ChaseConfig:
    """``cfg`` with the shot keys in ``changes`` set, validated as a config file's would be.

    Raises
    ------
    ConfigError
        A key that is not a shot key, or a value of the wrong type or out of range; the
        message names the key (``shot.orbit_rate_deg_s: 500.0 (deg/s) is out of range``).
    """
    bad = sorted(set(changes) - set(SHOT_KEYS))
    if bad:
        raise ConfigError(f"shot.{bad[0]}: not a shot key (shot keys: {', '.join(SHOT_KEYS)})")
    data = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}
    data.update(changes)
    return load(ChaseConfig, data, "shot")
