"""The subject's phone as a sensor: its error model, and a filter for its bias and latency.

A phone's GPS fix is not white noise about the subject. Its error wanders slowly (the
receiver's multipath and atmosphere change over tens of seconds), it may carry an offset
it does not report, and the fix is old when it arrives (the phone takes it, the app sends
it later, the radio carries it). Modelled per fix k, horizontally (n, e), against a track
of the subject with position p and velocity v at the fix's arrival::

    z_k = p − (τ + j_k) v + c + g_k + w_k

- ``c``: an offset the phone does not report (prior σ ``bias_sigma_m``), constant but for a
  slow drift (``OFFSET_DRIFT_M2_PER_S``);
- ``g``: the slow error, Gauss–Markov with correlation time ``error_tau_s`` and stationary
  variance ``(1 − white_share) σ_h²`` (σ_h the accuracy the phone reports): while no
  fix is checked against a seen subject, the estimate of g decays back to 0 and c stays;
- ``w``: the white part, variance ``white_share σ_h²``;
- ``τ``: the fix's latency (prior ``latency_s`` ± ``latency_sigma_s``), nearly constant;
- ``j_k``: the part of the fix's age the companion can see — how much later than the
  earliest one it arrived, by the phone's own time stamps (:class:`ArrivalAges`).

:class:`PhoneErrorFilter` estimates θ = (c, g, τ) with a Kalman filter whose measurement
is linear in θ: ``z − p + j v = H θ + w + e_p``, ``H = [I₂ | I₂ | −v]``, the track's
own position error ``e_p`` adding its covariance. Its innovations give the log-likelihood
of the fixes under "the phone is on this track" (prediction-error decomposition), which
the identity witness (:mod:`chasecam.tracking.witness`) accumulates per track; the fused
mode (:mod:`chasecam.tracking.beacon_fusion`) uses the subject's filter to correct each
fix before it enters the track.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.schema import param

FloatArray = NDArray[np.float64]
LATENCY_Q_S2_PER_S = 1e-4  # the latency drifts a little (app scheduling): (0.01 s)²/s
OFFSET_DRIFT_M2_PER_S = 1e-3  # the unreported offset drifts (0.03 m/√s: 1 m in 15 min)
_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class PhoneConfig:
    """The subject's phone: its error model, the identity witness and the fused mode."""

    witness: bool = param(
        True,
        doc="Judge which track carries the phone from its fixes and switch the subject to "
        "it (with hysteresis, said out loud); also the subject's chooser with no operator.",
    )
    error_tau_s: float = param(
        20.0, unit="s", lo=0.5, hi=3600.0, doc="Correlation time of the phone's slow error."
    )
    white_share: float = param(
        0.2,
        lo=0.01,
        hi=1.0,
        doc="Share of the phone's reported variance that is white (fix to fix); the rest "
        "wanders slowly.",
    )
    bias_sigma_m: float = param(
        2.0,
        unit="m",
        lo=0.0,
        hi=100.0,
        doc="1-σ of an offset the phone does not report (each horizontal axis).",
    )
    latency_s: float = param(
        0.3, unit="s", lo=0.0, hi=10.0, doc="Prior of a fix's age when it arrives."
    )
    latency_sigma_s: float = param(
        0.5, unit="s", lo=0.01, hi=10.0, doc="1-σ of that prior (the filter learns it)."
    )
    gate_prob: float = param(
        0.9999,
        lo=0.9,
        hi=0.9999999,
        doc="χ²₂ gate of a fix against a track's prediction (with the phone's error).",
    )
    choose_margin: float = param(
        4.6,
        lo=0.5,
        hi=100.0,
        doc="Log-likelihood lead (ln of the odds) over every other track and over 'none of "
        "them' that makes the phone choose a subject nobody chose (4.6: 100 to 1).",
    )
    switch_margin: float = param(
        9.2,
        lo=0.5,
        hi=200.0,
        doc="Lead over the current subject that makes the phone overrule a subject chosen "
        "by the operator or by the phone before (9.2: 10⁴ to 1).",
    )
    vel_sigma_m_s: float = param(
        0.5,
        unit="m/s",
        lo=0.05,
        hi=10.0,
        doc="1-σ (each axis) of a reported phone velocity against its track's: the "
        "receiver's Doppler noise and the subject's change of speed over the fix's age "
        "(the witness's velocity evidence, for phones that report one).",
    )
    memory_s: float = param(
        30.0, unit="s", lo=2.0, hi=3600.0, doc="The witness forgets old evidence this fast."
    )
    min_fixes: int = param(
        2, lo=1, hi=100, doc="Fixes a track must have been tested against before it is chosen."
    )
    fuse_max_age_s: float = param(
        3.0,
        unit="s",
        lo=0.1,
        hi=30.0,
        doc="Fused mode: a fix older than this on arrival (by the estimated latency) is not fused.",
    )
    vision_recent_s: float = param(
        0.5,
        unit="s",
        lo=0.0,
        hi=10.0,
        doc="Fused mode: the phone's bias is learnt only while the camera updated the "
        "subject's track this recently.",
    )


class ArrivalAges:
    """How much older than the freshest fix each fix is, by the phone's own time stamps.

    The phone's clock is not ours, so ``arrival − device_time`` is its offset plus the
    fix's age; its minimum over recent fixes is the offset plus the smallest age. A fix's
    ``extra`` age is its excess over that minimum (≥ 0): jitter the filter need not learn.
    """

    def __init__(self, window: int = 60) -> None:
        self._d: deque[float] = deque(maxlen=window)

    def extra_s(self, arrival_s: float, device_time_s: float) -> float:
        """The fix's age beyond the freshest recent fix's, s (0 with no device time)."""
        if not math.isfinite(device_time_s):
            return 0.0
        d = arrival_s - device_time_s
        self._d.append(d)
        return max(0.0, d - min(self._d))


class PhoneErrorFilter:
    """Kalman filter of the phone's offset c and slow error g (n, e, m) and its latency τ
    (s), as they are if the phone is on a given track: θ = (c_n, c_e, g_n, g_e, τ).

    Parameters
    ----------
    cfg : PhoneConfig
    h_acc_m : float
        The phone's reported 1-σ horizontal accuracy, m.
    t_s : float
        Time of the prior.
    """

    def __init__(self, cfg: PhoneConfig, h_acc_m: float, t_s: float) -> None:
        self.cfg = cfg
        self.t_s = float(t_s)
        self.theta = np.array([0.0, 0.0, 0.0, 0.0, cfg.latency_s])
        c2, g2 = cfg.bias_sigma_m**2, self.slow_var_m2(h_acc_m)
        self.P = np.diag([c2, c2, g2, g2, cfg.latency_sigma_s**2])
        self.n = 0  # fixes used

    def copy(self) -> PhoneErrorFilter:
        """An independent copy."""
        f = PhoneErrorFilter(self.cfg, 1.0, self.t_s)
        f.theta, f.P, f.n = self.theta.copy(), self.P.copy(), self.n
        return f

    def slow_var_m2(self, h_acc_m: float) -> float:
        """Stationary variance of the slow error g on each axis, m²."""
        return (1.0 - self.cfg.white_share) * h_acc_m**2

    def predict(self, t_s: float, h_acc_m: float) -> None:
        """Advance to ``t_s``: the slow error decays toward 0 and its variance toward the
        stationary one (g' = φ g, φ = e^(−dt/τ_g)); offset and latency drift slightly."""
        dt = t_s - self.t_s
        if dt <= 0.0:
            return
        self.t_s = float(t_s)
        phi = math.exp(-dt / self.cfg.error_tau_s)
        F = np.diag([1.0, 1.0, phi, phi, 1.0])
        qc, qg = OFFSET_DRIFT_M2_PER_S * dt, (1.0 - phi * phi) * self.slow_var_m2(h_acc_m)
        Q = np.diag([qc, qc, qg, qg, LATENCY_Q_S2_PER_S * dt])
        self.theta = F @ self.theta
        self.P = F @ self.P @ F.T + Q

    def innovation(
        self,
        z_ne_m: FloatArray,
        pos_ne_m: FloatArray,
        vel_ne_m_s: FloatArray,
        pos_cov_m2: FloatArray,
        h_acc_m: float,
        extra_age_s: float = 0.0,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Innovation r (2,), its covariance S (2, 2) and H (2, 5) of fix ``z`` against a
        track at ``pos`` (2,), ``vel`` (2,) with position covariance ``pos_cov`` (2, 2)."""
        v = np.asarray(vel_ne_m_s, float)[:2]
        H = np.array([[1.0, 0.0, 1.0, 0.0, -v[0]], [0.0, 1.0, 0.0, 1.0, -v[1]]])
        expected = np.asarray(pos_ne_m, float)[:2] - extra_age_s * v + H @ self.theta
        r = np.asarray(z_ne_m, float)[:2] - expected
        S = H @ self.P @ H.T + np.asarray(pos_cov_m2, float)[:2, :2]
        S = S + self.cfg.white_share * h_acc_m**2 * np.eye(2)
        return r, 0.5 * (S + S.T), H

    @staticmethod
    def nis(r: FloatArray, S: FloatArray) -> float:
        """Normalised innovation squared rᵀ S⁻¹ r."""
        return float(r @ np.linalg.solve(S, r))

    @staticmethod
    def log_likelihood(r: FloatArray, S: FloatArray) -> float:
        """ln N(r; 0, S) for a 2-vector."""
        return -0.5 * (PhoneErrorFilter.nis(r, S) + math.log(np.linalg.det(S)) + 2 * _LOG_2PI)

    def update(self, r: FloatArray, S: FloatArray, H: FloatArray) -> None:
        """Kalman update of θ with innovation r (from :meth:`innovation`)."""
        # K = P Hᵀ S⁻¹
        K = np.linalg.solve(S, H @ self.P).T
        # θ += K r
        self.theta = self.theta + K @ r
        # P = (I − K H) P (I − K H)ᵀ + K R Kᵀ (Joseph), R = S − H P Hᵀ
        IKH = np.eye(len(self.theta)) - K @ H
        R = S - H @ self.P @ H.T
        self.P = IKH @ self.P @ IKH.T + K @ R @ K.T
        self.P = 0.5 * (self.P + self.P.T)
        self.theta[4] = max(0.0, self.theta[4])  # a fix is never from the future
        self.n += 1

    @property
    def bias_ne_m(self) -> FloatArray:
        """Estimated offset + slow error (n, e), m."""
        return self.theta[:2] + self.theta[2:4]

    @property
    def latency_s(self) -> float:
        """Estimated latency, s."""
        return float(self.theta[4])
