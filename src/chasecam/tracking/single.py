"""A single-target tracker: one Kalman track of the subject, gated by Mahalanobis distance.

Each frame: predict the track to the frame time; among the frame's observations take the
one nearest to the prediction (Mahalanobis) inside the χ²₃ gate and update with it; if
none is inside the gate, the track coasts (a missed detection is a value, not an error).
With no track, the first observation starts a tentative one; ``confirm_hits`` updates
confirm it; it is deleted after ``max_coast_s`` without updates or when its position σ
exceeds ``max_pos_sigma_m``. The companion uses
:class:`chasecam.tracking.MultiTargetTracker`; this one stays as the simplest
reference (and for the pipeline benchmark).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chasecam.msgs import ObservationSet, Track, TrackSet
from chasecam.schema import param
from chasecam.tracking.kalman import kalman_update
from chasecam.tracking.models import ConstantVelocity
from chasecam.uncertainty.distance import chi2_quantile


@dataclass(frozen=True)
class SingleTrackerConfig:
    """Single-target tracker tuning (the multi-target tracker has :class:`TrackerConfig`)."""

    accel_sigma_m_s2: float = param(
        1.5, unit="m/s²", lo=0.01, hi=50.0, doc="Process noise: white acceleration σ."
    )
    gate_prob: float = param(0.999, lo=0.5, hi=0.999999, doc="χ²₃ gate probability.")
    confirm_hits: int = param(3, lo=1, hi=50, doc="Updates to confirm a track.")
    max_coast_s: float = param(6.0, unit="s", lo=0.1, hi=120.0, doc="Delete after this coast.")
    max_pos_sigma_m: float = param(
        25.0, unit="m", lo=1.0, hi=1000.0, doc="Delete when position σ grows past this."
    )
    init_vel_sigma_m_s: float = param(
        4.0, unit="m/s", lo=0.1, hi=100.0, doc="Velocity σ of a new track."
    )


class SingleTargetTracker:
    """Tracks one subject. Pure: state changes only through :meth:`step`."""

    def __init__(self, cfg: SingleTrackerConfig | None = None) -> None:
        self.cfg = cfg or SingleTrackerConfig()
        self.model = ConstantVelocity(self.cfg.accel_sigma_m_s2)
        self.gate_d2 = float(chi2_quantile(self.cfg.gate_prob, 3))
        self.x: np.ndarray | None = None
        self.P: np.ndarray | None = None
        self.t_s = 0.0
        self.last_update_s = 0.0
        self.hits = 0
        self.next_id = 1
        self.track_id = 0

    def step(self, obs: ObservationSet) -> TrackSet:
        """Predict to ``obs.stamp_s``, associate, update or coast; return the live tracks."""
        t = obs.stamp_s
        if self.x is not None and self.P is not None:
            if t < self.t_s:
                return self._tracks(self.t_s)  # time went backwards: ignore the stale set
            self.x, self.P = self.model.predict(self.x, self.P, t - self.t_s)
            self.t_s = t
            best = None
            for o in obs.observations:
                R = o.cov_ned_m2
                S = self.P[:3, :3] + R
                y = o.pos_ned_m - self.x[:3]
                try:
                    d2 = float(y @ np.linalg.solve(S, y))
                except np.linalg.LinAlgError:
                    continue
                if math.isfinite(d2) and d2 <= self.gate_d2 and (best is None or d2 < best[0]):
                    best = (d2, o)
            if best is not None:
                self.x, self.P, _ = kalman_update(
                    self.x, self.P, best[1].pos_ned_m, best[1].cov_ned_m2
                )
                self.hits += 1
                self.last_update_s = t
            sigma = math.sqrt(max(0.0, float(np.max(np.linalg.eigvalsh(self.P[:3, :3])))))
            if t - self.last_update_s > self.cfg.max_coast_s or sigma > self.cfg.max_pos_sigma_m:
                self.x = self.P = None
        if self.x is None and obs.observations:
            o = min(obs.observations, key=lambda o: float(np.trace(o.cov_ned_m2)))
            self.x = np.concatenate([o.pos_ned_m, np.zeros(3)])
            self.P = np.zeros((6, 6))
            self.P[:3, :3] = o.cov_ned_m2
            self.P[3:, 3:] = np.eye(3) * self.cfg.init_vel_sigma_m_s**2
            self.P[5, 5] = 0.25  # people stay on the ground: little vertical speed
            self.t_s = self.last_update_s = t
            self.hits = 1
            self.track_id = self.next_id
            self.next_id += 1
        return self._tracks(t)

    def _tracks(self, t: float) -> TrackSet:
        if self.x is None or self.P is None:
            return TrackSet(t, ())
        if self.t_s - self.last_update_s > 1e-9:
            status = "coasting"
        else:
            status = "confirmed" if self.hits >= self.cfg.confirm_hits else "tentative"
        return TrackSet(
            t,
            (
                Track(
                    self.t_s,
                    self.track_id,
                    self.x,
                    self.P,
                    status,
                    is_subject=self.hits >= self.cfg.confirm_hits,
                ),
            ),
        )
