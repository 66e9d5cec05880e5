"""Keeping apart from the fleet's other vehicles (issue #18).

Every vehicle of a fleet keeps at least ``min_separation_m`` from every peer, on the
shared positions *with their uncertainty*: a peer's last reported position is predicted
to now with its velocity (at most ``max_predict_s``), and the keep-out radius about it is

    r = min_separation_m + k · sqrt(σ_own² + σ_peer² + (a_max · dt²/2)²)

(σ the one-sigma horizontal position errors; the last term the distance a peer
manoeuvring at ``a_max`` could have gone off its prediction in the news' age dt). A
target inside r is moved radially out to r, and the velocity feed-forward loses its
component towards the peer. News older than ``stale_s`` does not count (the fleet link
says when a peer is lost; the vehicle then goes on alone, and its own envelope still
holds). The envelope clamps afterwards: the fence has the last word.

Spread round the subject (:meth:`Separation.spread`): on the cone each vehicle keeps its
own bearing from the subject, so where a pair ends up is wherever the start left it —
walk-pair seed 1's pair 11.5 m apart, its rays meeting at a narrow angle, geolocation
with the subject's height 0.5 m wrong 0.83 m. A cone vantage less than ``spread_deg``
round the subject from a fresh peer's bearing is turned away from it by the shortfall
(at most ``spread_step_deg``), so the pair swings apart until its rays meet at
``spread_deg``; two on the same bearing part by name (the lower one anticlockwise
seen from above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import VehicleState
from chasecam.msgs.fleet import PeerState

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SeparationConfig:
    """The keep-out rule (see the module docstring)."""

    min_separation_m: float = 5.0
    k_sigma: float = 3.0
    peer_accel_m_s2: float = 2.5
    max_predict_s: float = 2.0
    stale_s: float = 2.0
    spread_deg: float = 90.0
    spread_step_deg: float = 20.0


class Separation:
    """The peers' last positions, and the rule that keeps a target away from them."""

    def __init__(self, cfg: SeparationConfig, name: str = "") -> None:
        self.cfg = cfg
        self.name = name  # this vehicle's fleet name (ties on one bearing part by it)
        self.peers: dict[str, PeerState] = {}
        self.pushed = 0

    def on_peer(self, p: PeerState) -> None:
        """A peer's news (already in this vehicle's frame and clock)."""
        self.peers[p.vehicle] = p

    def forget(self, name: str) -> None:
        """A peer lost: its last position no longer counts."""
        self.peers.pop(name, None)

    def radius_m(self, p: PeerState, own_sigma_m: float, now_s: float) -> float:
        """The keep-out radius about peer ``p`` now."""
        c = self.cfg
        dt = min(max(0.0, now_s - p.stamp_s), c.max_predict_s)
        drift = 0.5 * c.peer_accel_m_s2 * dt * dt
        return c.min_separation_m + c.k_sigma * math.sqrt(
            own_sigma_m**2 + p.vehicle_pos_sigma_m**2 + drift**2
        )

    def predicted(self, p: PeerState, now_s: float) -> FloatArray:
        """The peer's position predicted to now."""
        dt = min(max(0.0, now_s - p.stamp_s), self.cfg.max_predict_s)
        return p.vehicle_pos_ned_m + dt * p.vehicle_vel_ned_m_s

    def spread(self, vantage: FloatArray, subject: FloatArray, now_s: float) -> FloatArray:
        """``vantage`` turned about ``subject`` away from every fresh peer's bearing that is
        nearer than ``spread_deg`` (by the shortfall, at most ``spread_step_deg``); the
        radius and height are kept."""
        c = self.cfg
        d = np.asarray(vantage[:2], float) - subject[:2]
        r = float(np.hypot(*d))
        if c.spread_deg <= 0 or r < 1e-3 or not np.all(np.isfinite(vantage)):
            return vantage
        own = math.atan2(d[1], d[0])
        turn = 0.0
        for p in self.peers.values():
            if now_s - p.stamp_s > c.stale_s:
                continue
            q = self.predicted(p, now_s)[:2] - subject[:2]
            if float(np.hypot(*q)) < 1e-3:
                continue
            gap = math.remainder(own - math.atan2(q[1], q[0]), 2 * math.pi)
            short = math.radians(c.spread_deg) - abs(gap)
            if short <= 0:
                continue
            if abs(gap) > 1e-6:
                sign = 1.0 if gap > 0 else -1.0
            else:  # on one bearing: part by name
                sign = 1.0 if self.name < p.vehicle else -1.0
            turn += sign * short
        step = math.radians(c.spread_step_deg)
        turn = min(max(turn, -step), step)
        if turn == 0.0:
            return vantage
        out = np.array(vantage, dtype=float)
        a = own + turn
        out[0] = subject[0] + r * math.cos(a)
        out[1] = subject[1] + r * math.sin(a)
        return out

    def apply(
        self,
        target: FloatArray,
        vel: FloatArray | None,
        vehicle: VehicleState | None,
        now_s: float,
    ) -> tuple[FloatArray, FloatArray | None]:
        """``target`` (and its feed-forward ``vel``) moved out of every peer's keep-out."""
        if not self.peers or not np.all(np.isfinite(target)):
            return target, vel
        own_sigma = 0.0
        own = None
        if vehicle is not None:
            cov = vehicle.pos_cov_ned_m2
            own_sigma = math.sqrt(max(0.0, 0.5 * (cov[0, 0] + cov[1, 1])))
            own = vehicle.pos_ned_m
        out = np.array(target, dtype=float)
        v = None if vel is None else np.array(vel, dtype=float)
        for p in list(self.peers.values()):
            if now_s - p.stamp_s > self.cfg.stale_s:
                continue
            c = self.predicted(p, now_s)
            r = self.radius_m(p, own_sigma, now_s)
            d = out[:2] - c[:2]
            dist = float(np.hypot(*d))
            if dist >= r:
                continue
            if dist < 1e-6:  # on top of it: away along where this vehicle is
                d = (own[:2] - c[:2]) if own is not None else np.array([1.0, 0.0])
                if float(np.hypot(*d)) < 1e-6:
                    d = np.array([1.0, 0.0])
                dist = float(np.hypot(*d))
            u = d / dist
            out[:2] = c[:2] + u * r
            if v is not None:
                towards = -float(v[:2] @ u)
                if towards > 0:
                    v[:2] += towards * u
            self.pushed += 1
        return out, v
