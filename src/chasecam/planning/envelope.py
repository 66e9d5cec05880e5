"""The safety envelope (DESIGN §6): every setpoint passes through here.

Horizontally the allowed region is the circle ``fence_radius_m`` about home, an optional
inclusion polygon, and no exclusion zone (circles and polygons), each with the margin
(``planning.geofence``); with ``fc_fence: adopt`` the flight controller's own fence (read
over MAVLink, ``link/fence.py``) is added. Vertically it is the altitude band. With
``fc_fence`` ``check`` or ``adopt`` the envelope is not ready to fly until the flight
controller's fence has been read and the companion's allowed region found to lie inside
it (:meth:`Envelope.not_ready` says why not; the supervisor refuses to engage).

:meth:`Envelope.plan` makes a setpoint from the planner's wish, in this order: keep
``subject_distance_min_m`` from the subject; clamp into the fence and the band; if the
straight path from the vehicle is blocked by a zone or the fence, fly the next corner of
the shortest detour instead; raise the target where the straight path would pass closer
than ``alt_min_m`` to the terrain; limit the setpoint stream's speed and acceleration
(``planning.limits``); check the result once more (else fall back to the checked target);
send the velocity feed-forward only with an unchanged target whose projection ahead is
clear too. A non-finite wish gives ``None`` (the caller holds instead).

The altitude band is measured from home (``alt_reference: home``, the default) or from
the terrain under the setpoint (``terrain``: the companion's terrain map, so a chase
down a ski slope may go far below home but never closer than ``alt_min_m`` to the
snow). With a terrain map and the home reference the setpoint is, in addition, kept
``alt_min_m`` above the terrain; where that floor is above ``alt_max_m`` (a hill higher
than the band) the floor wins: clearance from the ground before the ceiling. Setpoints
stay relative-altitude to home on the wire.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs.fence import FcFence
from chasecam.planning.fence_shapes import config_shapes, fc_shapes
from chasecam.planning.geofence import Geofence
from chasecam.planning.limits import Limits, SetpointLimiter
from chasecam.schema import ConfigError, param

Array = NDArray[np.float64]
# How far ahead a velocity feed-forward is projected: the vehicle's position loop
# (PSC_POSXY_P ≈ 1/s) lets it run on about v × 1 s past a target that stops.
FEEDFORWARD_LOOKAHEAD_S = 2.0
TERRAIN_STEP_M = 2.0  # the straight path is checked against the terrain this often
TERRAIN_SAMPLES_MAX = 60


@dataclass(frozen=True)
class ZoneConfig:
    """An exclusion zone: a circle or a polygon the vehicle must stay out of."""

    kind: str = param("circle", choices=("circle", "polygon"), doc="Circle or polygon.")
    frame: str = param(
        "ned",
        choices=("ned", "latlon"),
        doc="ned: centre/vertices are [north, east] metres from home; latlon: [lat, lon] "
        "degrees (WGS84).",
    )
    centre: tuple[float, float] = param((0.0, 0.0), doc="Circle centre (see frame).")
    radius_m: float = param(10.0, unit="m", lo=0.5, hi=100000.0, doc="Circle radius.")
    vertices: list[tuple[float, float]] = param(
        default_factory=list, doc="Polygon vertices (see frame), at least 3, not closed."
    )

    def __post_init__(self) -> None:
        if self.kind == "polygon" and len(self.vertices) < 3:
            raise ConfigError(
                f"vertices: a polygon zone needs at least 3, got {len(self.vertices)}"
            )
        pts = self.vertices if self.kind == "polygon" else [self.centre]
        if self.frame == "latlon" and any(abs(a) > 90 or abs(b) > 180 for a, b in pts):
            raise ConfigError("vertices/centre: latlon values must be [lat ±90, lon ±180] degrees")


@dataclass(frozen=True)
class EnvelopeConfig:
    """Geofence, exclusion zones, altitude band and setpoint limits."""

    fence_radius_m: float = param(
        300.0, unit="m", lo=10.0, hi=100000.0, doc="Circular fence about home."
    )
    fence_margin_m: float = param(
        5.0,
        unit="m",
        lo=0.0,
        hi=1000.0,
        doc="Stay this far inside the fence and the polygon, and outside every zone.",
    )
    alt_min_m: float = param(4.0, unit="m", lo=0.5, hi=1000.0, doc="Lowest setpoint above home.")
    alt_max_m: float = param(
        100.0, unit="m", lo=1.0, hi=10000.0, doc="Highest setpoint above home."
    )
    alt_reference: str = param(
        "home",
        choices=("home", "terrain"),
        doc="alt_min_m/alt_max_m are heights above home, or above the terrain under the "
        "setpoint (needs the companion's terrain map).",
    )
    polygon: list[tuple[float, float]] = param(
        default_factory=list,
        doc="Inclusion polygon (empty: none): vertices in polygon_frame, at least 3.",
    )
    polygon_frame: str = param(
        "ned",
        choices=("ned", "latlon"),
        doc="ned: polygon vertices are [north, east] m from home; latlon: [lat, lon] deg.",
    )
    exclusions: list[ZoneConfig] = param(
        default_factory=list, doc="Exclusion zones (circles, polygons) to stay out of."
    )
    fc_fence: str = param(
        "check",
        choices=("ignore", "check", "adopt"),
        doc="The flight controller's fence (FENCE_* and its fence items, read over "
        "MAVLink): ignore it; check that the companion's fence lies inside it before "
        "engaging; or adopt it (add its polygons, circles and altitude limits, with the "
        "larger margin) and check.",
    )
    speed_max_h_m_s: float = param(
        0.0,
        unit="m/s",
        lo=0.0,
        hi=100.0,
        doc="Fastest the setpoints move horizontally; 0: no limit of the companion's (the "
        "flight controller's WPNAV_SPEED still holds).",
    )
    speed_max_up_m_s: float = param(
        0.0, unit="m/s", lo=0.0, hi=50.0, doc="Fastest the setpoints climb; 0: no limit."
    )
    speed_max_down_m_s: float = param(
        0.0, unit="m/s", lo=0.0, hi=50.0, doc="Fastest the setpoints descend; 0: no limit."
    )
    accel_max_h_m_s2: float = param(
        0.0,
        unit="m/s²",
        lo=0.0,
        hi=100.0,
        doc="Largest horizontal change of the setpoints' velocity per second; 0: no limit.",
    )
    accel_max_v_m_s2: float = param(
        0.0,
        unit="m/s²",
        lo=0.0,
        hi=100.0,
        doc="Largest vertical change of the setpoints' velocity per second; 0: no limit.",
    )
    subject_distance_min_m: float = param(
        4.0,
        unit="m",
        lo=0.0,
        hi=100.0,
        doc="No setpoint closer than this (3-D) to the subject's estimate.",
    )
    detour_clearance_m: float = param(
        1.5,
        unit="m",
        lo=0.1,
        hi=50.0,
        doc="Detour corners lie this much outside a zone's margin, so the vehicle sees "
        "the next leg before it reaches the corner.",
    )

    def __post_init__(self) -> None:
        if self.polygon and len(self.polygon) < 3:
            raise ConfigError(f"polygon: needs at least 3 vertices, got {len(self.polygon)}")


@dataclass(frozen=True)
class Planned:
    """A setpoint from :meth:`Envelope.plan`: position, feed-forward, what changed it."""

    pos_ned_m: Array
    vel_ned_m_s: Array | None
    notes: tuple[str, ...] = field(default_factory=tuple)


class Envelope:
    """Clamps, checks and limits setpoints (see the module docstring).

    Parameters
    ----------
    cfg : EnvelopeConfig
    ground_fn : callable, optional
        Terrain height above home (up, m) at (north, east); needed by ``terrain``.
    """

    def __init__(
        self, cfg: EnvelopeConfig, ground_fn: Callable[[float, float], float] | None = None
    ) -> None:
        if cfg.alt_reference == "terrain" and ground_fn is None:
            raise ValueError(
                "envelope: alt_reference terrain needs a terrain map (companion.terrain_file)"
            )
        self.ground_fn = ground_fn
        if cfg.alt_min_m >= cfg.alt_max_m:
            raise ValueError("envelope: alt_min_m must be below alt_max_m")
        if cfg.fence_margin_m >= cfg.fence_radius_m:
            raise ValueError("envelope: fence_margin_m must be smaller than fence_radius_m")
        self.cfg = cfg
        self.home: tuple[float, float, float] | None = None
        self.fc: FcFence | None = None
        # whether an FcFence will come (the companion reads it when fc_fence is not
        # ignore); without a reader nothing waits for one
        self.fc_expected = False
        self._fc_why = ""
        self.alt_lo_m, self.alt_hi_m = cfg.alt_min_m, cfg.alt_max_m
        self.limiter = SetpointLimiter(
            Limits(
                cfg.speed_max_h_m_s,
                cfg.speed_max_up_m_s,
                cfg.speed_max_down_m_s,
                cfg.accel_max_h_m_s2,
                cfg.accel_max_v_m_s2,
            )
        )
        self.detours = 0  # setpoints replaced by a detour corner
        self._build()

    # ------------------------------------------------------------ geometry
    def _build(self) -> None:
        shapes, self._missing = config_shapes(self.cfg, self.home)
        margin = self.cfg.fence_margin_m
        fc = self.fc
        if fc is not None and not fc.error and self.cfg.fc_fence == "adopt" and fc.enabled:
            if self.home is not None:
                shapes += fc_shapes(fc, self.home)
            margin = max(margin, fc.params.get("FENCE_MARGIN", 0.0))
            bits = fc.type_bits
            if bits & 1:
                self.alt_hi_m = min(self.cfg.alt_max_m, fc.params["FENCE_ALT_MAX"] - margin)
            if bits & 8:
                self.alt_lo_m = max(self.cfg.alt_min_m, fc.params["FENCE_ALT_MIN"] + margin)
        try:
            self.fence = Geofence(shapes, margin, self.cfg.detour_clearance_m)
        except ValueError as exc:
            raise ConfigError(f"envelope: {exc}") from exc

    def set_home(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        """Home is known: place the lat/lon items (once)."""
        if self.home is not None:
            return
        self.home = (float(lat_deg), float(lon_deg), float(alt_amsl_m))
        if self._missing or self.fc is not None:
            self._rebuild()

    def set_fc_fence(self, fc: FcFence) -> None:
        """The flight controller's fence has been read (or failed to be)."""
        self.fc = fc
        if self.home is not None:
            self._rebuild()

    def _rebuild(self) -> None:
        """Build with the FC's fence and check it; a fence of theirs that cannot be used
        (a malformed polygon, no room left) refuses the chase and keeps our own fence."""
        try:
            self._build()
            self._check_fc()
        except ValueError as exc:
            fc = self.fc
            self.fc = None
            self._build()
            self.fc = fc
            self._fc_why = f"the flight controller's fence cannot be used: {exc}"

    def _check_fc(self) -> None:
        fc = self.fc
        if fc is None or self.home is None:
            return
        if fc.error:
            self._fc_why = f"could not read the flight controller's fence: {fc.error}"
            return
        if not fc.enabled:
            self._fc_why = ""
            return
        theirs = Geofence(fc_shapes(fc, self.home), 0.0)
        why = theirs.contains_region_of(self.fence)
        if not why:
            for s in theirs.shapes:  # a zone of theirs inside our region
                if s.inclusion:
                    continue
                pts = [s.centre_ne_m] if s.centre_ne_m is not None else list(s.vertices_ne_m)
                if any(self.fence.allowed(np.asarray(p)) for p in pts):
                    why = "one of its exclusion zones lies inside the companion's fence"
                    break
        if not why and fc.type_bits & 1 and self.cfg.alt_reference == "home":
            if self.alt_hi_m > fc.params.get("FENCE_ALT_MAX", math.inf):
                why = (
                    f"alt_max_m {self.alt_hi_m:g} m is above its FENCE_ALT_MAX "
                    f"{fc.params['FENCE_ALT_MAX']:g} m"
                )
        self._fc_why = (
            f"the companion's fence is not inside the flight controller's: {why}; set "
            "envelope.fc_fence: adopt, or shrink envelope.*"
            if why
            else ""
        )

    def not_ready(self) -> str:
        """'' when the envelope can be flown; else why not (the supervisor will not engage)."""
        if self._missing and self.home is None:
            return "envelope: waiting for the home position to place the lat/lon fence"
        if self.cfg.fc_fence == "ignore" or not self.fc_expected:
            return ""
        if self.fc is None:
            return "envelope: reading the flight controller's fence"
        if self.home is None:
            return "envelope: waiting for the home position to place the flight controller's fence"
        return self._fc_why

    # ---------------------------------------------------------- point tests
    def clamp(self, pos_ned_m: Array) -> Array | None:
        """The nearest allowed position to ``pos_ned_m``, or None when it is not finite."""
        p = np.asarray(pos_ned_m, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return None
        out = p.copy()
        out[:2] = self.fence.clamp(p[:2])
        lo, hi = self.band_up_m(out[0], out[1])
        out[2] = -max(min(max(-p[2], lo), hi), lo)
        return out

    def band_up_m(self, n_m: float, e_m: float) -> tuple[float, float]:
        """Lowest and highest allowed setpoint at (n, e), m up from home."""
        c = self.cfg
        lo_c, hi_c = self.alt_lo_m, self.alt_hi_m
        if self.ground_fn is None:
            return lo_c, hi_c
        g = float(self.ground_fn(n_m, e_m))
        if not math.isfinite(g):
            g = 0.0
        if c.alt_reference == "terrain":
            return g + lo_c, g + hi_c
        return max(lo_c, g + lo_c), hi_c

    def contains(self, pos_ned_m: Array) -> bool:
        """Whether ``pos_ned_m`` is inside the envelope (with a 1 cm tolerance)."""
        p = np.asarray(pos_ned_m, dtype=float)
        if not (p.shape == (3,) and np.all(np.isfinite(p))):
            return False
        lo, hi = self.band_up_m(p[0], p[1])
        return self.fence.allowed(p[:2]) and lo - 0.01 <= -p[2] <= max(hi, lo) + 0.01

    def path_clear(self, a_ned_m: Array, b_ned_m: Array) -> bool:
        """Whether the straight path a → b stays inside the envelope: the fence and zones
        all along, and the altitude band (above the terrain) at every sample."""
        a = np.asarray(a_ned_m, float)
        b = np.asarray(b_ned_m, float)
        if not (self.contains(b) and self.fence.segment_clear(a[:2], b[:2])):
            return False
        return self._terrain_floor_ok(a, b)

    # ---------------------------------------------------------------- plan
    def feedforward(
        self,
        wished_ned_m: Array,
        safe_ned_m: Array,
        vel_ned_m_s: Array | None,
        lookahead_s: float = FEEDFORWARD_LOOKAHEAD_S,
    ) -> Array | None:
        """The velocity to send with the position ``safe_ned_m`` (``clamp(wished_ned_m)``).

        None when there is none, when it is not finite, when the position was changed (at
        the fence, a zone or the altitude band the vehicle must stop at the position, not
        run on past it), or when the path projected ``lookahead_s`` ahead along it leaves
        the envelope: velocity setpoints are projected ahead and checked too (DESIGN §6).
        """
        if vel_ned_m_s is None:
            return None
        v = np.asarray(vel_ned_m_s, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            return None
        if not np.allclose(safe_ned_m, wished_ned_m, atol=0.01):
            return None
        v = self.limiter.clip_velocity(v)
        safe = np.asarray(safe_ned_m, dtype=float)
        if not self.path_clear(safe, safe + lookahead_s * v):
            return None
        return v

    def plan(
        self,
        wish_ned_m: Array,
        vel_ned_m_s: Array | None,
        vehicle_ned_m: Array,
        now_s: float,
        vehicle_vel_ned_m_s: Array | None = None,
        subject_ned_m: Array | None = None,
    ) -> Planned | None:
        """The setpoint to send for the planner's wish (module docstring); None when the
        wish is not finite."""
        wish = np.asarray(wish_ned_m, dtype=float)
        if wish.shape != (3,) or not np.all(np.isfinite(wish)):
            return None
        veh = np.asarray(vehicle_ned_m, dtype=float)
        notes: list[str] = []
        p = wish
        if subject_ned_m is not None and self.cfg.subject_distance_min_m > 0:
            p = self._keep_away(p, np.asarray(subject_ned_m, float), veh, notes)
        safe = self.clamp(p)
        assert safe is not None
        if not np.allclose(safe, p, atol=0.01):
            notes.append("clamped")
        if not np.all(np.isfinite(veh)):
            return Planned(safe, None, (*notes, "no vehicle position"))
        target = self._detour(veh, safe, notes)
        target = self._terrain_lift(veh, target, notes)
        out, limited = self.limiter.step(target, now_s, veh, vehicle_vel_ned_m_s, vel_ned_m_s)
        if limited:
            notes.append("rate-limited")
            if not self.path_clear(veh, out):
                out = target
                self.limiter.override(out)
                notes.append("limit overridden by the fence")
        vel = None
        if np.allclose(target, wish, atol=0.01):
            # an unchanged wish keeps its velocity (within the limits) even when the
            # position was rate-limited; the path ahead is checked from what is sent
            vel = self.feedforward(out, out, vel_ned_m_s)
        return Planned(out, vel, tuple(notes))

    def _keep_away(self, p: Array, subj: Array, veh: Array, notes: list[str]) -> Array:
        """Push ``p`` horizontally out to ``subject_distance_min_m`` (3-D) from the subject."""
        dmin = self.cfg.subject_distance_min_m
        if not np.all(np.isfinite(subj)) or subj.shape != (3,):
            return p
        d = p - subj
        if float(np.linalg.norm(d)) >= dmin:
            return p
        dz = abs(float(d[2]))
        h = math.sqrt(max(dmin * dmin - dz * dz, 0.0)) + 0.01
        away = d[:2] if float(np.hypot(*d[:2])) > 1e-6 else (veh[:2] - subj[:2])
        n = float(np.hypot(*away))
        if n < 1e-6 or not math.isfinite(n):
            away, n = np.array([1.0, 0.0]), 1.0
        out = p.copy()
        out[:2] = subj[:2] + away / n * h
        notes.append("kept away from the subject")
        return out

    def _detour(self, veh: Array, safe: Array, notes: list[str]) -> Array:
        """``safe``, or the next corner of the shortest allowed path to it."""
        f = self.fence
        start = veh[:2] if f.allowed(veh[:2]) else f.clamp(veh[:2])
        path = f.path(start, safe[:2])
        if path is None:
            notes.append("target unreachable: holding")
            hold = self.clamp(np.array([start[0], start[1], veh[2]]))
            assert hold is not None
            return hold
        if len(path) == 1:
            return safe
        self.detours += 1
        notes.append("detour")
        corner = np.array([path[0][0], path[0][1], safe[2]])
        out = self.clamp(corner)
        assert out is not None
        return out

    def _terrain_floor_ok(self, a: Array, b: Array) -> bool:
        if self.ground_fn is None:
            return True  # a constant band: both ends inside, all inside
        f, lo = self._floor_samples(a, b)
        up = -a[2] + f * (-b[2] + a[2])
        return bool(np.all(up >= lo - 0.01))

    def _floor_samples(self, a: Array, b: Array) -> tuple[Array, Array]:
        length = float(np.hypot(*(b[:2] - a[:2])))
        k = min(TERRAIN_SAMPLES_MAX, max(2, int(length / TERRAIN_STEP_M) + 1))
        f = np.linspace(0.0, 1.0, k)
        pts = a[None, :2] + f[:, None] * (b[:2] - a[:2])[None]
        lo = np.array([self.band_up_m(float(n), float(e))[0] for n, e in pts])
        return f, lo

    def _terrain_lift(self, veh: Array, target: Array, notes: list[str]) -> Array:
        """Raise ``target`` until the straight path to it clears the terrain floor; climb
        in place first when the vehicle itself is below it."""
        if self.ground_fn is None or self._terrain_floor_ok(veh, target):
            return target
        f, lo = self._floor_samples(veh, target)
        up_v = -float(veh[2])
        if up_v < lo[0] - 0.01:
            notes.append("below the terrain floor: climbing first")
            out = np.array([veh[0], veh[1], -min(float(lo[0]) + 0.5, self.band_up_m(*veh[:2])[1])])
            return out
        need = max(up_v + (lo_s - up_v) / fs for fs, lo_s in zip(f[1:], lo[1:], strict=True))
        hi = self.band_up_m(float(target[0]), float(target[1]))[1]
        out = target.copy()
        out[2] = -min(max(-float(target[2]), need + 0.01), max(hi, need + 0.01))
        notes.append("raised over the terrain")
        return out
