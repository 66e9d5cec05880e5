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
