"""What the world process knows of the vehicle: only what its MAVLink telemetry says.

:class:`VehicleWatch` is the pure core: it is fed decoded messages with their arrival
time (wall clock, s) and keeps

- the vehicle's **clock** (:class:`VehicleClock`): its boot time from ``time_boot_ms``,
  extrapolated between messages at the rate it is seen to run (so actors move on the
  vehicle's clock at any ``--speedup``); world time is boot time minus that of the first
  sample;
- the **origin** of the world: HOME_POSITION if it comes, else (after
  :data:`HOME_WAIT_S`) the first position at home's altitude (GLOBAL_POSITION_INT
  ``alt − relative_alt``);
- the **true pose**: attitude from SIM_STATE or SIMSTATE (the simulator's truth, as
  ArduPilot's SITL sends them), else ATTITUDE; position from SIM_STATE, else SIMSTATE's
  latitude/longitude with GLOBAL_POSITION_INT's altitude, else GLOBAL_POSITION_INT;
  velocity from SIM_STATE, else GLOBAL_POSITION_INT;
- the **gimbal**: GIMBAL_DEVICE_ATTITUDE_STATUS (quaternion; roll and pitch earth-frame,
  yaw in the vehicle frame with flag 32, earth frame with flag 64 or the legacy YAW_LOCK
  16) or MOUNT_STATUS (cdeg, yaw body-frame); none for :data:`GIMBAL_STALE_S` → the
  scenario's fixed mount;
- the **guided targets** the vehicle reports (POSITION_TARGET_GLOBAL_INT /
  POSITION_TARGET_LOCAL_NED), each new one as a :class:`SetpointReceived`, once it is
  off the ground (on the ground the reported target is its own hold, at ground level).

Hostile telemetry is dropped field group by field group and counted in ``rejected``:
non-finite or out-of-range angles, latitudes, altitudes and speeds, (0, 0) positions (no
fix), a boot time that goes backwards or leaps ahead. A vehicle whose clock restarts
(a reboot) is followed after :data:`CLOCK_RESYNC_N` consistent stamps, world time going on.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pymap3d
from numpy.typing import NDArray

from chasecam.geometry import R_from_quat, euler_from_R_NB, wrap_pi
from chasecam.msgs.truth import SetpointReceived
from chasecam.sim.camera_mount import GimbalAngles

HOME_WAIT_S = 3.0  # wall s after the first position before its place becomes the origin
TRUE_SOURCE_STALE_S = 1.0  # wall s: SIMSTATE/SIM_STATE quieter than this → use estimates
GIMBAL_STALE_S = 3.0  # wall s without gimbal reports → the fixed mount
MAX_EXTRAPOLATE_WALL_S = 0.5  # the clock stops this long after the last stamp
MAX_POSE_EXTRAPOLATE_S = 0.3  # vehicle s a pose is extrapolated past its last sample
CLOCK_RESYNC_N = 50  # consistent out-of-line stamps that mean the vehicle rebooted
RATE_WINDOW_S = 0.25  # wall s over which the vehicle clock's rate is measured
MAX_SPEED_M_S = 300.0
ALT_RANGE_M = (-1000.0, 20000.0)
LANDED_BELOW_M = 1.0  # reported targets are recorded only above this height above home


@dataclass(frozen=True)
class Pose:
    """The vehicle at one instant of world time: NED about the origin, rad."""

    t_s: float
    pos_ned_m: NDArray[np.float64]
    vel_ned_m_s: NDArray[np.float64]
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    gimbal: GimbalAngles | None
    true_source: bool  # attitude and position from SIMSTATE / SIM_STATE


class VehicleClock:
    """The vehicle's boot clock seen from the wall clock.

    ``stamp(boot_s, wall_s)`` takes a ``time_boot_ms`` (as s) and its arrival time;
    ``world_s(wall_s)`` is the world time then: the last stamp, advanced at the observed
    rate for at most :data:`MAX_EXTRAPOLATE_WALL_S`, never going backwards.
    """

    def __init__(self) -> None:
        self.boot0_s: float | None = None
        self.offset_s = 0.0  # world time carried over a reboot
        self.rate = 1.0
        self._anchor: tuple[float, float] | None = None  # (boot s, wall s)
        self._ref: tuple[float, float] | None = None
        self._odd: list[tuple[float, float]] = []
        self._last_world_s = 0.0

    def stamp(self, boot_s: float, wall_s: float) -> bool:
        """Take one stamp; False (ignored) if it is out of line with the clock."""
        if not (math.isfinite(boot_s) and 0.0 <= boot_s < 4.3e6):
            return False
        if self._anchor is None:
            self.boot0_s = boot_s
            self._anchor = self._ref = (boot_s, wall_s)
            return True
        b0, w0 = self._anchor
        predicted = b0 + (wall_s - w0) * self.rate
        if boot_s < b0 - 1e-3 or boot_s > predicted + 2.0 + 2.0 * self.rate:
            self._odd.append((boot_s, wall_s))
            if len(self._odd) >= CLOCK_RESYNC_N and self._consistent():
                # the vehicle restarted its clock: follow it, world time going on
                self.offset_s = self.world_s(wall_s)
                self.boot0_s = self._odd[0][0]
                self._anchor = self._ref = self._odd[-1]
                self._last_world_s = self.offset_s
                self._odd.clear()
                return True
            return False
        self._odd.clear()
        self._anchor = (max(boot_s, b0), wall_s)
        rb, rw = self._ref if self._ref is not None else self._anchor
        if wall_s - rw >= RATE_WINDOW_S:
            if boot_s > rb:
                self.rate = min(max((boot_s - rb) / (wall_s - rw), 0.01), 1000.0)
            self._ref = (boot_s, wall_s)
        return True

    def _consistent(self) -> bool:
        b = [s for s, _ in self._odd]
        return all(b2 >= b1 for b1, b2 in zip(b, b[1:], strict=False)) and b[-1] - b[0] < 120.0

    def boot_to_world(self, boot_s: float) -> float:
        """World time (s) of a boot time."""
        assert self.boot0_s is not None
        return boot_s - self.boot0_s + self.offset_s

    def world_s(self, wall_s: float) -> float | None:
        """World time now (s), None before the first stamp."""
        if self._anchor is None or self.boot0_s is None:
            return None
        b0, w0 = self._anchor
        dt = min(max(wall_s - w0, 0.0), MAX_EXTRAPOLATE_WALL_S)
        t = self.boot_to_world(b0 + dt * self.rate)
        self._last_world_s = max(self._last_world_s, t)
        return self._last_world_s


@dataclass
class _Track:
    """Last two samples of one quantity: (world s, value) each."""

    samples: list[tuple[float, Any]] = field(default_factory=list)
    wall_s: float = -math.inf

    def add(self, t_s: float, value: Any, wall_s: float) -> None:
        if self.samples and t_s < self.samples[-1][0]:
            return
        if self.samples and t_s == self.samples[-1][0]:
            self.samples[-1] = (t_s, value)
        else:
            self.samples = [*self.samples[-1:], (t_s, value)]
        self.wall_s = wall_s


def _finite(*xs: float) -> bool:
    return all(math.isfinite(float(x)) for x in xs)


def _lat_lon_ok(lat: float, lon: float) -> bool:
    return _finite(lat, lon) and abs(lat) <= 90.0 and abs(lon) <= 180.0 and (lat, lon) != (0.0, 0.0)


def _alt_ok(alt: float) -> bool:
    return _finite(alt) and ALT_RANGE_M[0] <= alt <= ALT_RANGE_M[1]


def _att_ok(roll: float, pitch: float, yaw: float) -> bool:
    return (
        _finite(roll, pitch, yaw)
        and abs(roll) <= math.pi + 1e-3
        and abs(pitch) <= math.pi / 2 + 1e-3
        and abs(yaw) <= 2 * math.pi + 1e-3
    )


def _vel_ok(v: NDArray[np.float64]) -> bool:
    return bool(np.all(np.isfinite(v)) and float(np.linalg.norm(v)) < MAX_SPEED_M_S)


class VehicleWatch:
    """Pose, clock, origin, gimbal and reported targets of one vehicle (see module doc)."""

    def __init__(self) -> None:
        self.clock = VehicleClock()
        self.sysid: int | None = None
        self.origin: tuple[float, float, float] | None = None  # lat, lon deg, alt AMSL m
        self.origin_source = ""
        self.home: tuple[float, float, float] | None = None
        self.rejected: Counter[str] = Counter()
        self.seen: Counter[str] = Counter()
        self.setpoints: list[SetpointReceived] = []
        self._att = _Track()
        self._att_true = _Track()
        self._pos = _Track()  # (lat, lon, alt, vel) from any source, world s
        self._pos_true = _Track()
        self._gimbal = _Track()
        self._device_wall_s = -math.inf
        self._sim_state_wall_s = -math.inf
        self._rel_alt_m = 0.0
        self._gpi: tuple[float, float, float, NDArray[np.float64], float] | None = None
        self._first_fix: tuple[float, float, float, float] | None = None  # + wall s
        self._last_target: dict[str, tuple[float, ...]] = {}

    # ------------------------------------------------------------- intake
    def handle(self, msg: Any, wall_s: float) -> None:
        """Take one decoded MAVLink message (pymavlink object) that arrived at ``wall_s``."""
        t = msg.get_type()
        if t == "BAD_DATA":
            return
        src = msg.get_srcSystem()
        if t == "HEARTBEAT":
            if self.sysid is None and int(msg.autopilot) != 8 and int(msg.type) not in (6, 18):
                self.sysid = src  # the first autopilot heard (not a GCS, not a companion)
            return
        if self.sysid is None or src != self.sysid:
            return
        if msg.get_srcComponent() != 1 and t != "GIMBAL_DEVICE_ATTITUDE_STATUS":
            return  # the autopilot's messages; a MAVLink gimbal reports from its own component
        self.seen[t] += 1
        boot_s = None
        if hasattr(msg, "time_boot_ms"):
            boot_s = float(msg.time_boot_ms) * 1e-3
            if not self.clock.stamp(boot_s, wall_s):
                self.rejected["time"] += 1
                return
        t_s = (
            self.clock.boot_to_world(boot_s)
            if boot_s is not None and self.clock.boot0_s is not None
            else self.clock.world_s(wall_s)
        )
        handler = getattr(self, "_on_" + t.lower(), None)
        if handler is not None:
            handler(msg, t_s, wall_s)
        self._choose_origin(wall_s)

    def _on_home_position(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        lat, lon, alt = msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3
        if not (_lat_lon_ok(lat, lon) and _alt_ok(alt)):
            self.rejected["home"] += 1
            return
        self.home = (lat, lon, alt)

    def _on_attitude(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        if t_s is None:
            return
        att = (float(msg.roll), float(msg.pitch), float(msg.yaw))
        if not _att_ok(*att):
            self.rejected["attitude"] += 1
            return
        self._att.add(t_s, att, wall_s)

    def _true_attitude(self, msg: Any, t_s: float | None, wall_s: float) -> bool:
        att = (float(msg.roll), float(msg.pitch), float(msg.yaw))
        if t_s is None or not _att_ok(*att):
            self.rejected["attitude"] += 1
            return False
        self._att_true.add(t_s, att, wall_s)
        return True

    def _on_simstate(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        self._true_attitude(msg, t_s, wall_s)
        lat, lon = msg.lat * 1e-7, msg.lng * 1e-7
        if t_s is None or not _lat_lon_ok(lat, lon):
            self.rejected["position"] += 1
            return
        if self._gpi is None or wall_s - self._gpi[4] > TRUE_SOURCE_STALE_S:
            return  # no altitude yet
        if self._sim_state_wall_s > wall_s - TRUE_SOURCE_STALE_S:
            return  # SIM_STATE is fuller
        _, _, alt, vel, _ = self._gpi
        self._pos_true.add(t_s, (lat, lon, alt, vel), wall_s)

    def _on_sim_state(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        self._true_attitude(msg, t_s, wall_s)
        lat_i = getattr(msg, "lat_int", 0) or 0
        lon_i = getattr(msg, "lon_int", 0) or 0
        lat, lon = (lat_i * 1e-7, lon_i * 1e-7) if (lat_i or lon_i) else (msg.lat, msg.lon)
        alt = float(msg.alt)
        vel = np.array([msg.vn, msg.ve, msg.vd], dtype=float)
        if t_s is None or not (_lat_lon_ok(lat, lon) and _alt_ok(alt) and _vel_ok(vel)):
            self.rejected["position"] += 1
            return
        self._pos_true.add(t_s, (lat, lon, alt, vel), wall_s)
        self._sim_state_wall_s = wall_s

    def _on_global_position_int(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        lat, lon = msg.lat * 1e-7, msg.lon * 1e-7
        alt, rel = msg.alt * 1e-3, msg.relative_alt * 1e-3
        vel = np.array([msg.vx, msg.vy, msg.vz], dtype=float) * 0.01
        if t_s is None or not (_lat_lon_ok(lat, lon) and _alt_ok(alt) and _vel_ok(vel)):
            self.rejected["position"] += 1
            return
        self._gpi = (lat, lon, alt, vel, wall_s)
        self._rel_alt_m = rel
        if self._first_fix is None and _alt_ok(alt - rel):
            self._first_fix = (lat, lon, alt - rel, wall_s)
        self._pos.add(t_s, (lat, lon, alt, vel), wall_s)

    def _on_gimbal_device_attitude_status(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        q = np.array(msg.q, dtype=float)
        n = float(np.linalg.norm(q)) if np.all(np.isfinite(q)) else math.nan
        if t_s is None or not (0.5 < n < 1.5):
            self.rejected["gimbal"] += 1
            return
        roll, pitch, yaw = euler_from_R_NB(R_from_quat(q / n))
        flags = int(msg.flags)
        earth_yaw = bool(flags & 64) or (bool(flags & 16) and not flags & 32)
        self._gimbal.add(t_s, (pitch, roll, yaw, earth_yaw), wall_s)
        self._device_wall_s = wall_s

    def _on_mount_status(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        if t_s is None or self._device_wall_s > wall_s - GIMBAL_STALE_S:
            return  # GIMBAL_DEVICE_ATTITUDE_STATUS says more
        a, b, c = (math.radians(x * 0.01) for x in (msg.pointing_a, msg.pointing_b, msg.pointing_c))
        self._gimbal.add(t_s, (a, b, c, False), wall_s)  # pitch, roll, yaw (body)

    def _on_position_target_global_int(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        floats = (msg.alt, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz, msg.yaw, msg.yaw_rate)
        key = (float(msg.lat_int), float(msg.lon_int), *map(float, floats), float(msg.type_mask))
        pos = None
        if not int(msg.type_mask) & 0b111 and self.origin is not None:
            lat, lon, alt = msg.lat_int * 1e-7, msg.lon_int * 1e-7, float(msg.alt)
            if _lat_lon_ok(lat, lon) and _finite(alt):
                if int(msg.coordinate_frame) not in (0, 5):  # relative to home (or terrain)
                    alt += self.origin[2]
                pos = self.to_ned(lat, lon, alt)
        self._target(t_s, "POSITION_TARGET_GLOBAL_INT", key, _finite(*floats), pos)

    def _on_position_target_local_ned(self, msg: Any, t_s: float | None, wall_s: float) -> None:
        floats = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.afx, msg.afy, msg.afz)
        key = (*map(float, floats), float(msg.yaw), float(msg.yaw_rate), float(msg.type_mask))
        pos = None
        if not int(msg.type_mask) & 0b111 and _finite(msg.x, msg.y, msg.z):
            pos = np.array([msg.x, msg.y, msg.z], dtype=float)  # about the EKF origin ≈ home
        finite = _finite(*floats, msg.yaw, msg.yaw_rate)
        self._target(t_s, "POSITION_TARGET_LOCAL_NED", key, finite, pos)

    def _target(
        self,
        t_s: float | None,
        kind: str,
        key: tuple[float, ...],
        finite: bool,
        pos: NDArray[np.float64] | None,
    ) -> None:
        if t_s is None or self._rel_alt_m < LANDED_BELOW_M:
            return  # on the ground: the vehicle's own hold target, not one it was sent
        prev = self._last_target.get(kind)
        same = prev is not None and all(
            (a == b) or (math.isnan(a) and math.isnan(b)) for a, b in zip(prev, key, strict=True)
        )
        if same:
            return  # the same target reported again: not a new setpoint
        self._last_target[kind] = key
        self.setpoints.append(SetpointReceived(t_s, kind, finite, pos))

    def _choose_origin(self, wall_s: float) -> None:
        if self.origin is not None:
            return
        if self.home is not None:
            self.origin, self.origin_source = self.home, "home"
        elif self._first_fix is not None and wall_s - self._first_fix[3] >= HOME_WAIT_S:
            self.origin, self.origin_source = self._first_fix[:3], "first_position"

    # ------------------------------------------------------------- output
    def to_ned(self, lat: float, lon: float, alt: float) -> NDArray[np.float64]:
        """NED (m) about the origin of a geodetic point (deg, deg, m AMSL)."""
        assert self.origin is not None
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, *self.origin)
        return np.array([float(n), float(e), float(d)])

    def pose(self, t_s: float, wall_s: float) -> Pose | None:
        """The vehicle at world time ``t_s`` (interpolated/extrapolated); None if unknown."""
        if self.origin is None:
            return None
        true_att = self._att_true.wall_s > wall_s - TRUE_SOURCE_STALE_S
        true_pos = self._pos_true.wall_s > wall_s - TRUE_SOURCE_STALE_S
        att_track = self._att_true if true_att else self._att
        pos_track = self._pos_true if true_pos else self._pos
        if not att_track.samples or not pos_track.samples:
            return None
        roll, pitch, yaw = _interp_angles(att_track.samples, t_s)
        pos, vel = self._interp_pos(pos_track.samples, t_s)
        gimbal = None
        if self._gimbal.samples and self._gimbal.wall_s > wall_s - GIMBAL_STALE_S:
            g_pitch, g_roll, g_yaw, earth = self._gimbal.samples[-1][1]
            gimbal = GimbalAngles(g_pitch, g_roll, g_yaw if earth else wrap_pi(yaw + g_yaw))
        return Pose(t_s, pos, vel, roll, pitch, yaw, gimbal, true_att and true_pos)

    def _interp_pos(
        self, samples: list[tuple[float, Any]], t_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        t1, (lat1, lon1, alt1, vel1) = samples[-1]
        p1 = self.to_ned(lat1, lon1, alt1)
        if len(samples) == 2 and t_s < t1:
            t0, (lat0, lon0, alt0, vel0) = samples[0]
            if t_s > t0 and t1 > t0:
                w = (t_s - t0) / (t1 - t0)
                p0 = self.to_ned(lat0, lon0, alt0)
                return p0 + w * (p1 - p0), vel0 + w * (vel1 - vel0)
        dt = min(max(t_s - t1, 0.0), MAX_POSE_EXTRAPOLATE_S)
        return p1 + vel1 * dt, np.asarray(vel1, float).copy()


def _interp_angles(samples: list[tuple[float, Any]], t_s: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw at ``t_s`` from the last two samples (yaw unwrapped)."""
    t1, a1 = samples[-1]
    if len(samples) < 2:
        return a1
    t0, a0 = samples[0]
    if t1 <= t0:
        return a1
    w = (min(t_s, t1 + MAX_POSE_EXTRAPOLATE_S) - t0) / (t1 - t0)
    w = max(w, 0.0)
    if w > 1.0:  # extrapolating: damp it, attitude rates change fast
        w = 1.0 + 0.5 * (w - 1.0)
    d = [a1[0] - a0[0], a1[1] - a0[1], wrap_pi(a1[2] - a0[2])]
    roll = a0[0] + w * d[0]
    pitch = min(max(a0[1] + w * d[1], -math.pi / 2), math.pi / 2)
    return roll, pitch, wrap_pi(a0[2] + w * d[2])
