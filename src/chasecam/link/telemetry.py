"""Telemetry off MAVLink: the flight controller's messages → VehicleState / GimbalState.

Every field that cannot be true (NaN or out-of-range attitude, latitude beyond ±90°,
a time that jumped) raises ValueError, so the facade counts the message and drops it;
nothing built from it reaches the bus. EKF_STATUS_REPORT's flags and horizontal position
variance ratio ride on VehicleState (``ekf_flags``, ``ekf_pos_var``), so the supervisor
can tell when the vehicle's position is not to be trusted; the battery's remaining % and
voltage (SYS_STATUS, and BATTERY_STATUS of battery 1, whichever came last) ride there too,
so the chase can end before the flight controller's battery failsafe.
"""

from __future__ import annotations

import math

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.geometry import R_from_quat, euler_from_R_NB
from chasecam.link.clock_sync import ClockSync
from chasecam.msgs import Event, GimbalState, VehicleState
from chasecam.msgs import topics as T

ATT_SIGMA_RAD = math.radians(1.0)
GIMBAL_SIGMA_RAD = math.radians(1.0)


def battery_status_voltage_v(msg: mavlink.MAVLink_message) -> float:
    """BATTERY_STATUS's pack voltage (V): the sum of its cell voltages (mV; UINT16_MAX
    marks an unused cell, 0 an unused extension cell), NaN when none is given."""
    cells = [int(c) for c in msg.voltages if int(c) != 65535]
    cells += [int(c) for c in getattr(msg, "voltages_ext", ()) if 0 < int(c) < 65535]
    if not cells or sum(cells) <= 0:
        return math.nan
    return sum(cells) * 1e-3


class Telemetry:
    """Decodes the vehicle's own messages and publishes its state.

    Parameters
    ----------
    bus, clock : Bus, Clock
        Where states go, and the pipeline's time.
    sync : ClockSync
        Maps the messages' ``time_boot_ms`` to pipeline time.
    """

    def __init__(self, bus: Bus, clock: Clock, sync: ClockSync) -> None:
        self.bus = bus
        self.clock = clock
        self.sync = sync
        self.home: tuple[float, float, float] | None = None
        self.heartbeat_seen_s: float | None = None
        self.system_status = 0
        self._att: tuple[float, float, float, float] | None = None
        self._pos: tuple[float, ...] | None = None
        self._pos_std_m = (1.0, 1.5)
        self._custom_mode = -1
        self._armed = False
        self._landed = True
        self._landed_state = 0
        self._fix = 0
        self._sats = -1
        self._battery_pct = -1.0
        self._battery_v = math.nan
        self._ekf_flags = -1
        self._ekf_pos_var = 0.0

    def _stamp(self, time_boot_ms: int) -> float:
        return self.sync.stamp(time_boot_ms, self.clock.now_s())

    def handle(self, msg: mavlink.MAVLink_message) -> None:
        """One message from the vehicle's system; ValueError if it cannot be true."""
        t = msg.get_type()
        if t == "HEARTBEAT":
            if msg.get_srcComponent() != 1:
                return
            self.heartbeat_seen_s = self.clock.now_s()
            self._custom_mode = int(msg.custom_mode)
            self._armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.system_status = int(msg.system_status)
        elif t == "ATTITUDE":
            vals = (msg.roll, msg.pitch, msg.yaw)
            if not all(math.isfinite(v) and abs(v) <= 2 * math.pi for v in vals):
                raise ValueError("ATTITUDE not finite or out of range")
            self._att = (self._stamp(msg.time_boot_ms), *vals)
            self._publish_state()
        elif t == "GLOBAL_POSITION_INT":
            if not (
                -900_000_000 <= msg.lat <= 900_000_000
                and -1_800_000_000 <= msg.lon <= 1_800_000_000
                and -1_000_000 <= msg.alt <= 20_000_000
                and (msg.lat, msg.lon) != (0, 0)
            ):
                raise ValueError("GLOBAL_POSITION_INT out of range")
            self._pos = (
                self._stamp(msg.time_boot_ms),
                msg.lat * 1e-7,
                msg.lon * 1e-7,
                msg.alt * 1e-3,
                msg.vx * 0.01,
                msg.vy * 0.01,
                msg.vz * 0.01,
            )
            self._publish_state()
        elif t == "GPS_RAW_INT":
            self._fix = int(msg.fix_type)
            self._sats = -1 if msg.satellites_visible == 255 else int(msg.satellites_visible)
            h = getattr(msg, "h_acc", 0) * 1e-3
            v = getattr(msg, "v_acc", 0) * 1e-3
            if h > 0:
                self._pos_std_m = (h, v if v > 0 else 1.5 * h)
        elif t == "EXTENDED_SYS_STATE":
            self._landed_state = int(msg.landed_state)
            self._landed = self._landed_state in (0, mavlink.MAV_LANDED_STATE_ON_GROUND)
        elif t == "SYS_STATUS":
            self._battery_pct = float(msg.battery_remaining)  # −1: unknown
            mv = int(msg.voltage_battery)
            self._battery_v = mv * 1e-3 if 0 < mv < 65535 else math.nan
        elif t == "BATTERY_STATUS":
            if int(msg.id) != 0:
                return  # battery 1 only: the one BATT_* (and SYS_STATUS) describe
            self._battery_pct = float(msg.battery_remaining)
            self._battery_v = battery_status_voltage_v(msg)
        elif t == "EKF_STATUS_REPORT":
            if math.isfinite(msg.pos_horiz_variance):
                self._ekf_flags = int(msg.flags)
                self._ekf_pos_var = max(0.0, float(msg.pos_horiz_variance))
        elif t == "HOME_POSITION":
            if not (
                -900_000_000 <= msg.latitude <= 900_000_000
                and -1_800_000_000 <= msg.longitude <= 1_800_000_000
                and -1_000_000 <= msg.altitude <= 20_000_000
            ):
                raise ValueError("HOME_POSITION out of range")
            self.home = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)
        elif t == "GIMBAL_DEVICE_ATTITUDE_STATUS":
            q = list(msg.q)
            if all(math.isfinite(v) for v in q) and any(abs(v) > 0 for v in q):
                roll, pitch, yaw = euler_from_R_NB(R_from_quat(q))
                self.bus.publish(
                    T.GIMBAL_STATE,
                    GimbalState(
                        self._stamp(msg.time_boot_ms),
                        pitch,
                        roll,
                        yaw,
                        bool(msg.flags & 32) or not bool(msg.flags & 16),
                        GIMBAL_SIGMA_RAD,
                    ),
                )
        elif t == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            sev = (
                "error"
                if msg.severity <= mavlink.MAV_SEVERITY_ERROR
                else ("warning" if msg.severity <= mavlink.MAV_SEVERITY_WARNING else "info")
            )
            self.bus.publish(T.EVENT, Event(self.clock.now_s(), "statustext", text, sev))

    def _publish_state(self) -> None:
        if self._att is None or self._pos is None or self.home is None:
            return
        t_att, roll, pitch, yaw = self._att
        t_pos, lat, lon, alt, vn, ve, vd = self._pos
        lat0, lon0, alt0 = self.home
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, lat0, lon0, alt0)
        sh, sv = self._pos_std_m
        self.bus.publish(
            T.VEHICLE_STATE,
            VehicleState(
                stamp_s=max(t_att, t_pos),
                pos_stamp_s=t_pos,
                att_stamp_s=t_att,
                lat_deg=lat,
                lon_deg=lon,
                alt_amsl_m=alt,
                pos_ned_m=np.array([n, e, d]),
                vel_ned_m_s=np.array([vn, ve, vd]),
                pos_cov_ned_m2=np.diag([sh * sh, sh * sh, sv * sv]),
                roll_rad=roll,
                pitch_rad=pitch,
                yaw_rad=yaw,
                att_sigma_rad=ATT_SIGMA_RAD,
                custom_mode=self._custom_mode,
                armed=self._armed,
                landed=self._landed,
                gps_fix_type=self._fix,
                battery_remaining_pct=self._battery_pct,
                system_status=self.system_status,
                ekf_flags=self._ekf_flags,
                ekf_pos_var=self._ekf_pos_var,
                landed_state=self._landed_state,
                gps_satellites=self._sats,
                battery_voltage_v=self._battery_v,
            ),
        )
