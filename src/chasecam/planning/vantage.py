"""The thesis's vantage point (§4.2.2) and the camera angles that frame the subject.

Cone vantage: the nearest point, at the chase altitude, on a cone of elevation angle ε
rising from the subject. At height Δh above the subject the cone's radius is
r = Δh / tan ε, so the vantage is the subject's position plus r along the horizontal
direction from the subject to the vehicle (kept when the vehicle is right above it).
The subject position is led by ``lead_s`` of its velocity to make up for the vehicle's
response lag.

Over terrain (a ``ground_fn`` giving the ground height above home, up, m) the chase
altitude is a height above the ground *under the vantage*: the vantage's height
z(x) = g(x) + altitude_m depends on where it is, so the point is found by fixed-point
iteration x ← s + r(x)·u with r(x) = (z(x) − z_s)/tan ε, which contracts while the
ground's rise toward the vehicle is flatter than the cone (slope < ε); the radius is
capped at ``MAX_RADIUS_FACTOR`` × the flat radius for steeper ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.schema import param

GroundFn = Callable[[float, float], float]
SHOTS = ("cone", "behind", "ahead", "side", "orbit", "offset", "look")
ENDING_ACTIONS = ("hold", "rtl", "land")
MAX_RADIUS_FACTOR = 4.0
_ITERATIONS = 8


@dataclass(frozen=True)
class ChaseConfig:
    """How to film the subject."""

    altitude_m: float = param(
        12.0,
        unit="m",
        lo=2.0,
        hi=120.0,
        doc="Chase height above home (above the terrain under the vantage when the "
        "companion has a terrain map).",
    )
    elevation_deg: float = param(
        35.0, unit="deg", lo=5.0, hi=85.0, doc="Cone slope: camera elevation above the subject."
    )
    lead_s: float = param(
        0.6, unit="s", lo=0.0, hi=5.0, doc="Lead the subject by this much of its velocity."
    )
    setpoint_hz: float = param(10.0, unit="Hz", lo=1.0, hi=50.0, doc="Setpoint rate.")
    gimbal_rate_max_deg_s: float = param(
        45.0,
        unit="deg/s",
        lo=1.0,
        hi=1000.0,
        doc="Fastest the gimbal's pitch is slewed: frames taken during a fast slew are "
        "localised with a stale gimbal angle.",
    )
    search_yaw_rate_deg_s: float = param(
        25.0, unit="deg/s", lo=0.0, hi=180.0, doc="Yaw rate while searching for the subject."
    )
    search_pitch_deg: float = param(
        -40.0, unit="deg", lo=-90.0, hi=0.0, doc="Gimbal pitch while searching."
    )
    velocity_feedforward: bool = param(
        True,
        doc="Send the vantage's velocity with its position (ArduPilot's guided pos+vel "
        "target): the vehicle keeps pace with the subject instead of trailing it by the "
        "distance its position loop needs to run at the subject's speed (v²/2a or "
        "v/PSC_POSXY_P: 6 m at 5 m/s, 20 m at 12 m/s).",
    )
    lost_hold_s: float = param(
        3.0, unit="s", lo=0.0, hi=60.0, doc="Keep pointing at the prediction this long when lost."
    )
    lost_predict_s: float = param(
        2.0,
        unit="s",
        lo=0.0,
        hi=60.0,
        doc="For the first this-long of lost_hold_s, keep flying to the vantage of the "
        "subject's prediction (a subject that runs on is not left behind); then hold.",
    )
    search_predict_s: float = param(
        6.0,
        unit="s",
        lo=0.0,
        hi=60.0,
        doc="Searching after losing the subject (or after a NAV_HOLD that lost it): fly to "
        "the vantage of its last known position predicted on along its velocity for at "
        "most this long, looking there, for this plus lost_hold_s after it was last seen; "
        "then hold and sweep a sector about that prediction's bearing (±90°, widening to "
        "all round). 0: turn on the spot at once.",
    )
    subject_speed_max_m_s: float = param(
        30.0,
        unit="m/s",
        lo=0.1,
        hi=100.0,
        doc="Fastest the subject goes: a lost subject's prediction never runs faster "
        "(a track started from far away can carry a velocity several times too fast).",
    )
    chase_climb_frac: float = param(
        0.5,
        lo=0.0,
        hi=1.0,
        doc="During the climb after take-off, start chasing a confirmed subject once above "
        "this share of altitude_m (the rest of the climb is flown on the way); 1 waits "
        "for the climb to end.",
    )
    hold_on_nav_fault: bool = param(
        True,
        doc="Stop moving (hold, keep framing) while the vehicle's position is not "
        "trustworthy: EKF GPS_GLITCHING, no absolute position, or variance above nav_var_max.",
    )
    nav_var_max: float = param(
        0.8, lo=0.05, hi=10.0, doc="EKF position variance ratio above which it is not trusted."
    )
    nav_resume_s: float = param(
        2.0, unit="s", lo=0.0, hi=60.0, doc="Resume the chase after this long of a good EKF."
    )
    beacon_fresh_s: float = param(
        2.5,
        unit="s",
        lo=0.1,
        hi=30.0,
        doc="A subject track last updated by its beacon counts as seen for this long.",
    )
    # ---- shots (planning/shots.py)
    shot: str = param(
        "cone",
        choices=SHOTS,
        doc="Where to film from: cone (keep the current bearing on the cone), behind, "
        "ahead, side (along/across the subject's smoothed heading), orbit (circle it), "
        "offset (a fixed north/east offset), look (hover where the shot began, frame only).",
    )
    shot_distance_m: float = param(
        0.0,
        unit="m",
        lo=0.0,
        hi=500.0,
        doc="behind/ahead/side: horizontal distance from the subject; 0: the cone's radius "
        "at the chase altitude (the camera then looks down at elevation_deg).",
    )
    shot_side: str = param(
        "right",
        choices=("left", "right"),
        doc="side: film from the subject's left or right (of its heading).",
    )
    orbit_radius_m: float = param(
        0.0, unit="m", lo=0.0, hi=500.0, doc="orbit: horizontal radius; 0: the cone's radius."
    )
    orbit_rate_deg_s: float = param(
        10.0, unit="deg/s", lo=0.5, hi=90.0, doc="orbit: how fast the vantage goes round."
    )
    orbit_direction: str = param(
        "cw", choices=("cw", "ccw"), doc="orbit: clockwise or anticlockwise, seen from above."
    )
    offset_n_m: float = param(
        0.0, unit="m", lo=-500.0, hi=500.0, doc="offset: north of the subject (height: altitude_m)."
    )
    offset_e_m: float = param(
        0.0, unit="m", lo=-500.0, hi=500.0, doc="offset: east of the subject."
    )
    heading_tau_s: float = param(
        4.0,
        unit="s",
        lo=0.0,
        hi=30.0,
        doc="The subject's heading for behind/ahead/side is that of its velocity low-passed "
        "with this time constant (the vantage does not swing with each step).",
    )
    heading_min_speed_m_s: float = param(
        0.5,
        unit="m/s",
        lo=0.0,
        hi=20.0,
        doc="Below this smoothed speed the subject's heading is held (a stopped subject has none).",
    )
    shot_change_speed_m_s: float = param(
        3.0,
        unit="m/s",
        lo=0.2,
        hi=30.0,
        doc="When the shot changes (or the chase starts), the vantage moves round and toward "
        "the subject at most this fast relative to it: no jump.",
    )
    join_speed_m_s: float = param(
        10.0,
        unit="m/s",
        lo=0.5,
        hi=50.0,
        doc="No setpoint step: each target moves at most this fast beyond its own motion "
        "from the last one (following after a hold, a search or a restart; a new track's "
        "first swings), and a fleet peer's push is let go as fast; ArduPilot's WPNAV_SPEED "
        "default (planning/join.py).",
    )
    shot_lead_s: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=5.0,
        doc="Shots other than cone: place the vantage about the subject predicted this far "
        "ahead (the vehicle's lag on a curve); the cone uses lead_s.",
    )
    shot_trim_s: float = param(
        4.0,
        unit="s",
        lo=0.0,
        hi=60.0,
        doc="Shots other than cone and look: the vehicle's measured distance from the "
        "subject (both estimates) is brought to the shot's by integrating its error with "
        "this time constant (a vehicle on a curve runs wide of its target); 0: off.",
    )
    # ---- framing (control/pointing.py)
    framing: str = param(
        "centre",
        choices=("centre", "thirds"),
        doc="Where the subject sits in the image: the centre, or on a vertical third with "
        "lead room on the side it is moving toward.",
    )
    thirds_switch_m_s: float = param(
        0.4,
        unit="m/s",
        lo=0.0,
        hi=20.0,
        doc="thirds: the subject changes third once it moves across the image this fast the "
        "other way (hysteresis: a subject walking straight away keeps its side).",
    )
    thirds_move_s: float = param(
        2.0,
        unit="s",
        lo=0.0,
        hi=30.0,
        doc="thirds: the desired image point takes this long to move from one third to the other.",
    )
    # ---- endings (control/endings.py)
    lost_action: str = param(
        "hold",
        choices=ENDING_ACTIONS,
        doc="What to do once the subject has been lost for lost_action_s: hold (stop "
        "searching, hover, resume if it is seen again), rtl or land (mode changes: only "
        "with consent.mode_changes, else hold and say why).",
    )
    lost_action_s: float = param(
        120.0,
        unit="s",
        lo=0.0,
        hi=3600.0,
        doc="Time after the subject was last seen before lost_action; 0: search for ever.",
    )
    battery_action: str = param(
        "rtl",
        choices=ENDING_ACTIONS,
        doc="How the chase ends on a low battery: hold, rtl or land (rtl/land only with "
        "consent.mode_changes, else hold and say why).",
    )
    battery_end_pct: float = param(
        25.0,
        unit="%",
        lo=0.0,
        hi=100.0,
        doc="End the chase when the flight controller reports this much battery remaining "
        "or less (SYS_STATUS / BATTERY_STATUS); 0: off.",
    )
    battery_end_volt: float = param(
        0.0,
        unit="V",
        lo=0.0,
        hi=100.0,
        doc="End the chase below this battery voltage; set it above the flight controller's "
        "BATT_LOW_VOLT (e.g. 10.8 V for a 3S pack at 10.5 V) so chasecam ends first; 0: off.",
    )
    battery_end_s: float = param(
        3.0,
        unit="s",
        lo=0.0,
        hi=120.0,
        doc="The battery must read low this long before the chase ends (sag under load).",
    )
    feedforward_share: float = param(
        0.3,
        lo=0.0,
        hi=1.0,
        doc="Share of the vantage's horizontal velocity sent as feed-forward (at least; "
        "more where the lead would leave the shaper's linear section); the rest is sent as "
        "a position lead (planning/horizon.py). A companion that dies leaves the vehicle "
        "flying on at this share of the subject's speed until GUID_TIMEOUT.",
    )
    fc_jerk_xy_m_s3: float = param(
        5.0, unit="m/s^3", lo=0.5, hi=50.0, doc="The flight controller's PSC_JERK_XY."
    )
    fc_accel_xy_m_s2: float = param(
        2.5, unit="m/s^2", lo=0.5, hi=20.0, doc="The flight controller's WPNAV_ACCEL (in m/s²)."
    )


def cone_vantage(
    subject_ned_m: NDArray[np.float64],
    vehicle_ned_m: NDArray[np.float64],
    cfg: ChaseConfig,
    ground_fn: GroundFn | None = None,
) -> NDArray[np.float64]:
    """Nearest point at the chase altitude on the cone above ``subject_ned_m``.

    ``ground_fn(n, e)`` (ground height above home, up, m) makes the altitude a height
    above the ground under the vantage (see the module docstring).
    """
    tan_e = math.tan(math.radians(cfg.elevation_deg))
    s_xy = np.asarray(subject_ned_m[:2], float)
    s_up = -float(subject_ned_m[2])  # subject z is negative above home
    d = np.asarray(vehicle_ned_m[:2], float) - s_xy
    n = float(np.hypot(*d))
    u = d / n if n > 1e-3 else np.array([-1.0, 0.0])
    if ground_fn is None:
        r = max(0.0, cfg.altitude_m - s_up) / tan_e
        xy = s_xy + r * u
        return np.array([xy[0], xy[1], -cfg.altitude_m])
    g0 = float(ground_fn(s_xy[0], s_xy[1]))
    r_cap = MAX_RADIUS_FACTOR * max(cfg.altitude_m + g0 - s_up, cfg.altitude_m) / tan_e
    xy, up = s_xy, g0 + cfg.altitude_m
    for _ in range(_ITERATIONS):
        r = min(max(0.0, up - s_up) / tan_e, r_cap)
        xy = s_xy + r * u
        up = float(ground_fn(xy[0], xy[1])) + cfg.altitude_m
    return np.array([xy[0], xy[1], -up])


def predict_on_ground(
    subject_ned_m: NDArray[np.float64],
    subject_vel_ned_m_s: NDArray[np.float64],
    dt_s: float,
    ground_fn: GroundFn | None = None,
) -> NDArray[np.float64]:
    """Where a subject on the ground will be ``dt_s`` seconds on (NED, m).

    The horizontal position runs on along the horizontal velocity; the height follows
    the ground (``ground_fn``: terrain height above home, up, m; flat without one), so
    the tracked point keeps its height above the ground. A track's vertical velocity is
    not extrapolated: seen from far at a grazing angle it can be wrong by tens of m/s,
    and a person, a bike or a skier goes up and down only with the ground.
    """
    p = np.asarray(subject_ned_m, float)
    v = np.asarray(subject_vel_ned_m_s, float)
    out = p.copy()
    out[:2] = p[:2] + v[:2] * dt_s
    if ground_fn is not None:
        rise = float(ground_fn(out[0], out[1])) - float(ground_fn(p[0], p[1]))
        if math.isfinite(rise):
            out[2] = p[2] - rise
    return out


def vantage_velocity(
    subject_ned_m: NDArray[np.float64],
    subject_vel_ned_m_s: NDArray[np.float64],
    vehicle_ned_m: NDArray[np.float64],
    cfg: ChaseConfig,
    ground_fn: GroundFn | None = None,
    dt_s: float = 0.5,
) -> NDArray[np.float64]:
    """How fast the cone vantage moves when the subject moves at ``subject_vel_ned_m_s``.

    Horizontally it is the subject's horizontal velocity (the vantage keeps its offset
    from the subject); vertically it is the rate of the vantage's own height, which over
    terrain follows the ground under the vantage, not under the subject. A finite
    difference over ``dt_s`` (s) of :func:`cone_vantage`, the subject moved by
    :func:`predict_on_ground` and the vehicle by the same horizontal step (so the
    direction from the subject is kept), gives both.
    """
    p = np.asarray(subject_ned_m, float)
    v = np.asarray(subject_vel_ned_m_s, float)
    veh = np.asarray(vehicle_ned_m, float)
    a = cone_vantage(p, veh, cfg, ground_fn)
    step = np.array([v[0] * dt_s, v[1] * dt_s, 0.0])
    b = cone_vantage(predict_on_ground(p, v, dt_s, ground_fn), veh + step, cfg, ground_fn)
    return (b - a) / dt_s


def framing(
    camera_ned_m: NDArray[np.float64], subject_ned_m: NDArray[np.float64]
) -> tuple[float, float]:
    """(yaw, gimbal pitch) in rad that put the subject at the image centre from the camera."""
    d = np.asarray(subject_ned_m, float) - np.asarray(camera_ned_m, float)
    yaw = math.atan2(d[1], d[0])
    pitch = -math.atan2(d[2], math.hypot(d[0], d[1]))
    return yaw, pitch
