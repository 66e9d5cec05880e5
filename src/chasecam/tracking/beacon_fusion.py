"""The fused mode's observation path: each phone fix enters the subject's track.

The fix is an observation of where the subject was ``age`` ago, offset by the phone's
offset and slow error. With the subject's track at the frame's time t (position p,
velocity v, position covariance P_p) and the phone's error filter θ = (c, g, τ) (its
covariance P_θ, :class:`~chasecam.tracking.phone.PhoneErrorFilter`), the innovation is::

    r = z − (p − a v + H θ),      S = P_p + H P_θ Hᵀ + W,     H = [I₂ | I₂ | −v]

with a the fix's known age (arrival to the frame, plus the jitter its time stamps show)
and W the phone's white noise. This is the joint update of (track, θ), split in two
(their cross-covariance neglected):

- the track takes the corrected fix ``z_c = z − H θ + a v`` (the position now) with
  ``R = H P_θ Hᵀ + W``: gain P_p S⁻¹ — a fix whose bias is well known counts for much
  while the camera is blind, little while the camera sees the subject (its P_p is small);
- θ takes the same innovation with ``R = P_p + W`` — only while the camera updated the
  subject's track within ``vision_recent_s`` (learning the phone's offset from the
  phone's own fixes would be circular), gain P_θ Hᵀ S⁻¹.

While the camera does not see the subject, every fix carries the same error of θ, so
fusing n of them does not shrink it n-fold: the track's position covariance is held at
least at H P_θ Hᵀ (a consider bound), which keeps its gate honest for the camera's
return. A fix whose NIS exceeds the χ²₂ gate (``gate_prob``) is refused: a glitch. Horizontal only:
the phone's altitude enters with a vertical σ it cannot beat (``VERTICAL_SIGMA_M`` on top
of its own). When the subject changes to another track the phone's filter starts from
the witness's filter for that track (the phone's error as it looked on it), else from
the prior.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.tracking.phone import PhoneConfig, PhoneErrorFilter
from chasecam.uncertainty.distance import chi2_quantile

FloatArray = NDArray[np.float64]
VERTICAL_SIGMA_M = 10.0  # a phone's altitude: barometer-less GPS height, tens of metres off


@dataclass(frozen=True)
class FusedFix:
    """A fix corrected to the frame's time for the subject's track: z (3,) m, R (3, 3) m²;
    or refused (``reason``). ``residual_m``: |r| horizontally. ``floor_m2``: while the
    camera does not see the subject, the offset's uncertainty H P_θ Hᵀ that every fix
    shares — the track may not become surer than that (``MultiTargetTracker.observe``)."""

    z_m: FloatArray | None
    R_m2: FloatArray | None
    reason: str = ""
    floor_m2: FloatArray | None = None
    residual_m: float = math.nan
    learnt: bool = False


class BeaconFuser:
    """The subject's phone-error filter and the corrected observation of each fix.

    Parameters
    ----------
    cfg : PhoneConfig
    """

    def __init__(self, cfg: PhoneConfig) -> None:
        self.cfg = cfg
        self.gate_d2 = float(chi2_quantile(cfg.gate_prob, 2))
        self.track_id: int | None = None
        self.filt: PhoneErrorFilter | None = None
        self.fused = 0
        self.refused = 0
        self.learnt = 0

    def start(self, track_id: int, filt: PhoneErrorFilter | None) -> None:
        """The subject is now ``track_id``; ``filt`` the phone's filter on it (copied)."""
        self.track_id = track_id
        if filt is None:
            self.filt = None
            return
        self.filt = filt.copy()

    def fix(
        self,
        t_s: float,
        fix_pos_ned_m: FloatArray,
        fix_cov_ned_m2: FloatArray,
        arrival_s: float,
        extra_age_s: float,
        track_x: FloatArray,
        track_P: FloatArray,
        vision_recent: bool,
    ) -> FusedFix:
        """The fix (NED m, its covariance; arrived at ``arrival_s``, ``extra_age_s`` older
        by its time stamps) as an observation of the subject's track at ``t_s`` (state x
        (≥6,) NED position and velocity, P its covariance)."""
        h_acc = math.sqrt(max(fix_cov_ned_m2[0, 0], 1e-6))
        if self.filt is None:
            self.filt = PhoneErrorFilter(self.cfg, h_acc, arrival_s)
        f = self.filt
        f.predict(arrival_s, h_acc)
        age = max(0.0, t_s - arrival_s) + extra_age_s
        if age + f.latency_s > self.cfg.fuse_max_age_s:
            self.refused += 1
            return FusedFix(None, None, f"fix {age + f.latency_s:.1f} s old: not fused")
        v = track_x[3:5]
        r, S, H = f.innovation(fix_pos_ned_m[:2], track_x[:2], v, track_P[:2, :2], h_acc, age)
        d2 = PhoneErrorFilter.nis(r, S)
        if d2 > self.gate_d2:
            self.refused += 1
            return FusedFix(
                None,
                None,
                f"beacon fix {np.hypot(*r):.0f} m from the subject's track "
                f"(phone offset {np.hypot(*f.bias_ne_m):.1f} m allowed; "
                f"d² {d2:.0f} > {self.gate_d2:.1f})",
                float(np.hypot(*r)),
            )
        W = self.cfg.white_share * h_acc**2 * np.eye(2)
        z = np.empty(3)
        # z_c = z − H θ + a v: where the phone says the subject is now, its offset removed
        z[:2] = fix_pos_ned_m[:2] - H @ f.theta + age * v
        z[2] = fix_pos_ned_m[2]
        R = np.zeros((3, 3))
        R[:2, :2] = H @ f.P @ H.T + W
        R[2, 2] = fix_cov_ned_m2[2, 2] + VERTICAL_SIGMA_M**2
        learnt = False
        floor = None
        if vision_recent:
            f.update(r, S, H)
            self.learnt += 1
            learnt = True
        else:  # the fixes share θ's error: n of them do not average it away
            floor = np.zeros((3, 3))
            floor[:2, :2] = R[:2, :2] - W
        self.fused += 1
        return FusedFix(z, 0.5 * (R + R.T), "", float(np.hypot(*r)), learnt, floor)
