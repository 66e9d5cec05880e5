"""Motion models: nearly-constant velocity and nearly-constant acceleration (DESIGN §3).

Each model is linear: x(t+dt) = F(dt) x(t) + w with w ~ N(0, Q(dt)), the same for all
three NED axes. The state is ordered by derivative, then axis: CV x = [p(3), v(3)],
CA x = [p(3), v(3), a(3)]. Process noise is set in m/s² units, as a user thinks of it:

- CV: white acceleration of σ ``accel_sigma_m_s2``; spectral density q = σ² (m²/s³),
  Q = q [[dt³/3, dt²/2], [dt²/2, dt]] ⊗ I₃ (the continuous white-noise acceleration model,
  Bar-Shalom et al. 2001, §6.2.2).
- CA: white jerk; ``accel_change_sigma_m_s2`` is the σ of the change of acceleration over
  one second, so q = σ²/1 s (m²/s⁵), Q = q [[dt⁵/20, dt⁴/8, dt³/6], [dt⁴/8, dt³/3, dt²/2],
  [dt³/6, dt²/2, dt]] ⊗ I₃ (§6.2.3).

``predict`` works on a whole stack of tracks at once: x (N, d), P (N, d, d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
I3 = np.eye(3)


def _kron3(block: FloatArray) -> FloatArray:
    return np.kron(block, I3)


class _Cached:
    """Remembers the last (dt, F, Q): frames come at a steady rate, so dt repeats."""

    def transition(self, dt_s: float) -> tuple[FloatArray, FloatArray]:
        """F(dt) and Q(dt); dt is clamped to ≥ 0."""
        dt = round(max(0.0, float(dt_s)), 9)  # 1 ns: equal frame intervals hit the cache
        cache = self.__dict__.get("_cache")
        if cache is None or cache[0] != dt:
            cache = (dt, *self._build(dt))
            object.__setattr__(self, "_cache", cache)
        return cache[1], cache[2]

    def _build(self, dt: float) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError

    def predict(self, x: FloatArray, P: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
        """Predicted (x, P) after ``dt_s`` seconds; x (d,) or (N, d), P (d, d) or (N, d, d)."""
        return _predict(self.transition(dt_s), x, P)


@dataclass(frozen=True)
class ConstantVelocity(_Cached):
    """Nearly-constant-velocity model, 6 states [p; v] (NED, m and m/s)."""

    accel_sigma_m_s2: float = 1.0
    dim: int = 6

    def _build(self, dt: float) -> tuple[FloatArray, FloatArray]:
        F = _kron3(np.array([[1.0, dt], [0.0, 1.0]]))
        q = self.accel_sigma_m_s2**2
        Q = q * _kron3(np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]))
        return F, Q


@dataclass(frozen=True)
class ConstantAcceleration(_Cached):
    """Nearly-constant-acceleration model, 9 states [p; v; a] (NED, m, m/s, m/s²)."""

    accel_change_sigma_m_s2: float = 1.0
    dim: int = 9

    def _build(self, dt: float) -> tuple[FloatArray, FloatArray]:
        F = _kron3(np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]))
        q = self.accel_change_sigma_m_s2**2  # per 1 s reference interval
        Q = q * _kron3(
            np.array(
                [
                    [dt**5 / 20, dt**4 / 8, dt**3 / 6],
                    [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                    [dt**3 / 6, dt**2 / 2, dt],
                ]
            )
        )
        return F, Q


MotionModel = ConstantVelocity | ConstantAcceleration


def make_model(name: str, sigma_m_s2: float) -> MotionModel:
    """The model called ``name`` ("cv" or "ca") with its noise σ in m/s²."""
    if name == "cv":
        return ConstantVelocity(sigma_m_s2)
    if name == "ca":
        return ConstantAcceleration(sigma_m_s2)
    raise ValueError(f"motion model must be 'cv' or 'ca'; got {name!r}")


def _predict(
    FQ: tuple[FloatArray, FloatArray], x: FloatArray, P: FloatArray
) -> tuple[FloatArray, FloatArray]:
    F, Q = FQ
    if P.ndim == 3 and len(P) == 1:  # one track: 2-D ``.dot``, a third the cost of ``@``
        P_one = F.dot(P[0]).dot(F.T) + Q
        return x.dot(F.T), (0.5 * (P_one + P_one.T))[None]
    # x⁻ = F x   (row-stacked: X⁻ = X Fᵀ)
    x_pred = x @ F.T
    # P⁻ = F P Fᵀ + Q
    P_pred = F @ P @ F.T + Q
    return x_pred, 0.5 * (P_pred + np.swapaxes(P_pred, -1, -2))


def initial_cov(
    dim: int,
    pos_cov_m2: FloatArray,
    vel_sigma_m_s: float,
    vert_vel_sigma_m_s: float,
    acc_sigma_m_s2: float = 2.0,
) -> FloatArray:
    """Covariance of a new track: observed position, broad velocity (and acceleration)."""
    P = np.zeros((dim, dim))
    P[:3, :3] = pos_cov_m2
    P[3:6, 3:6] = np.diag([vel_sigma_m_s**2, vel_sigma_m_s**2, vert_vel_sigma_m_s**2])
    if dim == 9:
        P[6:, 6:] = I3 * acc_sigma_m_s2**2
    return P


def common_mode_taus(
    vehicle_position_tau_s: float, camera_attitude_tau_s: float, target_height_tau_s: float
) -> FloatArray:
    """Time constants, s, of the common-mode sources in ``msgs.core.COMMON_SOURCES`` order."""
    v, a, h = vehicle_position_tau_s, camera_attitude_tau_s, target_height_tau_s
    return np.array([v, v, v, a, a, a, h])


def consider_predict(F: FloatArray, C: FloatArray, taus_s: FloatArray, dt_s: float) -> FloatArray:
    """Cross-covariances C (N, d, m) of track errors with the common sources, ``dt_s`` later.

    Each source is a unit-variance first-order Gauss–Markov process,
    β(t + dt) = a β(t) + √(1 − a²) w, a = exp(−dt/τ), and the track error goes e⁻ = F e + w_q,
    so C⁻ = E[e⁻ β(t + dt)ᵀ] = F C diag(a). Its own covariance stays I (stationary), which
    is why the tracker need not carry it.
    """
    a = np.exp(-max(0.0, float(dt_s)) / taus_s)
    if C.ndim == 3 and len(C) == 1:  # one track (as in _predict)
        return (F.dot(C[0]) * a)[None]
    return (F @ C) * a


@dataclass(frozen=True)
class CommonModeModel:
    """How the observations' common-mode sources (``msgs.core.COMMON_SOURCES``) evolve.

    Every source is a unit-variance first-order Gauss–Markov process with its time
    constant (``taus_s``, :func:`common_mode_taus`), except, when ``smoothing_s`` > 0, the
    vehicle's published position error: the autopilot's estimator follows its GPS through
    a first-order lag, so that error is g (the GPS's own Gauss–Markov error, τ) seen
    through ṗ = (g − p)/τ_f, τ_f = ``smoothing_s``. It is then smooth: over intervals
    shorter than a few τ_f it drifts at a rate (σ_ṗ = σ/√(τ_f (τ + τ_f)) per unit source)
    instead of jumping with white increments, which is what a short velocity-estimation
    window sees.

    The tracker carries the cross-covariance of each track's error with a unit-variance,
    *uncorrelated* source vector u (stationary covariance I, as
    :func:`chasecam.tracking.kalman.consider_update_batch` assumes). With smoothing, per
    vehicle axis p̃ = p/√ρ (unit variance; ρ = Var p = τ/(τ + τ_f)) and g = u₁,
    p̃ = r u₁ + √(1 − r²) u₂ with r = Corr(g, p̃) = √ρ; u₂ sits in the vehicle source's own
    column and u₁ in one of three extra columns appended after ``COMMON_SOURCES``. An
    observation's factor L (3, 7) on p̃ becomes (3, 10) on u by :meth:`lift`; u evolves as
    u⁺ = Φ u + noise with Φ the exact discretisation (:meth:`transition`), so
    C⁻ = F C Φᵀ (:meth:`predict`). With ``smoothing_s`` = 0 all of this is
    :func:`consider_predict` on the 7 sources.

    With ``detection_white_share`` f < 1, only f of each observation's independent
    covariance R − L Lᵀ (the detector's claim) is new in every frame; the rest is an
    error of the tracked object's detection (where a blob's centroid sits on the body,
    which changes with its silhouette, not from frame to frame): a Gauss–Markov source of
    time constant ``detection_tau_s`` *per track*, three last columns whose factor is the
    Cholesky factor of (1 − f)(R − L Lᵀ) (continuous in the geometry, so a unit source
    maps the same way from frame to frame). Like every carried source, the gain is
    blind to it (it is passed through, not filtered), and P and C carry it exactly.
    """

    taus_s: FloatArray
    smoothing_s: float = 0.0
    detection_white_share: float = 1.0
    detection_tau_s: float = 1e4

    @property
    def detection(self) -> bool:
        """Whether the detection error carries a correlated part (three last columns)."""
        return self.detection_white_share < 1.0

    @property
    def m(self) -> int:
        """Number of carried sources (columns of C)."""
        n = len(self.taus_s) + (3 if self.smoothing_s > 0.0 else 0)
        return n + (3 if self.detection else 0)

    def _mix(self) -> tuple[float, float]:
        """(r, √(1 − r²)): the published error's weights on (u₁, u₂)."""
        tau, tf = float(self.taus_s[0]), self.smoothing_s
        rho = tau / (tau + tf)
        return math.sqrt(rho), math.sqrt(1.0 - rho)

    def lift(self, L: FloatArray | None, R: FloatArray) -> FloatArray | None:
        """Factors on u, (M, 3, m), from the observations' factors L (M, 3, 7; None:
        zeros) and total covariances R (M, 3, 3); None when there is nothing to carry."""
        if L is None:
            if not self.detection:
                return None
            L = np.zeros((len(R), 3, len(self.taus_s)))
        parts = [L]
        if self.smoothing_s > 0.0:
            r, s = self._mix()
            Lv = L[:, :, :3]
            parts = [Lv * s, L[:, :, 3:], Lv * r]
        if self.detection:
            Rind = R - L @ L.swapaxes(1, 2)
            A = (1.0 - self.detection_white_share) * 0.5 * (Rind + Rind.swapaxes(1, 2))
            A = A + 1e-12 * I3  # rank-deficient (no error along the ground normal): make PD
            ok = np.linalg.eigvalsh(A)[:, 0] > 0.0  # round-off may leave it indefinite
            Ld = np.zeros_like(A)
            Ld[ok] = np.linalg.cholesky(A[ok])
            parts.append(Ld)
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=2)

    def transition(self, dt_s: float) -> FloatArray:
        """Φ (m, m) of u over ``dt_s`` (clamped ≥ 0), cached for repeated intervals."""
        dt = round(max(0.0, float(dt_s)), 9)
        cache = self.__dict__.get("_cache")
        if cache is None or cache[0] != dt:
            cache = (dt, self._build(dt))
            object.__setattr__(self, "_cache", cache)
        return cache[1]

    def _build(self, dt: float) -> FloatArray:
        n = len(self.taus_s)
        Phi = np.zeros((self.m, self.m))
        Phi[:n, :n] = np.diag(np.exp(-dt / self.taus_s))
        if self.detection:
            Phi[-3:, -3:] = I3 * math.exp(-dt / self.detection_tau_s)
        if self.smoothing_s <= 0.0:
            return Phi
        tau, tf = float(self.taus_s[0]), self.smoothing_s
        a, b = math.exp(-dt / tau), math.exp(-dt / tf)
        # p(t+dt) = b p + c g with c = τ (a − b)/(τ − τ_f)  (→ (dt/τ_f) e^(−dt/τ) as τ_f → τ)
        c = tau * (a - b) / (tau - tf) if abs(tau - tf) > 1e-9 * tau else dt / tf * a
        r, s = self._mix()
        # on (g, p̃): [[a, 0], [c/√ρ, b]];  on (u₁, u₂): W⁻¹ Φ_s W with W = [[1, 0], [r, s]]
        W = np.array([[1.0, 0.0], [r, s]])
        Phi_u = np.linalg.solve(W, np.array([[a, 0.0], [c / r, b]]) @ W)
        for j in range(3):  # axis j: u₂ in column j, u₁ in column n + j
            Phi[n + j, n + j], Phi[n + j, j] = Phi_u[0, 0], Phi_u[0, 1]
            Phi[j, n + j], Phi[j, j] = Phi_u[1, 0], Phi_u[1, 1]
        return Phi

    def phi(self, dt_s: float) -> FloatArray:
        """Φ (m, m) with C⁻ = F C Φᵀ over ``dt_s`` seconds: as :meth:`predict` uses it
        (diag(exp(−dt/τ)) without smoothing or detection sources, else :meth:`transition`)."""
        if self.m == len(self.taus_s):
            return np.diag(np.exp(-max(0.0, float(dt_s)) / self.taus_s))
        return self.transition(dt_s)

    def predict(self, F: FloatArray, C: FloatArray, dt_s: float) -> FloatArray:
        """C⁻ = F C Φᵀ for C (N, d, m) over ``dt_s`` seconds."""
        if self.m == len(self.taus_s):
            return consider_predict(F, C, self.taus_s, dt_s)
        PhiT = self.transition(dt_s).T
        if C.ndim == 3 and len(C) == 1:  # one track (as in _predict)
            return F.dot(C[0]).dot(PhiT)[None]
        return F @ C @ PhiT
