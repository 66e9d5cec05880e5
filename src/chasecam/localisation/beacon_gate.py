"""The gate a beacon fix (the subject's phone) must pass before it is believed.

A fix is checked against the subject track's prediction (χ² on the position error with
the track's predicted covariance plus the fix's), or, with no recent track, against the
last accepted fix: a fix farther from it than ``speed_max_m_s`` allows (plus 3σ) is a
glitch. The gate keeps the last accepted fix itself.
"""

from __future__ import annotations

import math

import numpy as np

from chasecam.msgs import Observation, Track
from chasecam.uncertainty.distance import chi2_quantile

TRACK_MAX_AGE_S = 5.0  # gate a fix against the subject's track only this long


class BeaconGate:
    """χ² / speed gate for beacon observations.

    Parameters
    ----------
    gate_prob : float
        χ² probability of the 3-D gate against the subject's prediction.
    speed_max_m_s : float
        With no recent track, the largest plausible speed between two fixes, m/s.
    """

    def __init__(self, gate_prob: float, speed_max_m_s: float) -> None:
        self.d2_max = float(chi2_quantile(gate_prob, 3))
        self.speed_max_m_s = speed_max_m_s
        self.last: Observation | None = None

    def check(self, o: Observation, subject: Track | None) -> str:
        """Why the fix ``o`` is refused ('' if accepted; an accepted fix becomes ``last``)."""
        why = self._why(o, subject)
        if not why:
            self.last = o
        return why

    def _why(self, o: Observation, trk: Track | None) -> str:
        if trk is not None and o.stamp_s - trk.stamp_s <= TRACK_MAX_AGE_S:
            dt = max(0.0, o.stamp_s - trk.stamp_s)
            P = trk.cov
            # Constant-velocity prediction of the track's position covariance to the fix.
            cov = P[:3, :3] + dt * (P[:3, 3:] + P[3:, :3]) + dt * dt * P[3:, 3:]
            e = o.pos_ned_m - (trk.pos_ned_m + dt * trk.vel_ned_m_s)
            d2 = float(e @ np.linalg.solve(cov + o.cov_ned_m2, e))
            if d2 > self.d2_max:
                return (
                    f"beacon fix {np.linalg.norm(e[:2]):.0f} m from the subject's track "
                    f"(d² {d2:.0f} > {self.d2_max:.1f})"
                )
            return ""
        last = self.last
        if last is not None:
            dt = max(0.0, o.stamp_s - last.stamp_s)
            d = float(np.hypot(*(o.pos_ned_m[:2] - last.pos_ned_m[:2])))
            sig = math.sqrt(o.cov_ned_m2[0, 0] + last.cov_ned_m2[0, 0])
            if d > self.speed_max_m_s * dt + 3.0 * sig:
                return f"beacon fix jumped {d:.0f} m in {dt:.1f} s"
        return ""
