"""Gimbal pointing: the pitch command slewed at a rate limit, and aiming at an image point.

A fast slew (the jump from the search pitch to the subject's, at the gimbal's 120°/s)
makes every frame taken during it localise with a stale gimbal angle: the gimbal's
attitude reports arrive at 25 Hz, and near the horizon a few degrees of pitch move the
ground point by tens of metres. Slewing the command at ``gimbal_rate_max_deg_s`` keeps
the angle the localiser interpolates within a degree or two of the true one.

Framing on the thirds (:class:`ImagePoint`, :func:`aim`): the desired image point is a
vertical third with lead room in the direction of motion; the yaw and pitch that put the
subject there are solved exactly for the camera ray through that point.
"""

from __future__ import annotations

import math

import numpy as np


class PitchSlew:
    """Rate-limits successive pitch commands (rad) to ``rate_max_deg_s``."""

    def __init__(self, rate_max_deg_s: float) -> None:
        self.rate_rad_s = math.radians(rate_max_deg_s)
        self.last: tuple[float, float] | None = None  # (time s, commanded pitch rad)

    def step(self, pitch_rad: float, now_s: float) -> float:
        """The pitch to command at ``now_s`` on the way to ``pitch_rad``."""
        if self.last is not None and math.isfinite(pitch_rad):
            t0, p0 = self.last
            step = self.rate_rad_s * max(0.0, now_s - t0)
            pitch_rad = p0 + min(max(pitch_rad - p0, -step), step)
        self.last = (now_s, pitch_rad)
        return pitch_rad


def aim(
    camera_ned_m: np.ndarray, subject_ned_m: np.ndarray, ray_C: tuple[float, float]
) -> tuple[float, float]:
    """(vehicle yaw, gimbal pitch) in rad that put the subject on the image point whose
    camera ray is (a, b, 1) (OpenCV optical frame: a right, b down), with no roll.

    For yaw ψ and pitch θ (up positive) the camera's forward, right and down axes in NED
    are f = (cθcψ, cθsψ, −sθ), r = (−sψ, cψ, 0), d = (sθcψ, sθsψ, cθ), and the ray
    a r + b d + f has azimuth ψ + atan2(a, b sθ + cθ) and depression
    δ(θ) = atan2(b cθ − sθ, √((b sθ + cθ)² + a²)). θ solves δ(θ) = the subject's
    depression (Newton; closed form sθ = −sin δ √(1 + a²) when b = 0), then ψ follows.
    With a = b = 0 this is :func:`chasecam.planning.framing`.
    """
    d = np.asarray(subject_ned_m, float) - np.asarray(camera_ned_m, float)
    az = math.atan2(d[1], d[0])
    dep = math.atan2(d[2], math.hypot(d[0], d[1]))
    a, b = ray_C

    def depression(th: float) -> float:
        return math.atan2(
            b * math.cos(th) - math.sin(th), math.hypot(b * math.sin(th) + math.cos(th), a)
        )

    th = -math.asin(max(-1.0, min(1.0, math.sin(dep) * math.sqrt(1.0 + a * a)))) - math.atan(b)
    for _ in range(8):
        err = depression(th) - dep
        if abs(err) < 1e-10:
            break
        h = 1e-6
        slope = (depression(th + h) - depression(th - h)) / (2 * h)
        if abs(slope) < 1e-9:
            break
        th = max(-math.pi / 2, min(math.pi / 2, th - err / slope))
    yaw = math.remainder(az - math.atan2(a, b * math.sin(th) + math.cos(th)), 2 * math.pi)
    return yaw, th


class ImagePoint:
    """The desired image point's horizontal position, as a fraction of the image width.

    ``centre``: 0.5 always. ``thirds``: lead room in the direction of motion — a subject
    moving right across the image (its smoothed velocity along the camera's right axis,
    perpendicular to the line of sight) sits on the left third (1/3), moving left on the
    right third (2/3). The side changes only once that speed exceeds ``switch_m_s`` the
    other way (a subject walking straight away keeps its side), and the point moves
    between thirds in ``move_s`` (no jump of the camera). Until the subject has moved
    across at that speed once, the point stays at the centre.
    """

    def __init__(self, mode: str, switch_m_s: float, move_s: float) -> None:
        self.mode = mode
        self.switch_m_s = switch_m_s
        self.move_s = move_s
        self.u_frac = 0.5
        self.target = 0.5
        self._t: float | None = None

    def step(self, lateral_m_s: float, now_s: float) -> float:
        """The point at ``now_s`` given the subject's speed to the image's right (m/s)."""
        if self.mode != "thirds":
            return 0.5
        if math.isfinite(lateral_m_s):
            if lateral_m_s > self.switch_m_s:
                self.target = 1.0 / 3.0
            elif lateral_m_s < -self.switch_m_s:
                self.target = 2.0 / 3.0
        dt = 0.0 if self._t is None else max(0.0, now_s - self._t)
        self._t = now_s
        rate = math.inf if self.move_s <= 0.0 else (1.0 / 3.0) / self.move_s
        step = rate * dt if math.isfinite(rate) else 1.0
        self.u_frac += min(max(self.target - self.u_frac, -step), step)
        return self.u_frac


def lateral_speed_m_s(
    camera_ned_m: np.ndarray, subject_ned_m: np.ndarray, vel_ne_m_s: np.ndarray
) -> float:
    """The subject's horizontal speed to the right of the line of sight (m/s)."""
    d = np.asarray(subject_ned_m, float)[:2] - np.asarray(camera_ned_m, float)[:2]
    n = float(np.hypot(*d))
    if n < 1e-3:
        return 0.0
    right = np.array([-d[1], d[0]]) / n
    return float(np.asarray(vel_ne_m_s, float)[:2] @ right)
