"""Time-aligned vehicle and gimbal poses: the pose at a frame's exposure, not the latest."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.geometry import R_NB_from_euler, euler_from_R_NB
from chasecam.msgs import GimbalState, VehicleState

HORIZON_S = 3.0


@dataclass(frozen=True)
class CameraPose:
    """Everything localisation needs about the camera at one instant, with uncertainty.

    ``yaw_rad`` is the camera's heading (vehicle yaw plus any gimbal yaw); ``pitch_rad`` and
    ``roll_rad`` are earth-frame gimbal angles. Their σ: the vehicle's attitude σ for yaw,
    the gimbal's σ for the earth-stabilised pitch and roll.
    """

    stamp_s: float
    pos_ned_m: NDArray[np.float64]
    pos_cov_ned_m2: NDArray[np.float64]
    yaw_rad: float
    pitch_rad: float
    roll_rad: float
    yaw_sigma_rad: float
    pitch_sigma_rad: float
    roll_sigma_rad: float


def _interp_angle(a0: float, a1: float, w: float) -> float:
    return a0 + w * math.remainder(a1 - a0, 2 * math.pi)


class PoseBuffer:
    """Keeps the last few seconds of vehicle and gimbal samples and interpolates them.

    Position is interpolated linearly between bracketing samples, or extrapolated from the
    newest with its velocity (at most 0.5 s); angles are interpolated on the circle and
    held beyond the newest sample.

    Parameters
    ----------
    fixed_mount_rpy_rad : (roll, pitch, yaw), optional
        A camera fixed to the body at these body-relative angles (ZYX, the optical axis
        pitched by ``pitch``, negative down) instead of a gimbal: the camera's attitude
        is the vehicle's composed with them, and gimbal reports are not needed.
    lever_arm_frd_m : (3,) array, optional
        The camera's position from the vehicle's centre, body FRD, m.
    """

    def __init__(
        self,
        fixed_mount_rpy_rad: tuple[float, float, float] | None = None,
        lever_arm_frd_m: NDArray[np.float64] | None = None,
    ) -> None:
        self.fixed_mount_rpy_rad = fixed_mount_rpy_rad
        arm = None if lever_arm_frd_m is None else np.asarray(lever_arm_frd_m, float)
        self._lever = arm if arm is not None and np.any(arm != 0.0) else None
        self._R_B_mount = (
            None if fixed_mount_rpy_rad is None else R_NB_from_euler(*fixed_mount_rpy_rad)
        )
        self._pos_t: list[float] = []
        self._pos: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] = []
        self._att_t: list[float] = []
        self._att: list[tuple[float, float, float, float]] = []  # yaw, σ, roll, pitch
        self._gim_t: list[float] = []
        self._gim: list[GimbalState] = []

    def add_vehicle(self, s: VehicleState) -> None:
        """Record a vehicle state (position and attitude samples are deduplicated)."""
        if not self._pos_t or s.pos_stamp_s > self._pos_t[-1]:
            self._pos_t.append(s.pos_stamp_s)
            self._pos.append((s.pos_ned_m, s.vel_ned_m_s, s.pos_cov_ned_m2))
        if not self._att_t or s.att_stamp_s > self._att_t[-1]:
            self._att_t.append(s.att_stamp_s)
            self._att.append((s.yaw_rad, s.att_sigma_rad, s.roll_rad, s.pitch_rad))
        self._trim(s.stamp_s)

    def shift(self, delta_ned_m: NDArray[np.float64]) -> None:
        """The navigation frame jumped (EKF reset): move the stored positions with it, so a
        frame exposed before the jump and localised after it is in the new frame too."""
        d = np.asarray(delta_ned_m, dtype=float)
        self._pos = [(p + d, v, c) for p, v, c in self._pos]

    def add_gimbal(self, g: GimbalState) -> None:
        """Record a gimbal attitude sample."""
        if not self._gim_t or g.stamp_s > self._gim_t[-1]:
            self._gim_t.append(g.stamp_s)
            self._gim.append(g)

    def _trim(self, now_s: float) -> None:
        for ts, vs in (
            (self._pos_t, self._pos),
            (self._att_t, self._att),
            (self._gim_t, self._gim),
        ):
            k = bisect.bisect_left(ts, now_s - HORIZON_S)
            if k > 0:
                del ts[:k]
                del vs[:k]

    @staticmethod
    def _bracket(ts: list[float], t: float) -> tuple[int, int, float] | None:
        if not ts:
            return None
        k = bisect.bisect_right(ts, t)
        if k == 0:
            return 0, 0, 0.0
        if k == len(ts):
            return k - 1, k - 1, 0.0
        t0, t1 = ts[k - 1], ts[k]
        return k - 1, k, (t - t0) / (t1 - t0)

    def at(self, t_s: float) -> CameraPose | None:
        """The camera pose at ``t_s``, or None without vehicle (and, for a gimbal, gimbal)
        samples."""
        bp = self._bracket(self._pos_t, t_s)
        ba = self._bracket(self._att_t, t_s)
        bg = self._bracket(self._gim_t, t_s) if self._R_B_mount is None else None
        if bp is None or ba is None or (bg is None and self._R_B_mount is None):
            return None
        i, j, w = bp
        p0, v0, c0 = self._pos[i]
        if i == j:
            dt = max(-0.5, min(0.5, t_s - self._pos_t[i]))
            pos = p0 + v0 * dt
        else:
            pos = (1 - w) * p0 + w * self._pos[j][0]
        i, j, w = ba
        yaw_v = _interp_angle(self._att[i][0], self._att[j][0], w)
        att_sigma = self._att[i][1]
        roll_v = _interp_angle(self._att[i][2], self._att[j][2], w)
        pitch_v = self._att[i][3] + w * (self._att[j][3] - self._att[i][3])
        if self._lever is not None:
            pos = pos + R_NB_from_euler(roll_v, pitch_v, yaw_v) @ self._lever
        if self._R_B_mount is not None:
            # A fixed camera: the body's attitude composed with the mount's boresight; its
            # pitch and roll are as good as the vehicle's attitude.
            R = R_NB_from_euler(roll_v, pitch_v, yaw_v) @ self._R_B_mount
            roll, pitch, yaw = euler_from_R_NB(R)
            tilt_sigma = att_sigma
        else:
            assert bg is not None
            i, j, w = bg
            g0, g1 = self._gim[i], self._gim[j]
            pitch = g0.pitch_rad + w * (g1.pitch_rad - g0.pitch_rad)
            roll = g0.roll_rad + w * (g1.roll_rad - g0.roll_rad)
            gyaw = _interp_angle(g0.yaw_rad, g1.yaw_rad, w)
            yaw = yaw_v + gyaw if g0.yaw_in_vehicle_frame else gyaw
            tilt_sigma = g0.sigma_rad  # earth-frame pitch and roll are the gimbal's own
        return CameraPose(
            t_s,
            pos,
            c0,
            math.remainder(yaw, 2 * math.pi),
            pitch,
            roll,
            att_sigma,  # the camera's heading is the vehicle's (plus the gimbal's yaw)
            tilt_sigma,
            tilt_sigma,
        )
