"""Constant-velocity motion model and the Kalman measurement update."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

H_POS = np.hstack([np.eye(3), np.zeros((3, 3))])


@dataclass(frozen=True)
class ConstantVelocity:
    """Nearly-constant-velocity model, white-noise acceleration of spectral density q.

    State x = [p; v] (NED, m and m/s). Over dt:

        F = [[I, dt·I], [0, I]]
        Q = q · [[dt³/3·I, dt²/2·I], [dt²/2·I, dt·I]]     (q = σ_a², m²/s³)
    """

    accel_sigma_m_s2: float = 1.0

    def predict(
        self, x: NDArray[np.float64], P: NDArray[np.float64], dt_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted (x, P) after ``dt_s`` seconds (dt ≥ 0)."""
        dt = max(0.0, dt_s)
        I3 = np.eye(3)
        F = np.block([[I3, dt * I3], [np.zeros((3, 3)), I3]])
        q = self.accel_sigma_m_s2**2
        Q = q * np.block([[dt**3 / 3 * I3, dt**2 / 2 * I3], [dt**2 / 2 * I3, dt * I3]])
        # x⁻ = F x
        x_pred = F @ x
        # P⁻ = F P Fᵀ + Q
        P_pred = F @ P @ F.T + Q
        return x_pred, 0.5 * (P_pred + P_pred.T)


def kalman_update(
    x: NDArray[np.float64],
    P: NDArray[np.float64],
    z: NDArray[np.float64],
    R: NDArray[np.float64],
    H: NDArray[np.float64] = H_POS,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Kalman update with measurement z = H x + noise(R); returns (x⁺, P⁺, Mahalanobis²)."""
    # y = z − H x
    y = z - H @ x
    # S = H P Hᵀ + R
    S = H @ P @ H.T + R
    # K = P Hᵀ S⁻¹   (solve, not invert)
    K = np.linalg.solve(S, H @ P).T
    # x⁺ = x + K y
    x_new = x + K @ y
    # P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ   (Joseph form: stays symmetric positive)
    IKH = np.eye(len(x)) - K @ H
    P_new = IKH @ P @ IKH.T + K @ R @ K.T
    d2 = float(y @ np.linalg.solve(S, y))
    return x_new, 0.5 * (P_new + P_new.T), d2
