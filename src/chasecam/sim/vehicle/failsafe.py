"""Copter failsafes: GCS, EKF, battery and fence, with ArduPilot's STATUSTEXT strings.

- GCS (events.cpp ``failsafe_gcs_check``): armed, FS_GCS_ENABLE ≠ 0, a GCS (SYSID_MYGCS)
  heartbeat seen at least once, none for FS_GCS_TIMEOUT s → "GCS Failsafe" and the
  action (1 RTL, 3 SmartRTL→RTL, 4 SmartRTL→Land, 5 Land, 7 Brake→Land; disarm if
  landed); a heartbeat again → "GCS Failsafe Cleared" (no mode change back).
- EKF (ekf_check.cpp, 10 Hz): velocity variance ≥ 2·FS_EKF_THRESH counts two, ≥ thresh
  one; position ≥ thresh with one more, or two in all, for 10 checks (1 s) → "EKF variance"
  and FS_EKF_ACTION (1 Land if the mode needs position, 3 Land always); cleared → "EKF
  failsafe cleared". A GPS glitch alone only says "GPS Glitch or Compass error" /
  "Glitch cleared".
- Battery (AP_BattMonitor): voltage below BATT_LOW_VOLT for BATT_LOW_TIMER s (or
  remaining mAh below BATT_LOW_MAH) → "Battery 1 is low 10.40V used 1234 mAh" and
  BATT_FS_LOW_ACT (1 Land, 2 RTL, 3 SmartRTL→RTL, 4 SmartRTL→Land, 7 Brake→Land);
  critical likewise with BATT_CRT_VOLT / BATT_FS_CRT_ACT.
- Fence (AC_Fence, checked at 1 Hz as in the contract): FENCE_ENABLE, FENCE_TYPE bits 1
  max alt, 2 circle, 4 polygon (the uploaded fence items: outside an inclusion or inside
  an exclusion polygon/circle, :mod:`.fence_store`); "Max Alt fence breached" /
  "Circle fence breached" / "Polygon fence breached" and FENCE_ACTION
  (1 RTL or Land, 2 Land, 3 SmartRTL→RTL, 4 Brake→Land, 5 SmartRTL→Land); back inside →
  "Fence breach cleared".
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import modes as M

if TYPE_CHECKING:
    from chasecam.sim.vehicle.vehicle import SimVehicle

WARN = mavlink.MAV_SEVERITY_WARNING
CRIT = mavlink.MAV_SEVERITY_CRITICAL
EKF_CHECK_PERIOD_S = 0.1
EKF_CHECK_ITERATIONS = 10
# action code → mode to try first, then the fallback (SmartRTL is never available here:
# it needs a recorded path, so ArduPilot falls back exactly like this)
_GCS_ACTIONS: dict[int, tuple[int, ...]] = {
    1: (M.RTL, M.LAND),
    2: (M.RTL, M.LAND),
    3: (M.RTL, M.LAND),
    4: (M.LAND,),
    5: (M.LAND,),
    7: (M.BRAKE, M.LAND),
}
_BATT_ACTIONS: dict[int, tuple[int, ...]] = {
    1: (M.LAND,),
    2: (M.RTL, M.LAND),
    3: (M.RTL, M.LAND),
    4: (M.LAND,),
    6: (M.RTL, M.LAND),
    7: (M.BRAKE, M.LAND),
}
_FENCE_ACTIONS: dict[int, tuple[int, ...]] = {
    1: (M.RTL, M.LAND),
    2: (M.LAND,),
    3: (M.RTL, M.LAND),
    4: (M.BRAKE, M.LAND),
    5: (M.LAND,),
}


class Failsafes:
    """State of the four failsafes; :meth:`step` runs them on the vehicle."""

    def __init__(self) -> None:
        self.gcs_last_seen_s: float | None = None
        self.gcs = False
        self.ekf = False
        self._ekf_count = 0
        self._ekf_next_s = 0.0
        self.battery_level = 0  # 0 none, 1 low, 2 critical
        self._batt_low_since_s: float | None = None
        self._batt_crt_since_s: float | None = None
        self.fence_breach = False
        self.fence_breach_type = 0
        self.fence_breach_count = 0
        self.fence_breach_t_s = 0.0
        self._fence_next_s = 0.0

    def any_active(self) -> bool:
        """Whether any failsafe is active (the heartbeat then says CRITICAL)."""
        return self.gcs or self.ekf or self.battery_level > 0 or self.fence_breach

    def gcs_heartbeat(self, t_s: float) -> None:
        """A heartbeat from SYSID_MYGCS arrived."""
        self.gcs_last_seen_s = t_s

    def step(self, v: SimVehicle) -> None:
        """Run every failsafe check due at the vehicle's time."""
        self._gcs(v)
        if v.t_s + 1e-9 >= self._ekf_next_s:
            self._ekf_next_s = v.t_s + EKF_CHECK_PERIOD_S
            self._ekf(v)
        self._battery(v)
        if v.t_s + 1e-9 >= self._fence_next_s:
            self._fence_next_s = v.t_s + 1.0
            self._fence(v)

    @staticmethod
    def _act(v: SimVehicle, modes: tuple[int, ...]) -> None:
        if v.body.on_ground:
            v.disarm("failsafe")
            return
        for mode in modes:
            if v.mode == mode or v.set_mode(mode):
                return

    def _gcs(self, v: SimVehicle) -> None:
        p = v.params
        if self.gcs_last_seen_s is None:
            return
        lost = v.t_s - self.gcs_last_seen_s > max(p["FS_GCS_TIMEOUT"], 0.1)
        if self.gcs and not lost:
            self.gcs = False
            v.statustext(WARN, "GCS Failsafe Cleared")
            return
        if self.gcs or not lost or not p["FS_GCS_ENABLE"] or not v.armed:
            return
        self.gcs = True
        if v.body.on_ground:
            v.statustext(WARN, "GCS Failsafe - Disarming")
            v.disarm("failsafe")
            return
        v.statustext(WARN, "GCS Failsafe")
        self._act(v, _GCS_ACTIONS.get(int(p["FS_GCS_ENABLE"]), (M.RTL, M.LAND)))

    def _ekf(self, v: SimVehicle) -> None:
        sn = v.sensors
        thresh = v.params["FS_EKF_THRESH"]
        if thresh <= 0:
            return
        over = 0
        if sn.vel_var >= 2.0 * thresh:
            over += 2
        elif sn.vel_var >= thresh:
            over += 1
        bad = (sn.pos_var >= thresh and over >= 1) or over >= 2
        if bad:
            self._ekf_count = min(self._ekf_count + 1, EKF_CHECK_ITERATIONS)
        else:
            self._ekf_count = max(self._ekf_count - 1, 0)
        if not self.ekf and self._ekf_count >= EKF_CHECK_ITERATIONS:
            self.ekf = True
            v.statustext(CRIT, "EKF variance")
            action = int(v.params["FS_EKF_ACTION"])
            if (
                v.armed
                and not v.body.on_ground
                and (v.mode in M.NEEDS_POSITION or action == 3)
                and v.mode != M.LAND
            ):
                v.set_mode(M.LAND, force=True)
        elif self.ekf and self._ekf_count == 0:
            self.ekf = False
            v.statustext(CRIT, "EKF failsafe cleared")

    def _battery(self, v: SimVehicle) -> None:
        p = v.params
        sn = v.sensors
        volt = sn.voltage_v
        remaining_mah = p["BATT_CAPACITY"] - sn.consumed_mah
        low = (p["BATT_LOW_VOLT"] > 0 and volt < p["BATT_LOW_VOLT"]) or (
            p["BATT_LOW_MAH"] > 0 and remaining_mah < p["BATT_LOW_MAH"]
        )
        crt = p["BATT_CRT_VOLT"] > 0 and volt < p["BATT_CRT_VOLT"]
        timer = max(p["BATT_LOW_TIMER"], 0.0)
        self._batt_low_since_s = (
            (self._batt_low_since_s if self._batt_low_since_s is not None else v.t_s)
            if low
            else None
        )
        self._batt_crt_since_s = (
            (self._batt_crt_since_s if self._batt_crt_since_s is not None else v.t_s)
            if crt
            else None
        )
        level = 0
        if self._batt_crt_since_s is not None and v.t_s - self._batt_crt_since_s >= timer:
            level = 2
        elif self._batt_low_since_s is not None and v.t_s - self._batt_low_since_s >= timer:
            level = 1
        if level <= self.battery_level:
            return  # battery failsafes latch (ArduPilot never clears them in flight)
        self.battery_level = level
        kind = "critical" if level == 2 else "low"
        v.statustext(WARN, f"Battery 1 is {kind} {volt:.2f}V used {sn.consumed_mah:.0f} mAh")
        action = int(p["BATT_FS_CRT_ACT"] if level == 2 else p["BATT_FS_LOW_ACT"])
        if action and v.armed:
            self._act(v, _BATT_ACTIONS.get(action, (M.LAND,)))

    def _fence(self, v: SimVehicle) -> None:
        p = v.params
        if not p["FENCE_ENABLE"]:
            self.fence_breach = False
            return
        pos, _, _ = v.estimate()
        ftype = int(p["FENCE_TYPE"])
        breaches: list[tuple[int, str]] = []
        if ftype & 1 and -pos[2] > p["FENCE_ALT_MAX"]:
            breaches.append((mavlink.FENCE_BREACH_MAXALT, "Max Alt"))
        if ftype & 2 and math.hypot(pos[0], pos[1]) > p["FENCE_RADIUS"]:
            breaches.append((mavlink.FENCE_BREACH_BOUNDARY, "Circle"))
        if ftype & 4 and v.fence_store.breached(pos):
            breaches.append((mavlink.FENCE_BREACH_BOUNDARY, "Polygon"))
        if not breaches:
            if self.fence_breach:
                self.fence_breach = False
                self.fence_breach_type = 0
                v.statustext(mavlink.MAV_SEVERITY_INFO, "Fence breach cleared")
            return
        if self.fence_breach or not v.armed:
            return
        self.fence_breach = True
        self.fence_breach_count += 1
        self.fence_breach_type = breaches[0][0]
        self.fence_breach_t_s = v.t_s
        for _, name in breaches:
            v.statustext(CRIT, f"{name} fence breached")
        action = int(p["FENCE_ACTION"])
        if action and not v.body.on_ground:
            self._act(v, _FENCE_ACTIONS.get(action, (M.RTL, M.LAND)))
