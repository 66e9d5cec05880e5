"""GPS, the autopilot's position estimate, wind and battery of the simulated Copter.

GPS (SIM_GPS1_*): a fix every 1/SIM_GPS1_HZ s (5 Hz default) of the true position and
velocity at the sampling instant, delivered SIM_GPS1_LAG_MS later (100 ms), with a
position error that wanders as a first-order Gauss–Markov process (σ = SIM_GPS1_NOISE,
τ = 20 s; σ_z = 1.5 σ), a velocity error of σ/4, plus the glitch offsets SIM_GPS1_GLTCH_X/Y
(degrees of latitude/longitude, as ArduPilot's simulator) and _Z (m). SIM_GPS1_ENABLE 0
is a dropout: no fixes at all.

Estimate (a stand-in for EKF3): predicts with the true acceleration (an ideal IMU) and
corrects toward each lag-compensated fix with gains K_POS = 0.35 and K_VEL = 0.4 per fix
(time constant ≈ 0.5 s at 5 Hz), so GPS error and glitches reach the published position
as they would. A fix whose horizontal innovation exceeds the gate
(5·√(0.5² + σ²) m, at least 2.5 m) is rejected and flags GPS_GLITCHING; after
GLITCH_RESET_S of rejections (7 s, EKF3's gpsRetryTimeNoTAS_ms: a copter has no airspeed
sensor) the estimate is reset onto the GPS, so a persistent glitch jumps into the
published position (and back again, 7 s after the glitch ends). Without
fixes the estimate dead-reckons and its variance ratios grow (velocity 0.2/s, position
0.25/s), which trips the EKF failsafe after ≈ 5 s.

Wind (SIM_WIND_SPD/DIR/TURB): mean wind blowing *from* SIM_WIND_DIR plus gusts, a
Gauss–Markov process per axis with σ = SIM_WIND_TURB (vertical σ/3) and τ = 2 s.

Battery: a 3S pack at SIM_BATT_VOLTAGE when full; current 0.5 A idle, 12 A + 4 A per
m/s² of acceleration demand when flying; resting voltage falls 15 % over BATT_CAPACITY,
and the loaded voltage sags 10 mΩ × current.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pymap3d

GPS_TAU_S = 20.0
_GPS_AXES = np.array([1.0, 1.0, 1.5])
K_POS = 0.35
K_VEL = 0.4
GLITCH_RESET_S = 7.0
WIND_TAU_S = 2.0
BATT_R_OHM = 0.010
ATT_NOISE_RAD = math.radians(0.2)
ATT_TAU_S = 2.0


class Sensors:
    """GPS receiver, position estimate, wind and battery; all randomness from ``rng``.

    Parameters
    ----------
    params : dict
        The live parameter table (read every step, so PARAM_SET takes effect at once).
    rng : numpy.random.Generator
        Source of all noise.
    home_lla : tuple
        (lat deg, lon deg, alt AMSL m) of the NED origin.
    """

    def __init__(
        self,
        params: dict[str, float],
        rng: np.random.Generator,
        home_lla: tuple[float, float, float],
    ) -> None:
        self.params = params
        self.rng = rng
        # velocity noise and gusts draw from a child stream, so the main stream's sequence
        # (GPS error, then attitude error, every step) does not depend on rates or faults
        self._aux_rng = rng.spawn(1)[0]
        self.home_lla = home_lla
        # the GPS error starts in its stationary distribution (a receiver that has been on
        # a while), drawn from its own child stream so the main sequence is unchanged
        sigma0 = max(params["SIM_GPS1_NOISE"], 0.0)
        self.gps_err_ned_m = rng.spawn(1)[0].standard_normal(3) * _GPS_AXES * sigma0
        self.att_err_rad = np.zeros(3)
        self.wind_gust_ned_m_s = np.zeros(3)
        self.wind_ned_m_s = np.zeros(3)
        # GPS state
        self._next_fix_s = 0.0
        self._queue: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self.gps_pos_ned_m: np.ndarray | None = None  # last delivered fix
        self.gps_vel_ned_m_s = np.zeros(3)
        self.last_fix_s: float | None = None
        self.fix_type = 0
        # Estimate
        self.est_pos_ned_m = np.zeros(3)
        self.est_vel_ned_m_s = np.zeros(3)
        self.est_valid = False
        # the jump of the estimate on the step it was reset onto the GPS, else None
        self.reset_shift_ned_m: np.ndarray | None = None
        self.glitching = False
        self._reject_since_s: float | None = None
        self.pos_var = 0.0
        self.vel_var = 0.0
        self.hgt_var = 0.0
        self._prev_vel = np.zeros(3)
        # Battery
        self.consumed_mah = 0.0
        self.current_a = 0.5
        self.voltage_v = params["SIM_BATT_VOLTAGE"]

    # ----------------------------------------------------------------- GPS
    def _glitch_ned_m(self) -> np.ndarray:
        p = self.params
        gx, gy, gz = p["SIM_GPS1_GLTCH_X"], p["SIM_GPS1_GLTCH_Y"], p["SIM_GPS1_GLTCH_Z"]
        if gx == 0.0 and gy == 0.0 and gz == 0.0:
            return np.zeros(3)
        lat0, lon0, alt0 = self.home_lla
        n, e, d = pymap3d.geodetic2ned(lat0 + gx, lon0 + gy, alt0 + gz, lat0, lon0, alt0)
        return np.array([n, e, d])

    def _gps(self, t_s: float, pos: np.ndarray, vel: np.ndarray) -> bool:
        """Sample and deliver fixes; True when a fix was delivered this step."""
        p = self.params
        enabled = p["SIM_GPS1_ENABLE"] != 0
        hz = min(max(p["SIM_GPS1_HZ"], 1.0), 50.0)
        if t_s + 1e-9 >= self._next_fix_s:
            self._next_fix_s = max(self._next_fix_s + 1.0 / hz, t_s)
            if enabled:
                sigma = max(p["SIM_GPS1_NOISE"], 0.0)
                vnoise = self._aux_rng.standard_normal(3) * (0.25 * sigma)
                lag = min(max(p["SIM_GPS1_LAG_MS"], 0.0), 1000.0) * 1e-3
                self._queue.append(
                    (t_s + lag, pos + self.gps_err_ned_m + self._glitch_ned_m(), vel + vnoise)
                )
        if not enabled:
            self._queue.clear()
        delivered = False
        while self._queue and self._queue[0][0] <= t_s + 1e-9:
            _, gp, gv = self._queue.popleft()
            self.gps_pos_ned_m, self.gps_vel_ned_m_s = gp, gv
            self.last_fix_s = t_s
            delivered = True
        lost = self.last_fix_s is None or t_s - self.last_fix_s > 1.0
        self.fix_type = 0 if not enabled else (1 if lost else 3)
        return delivered

    # ------------------------------------------------------------ estimate
    def step(
        self,
        t_s: float,
        dt_s: float,
        pos: np.ndarray,
        vel: np.ndarray,
        flying: bool,
        accel_demand_m_s2: float,
    ) -> list[str]:
        """Advance all sensors by ``dt_s``; returns estimator events ("glitch", "cleared")."""
        events: list[str] = []
        self.reset_shift_ned_m = None
        # the receiver's error wanders continuously (first-order Gauss–Markov); fixes sample it
        sigma = max(self.params["SIM_GPS1_NOISE"], 0.0)
        a = math.exp(-dt_s / GPS_TAU_S)
        self.gps_err_ned_m = a * self.gps_err_ned_m + sigma * math.sqrt(1 - a * a) * (
            self.rng.standard_normal(3) * _GPS_AXES
        )
        acc = (vel - self._prev_vel) / dt_s if dt_s > 0 else np.zeros(3)
        self._prev_vel = vel.copy()
        # predict (ideal IMU)
        self.est_pos_ned_m = self.est_pos_ned_m + self.est_vel_ned_m_s * dt_s
        self.est_vel_ned_m_s = self.est_vel_ned_m_s + acc * dt_s
        if self._gps(t_s, pos, vel):
            lag = min(max(self.params["SIM_GPS1_LAG_MS"], 0.0), 1000.0) * 1e-3
            meas = self.gps_pos_ned_m + self.gps_vel_ned_m_s * lag
            if not self.est_valid:
                self.est_pos_ned_m, self.est_vel_ned_m_s = meas.copy(), self.gps_vel_ned_m_s.copy()
                self.est_valid = True
            innov = meas - self.est_pos_ned_m
            sigma = max(self.params["SIM_GPS1_NOISE"], 0.0)
            gate = max(2.5, 5.0 * math.sqrt(0.25 + sigma * sigma))
            ratio = math.hypot(innov[0], innov[1]) / gate
            self.pos_var = min(ratio, 10.0)
            self.hgt_var = min(abs(innov[2]) / (1.5 * gate), 10.0)
            self.vel_var = min(
                float(np.linalg.norm(self.gps_vel_ned_m_s - self.est_vel_ned_m_s)) / 5.0, 10.0
            )
            if ratio > 1.0:
                if self._reject_since_s is None:
                    self._reject_since_s = t_s
                if not self.glitching:
                    self.glitching = True
                    events.append("glitch")
                if t_s - self._reject_since_s > GLITCH_RESET_S:
                    self.reset_shift_ned_m = meas - self.est_pos_ned_m
                    self.est_pos_ned_m = meas.copy()  # EKF resets onto the GPS
                    self._reject_since_s = None
            else:
                self._reject_since_s = None
                if self.glitching:
                    self.glitching = False
                    events.append("cleared")
                self.est_pos_ned_m = self.est_pos_ned_m + K_POS * innov
                self.est_vel_ned_m_s = self.est_vel_ned_m_s + K_VEL * (
                    self.gps_vel_ned_m_s - self.est_vel_ned_m_s
                )
        elif self.last_fix_s is not None and t_s - self.last_fix_s > 0.5:
            age = t_s - self.last_fix_s
            self.vel_var = min(0.2 * age, 10.0)
            self.pos_var = min(0.25 * age, 10.0)
        b = math.exp(-dt_s / ATT_TAU_S)
        self.att_err_rad = b * self.att_err_rad + ATT_NOISE_RAD * math.sqrt(1 - b * b) * (
            self.rng.standard_normal(3)
        )
        self._wind(dt_s)
        self._battery(dt_s, flying, accel_demand_m_s2)
        return events

    @property
    def has_position(self) -> bool:
        """Whether the estimate is good enough to publish a local position."""
        return self.est_valid and self.pos_var < 1.0 and self.vel_var < 1.0

    # --------------------------------------------------------------- wind
    def _wind(self, dt_s: float) -> None:
        p = self.params
        turb = max(p["SIM_WIND_TURB"], 0.0)
        if turb > 0:
            a = math.exp(-dt_s / WIND_TAU_S)
            self.wind_gust_ned_m_s = a * self.wind_gust_ned_m_s + turb * math.sqrt(1 - a * a) * (
                self._aux_rng.standard_normal(3) * np.array([1.0, 1.0, 1.0 / 3.0])
            )
        else:
            self.wind_gust_ned_m_s = np.zeros(3)
        spd = p["SIM_WIND_SPD"]
        frm = math.radians(p["SIM_WIND_DIR"])
        mean = np.array([-spd * math.cos(frm), -spd * math.sin(frm), 0.0])
        self.wind_ned_m_s = mean + self.wind_gust_ned_m_s

    # ------------------------------------------------------------ battery
    def _battery(self, dt_s: float, flying: bool, accel_demand_m_s2: float) -> None:
        p = self.params
        self.current_a = 12.0 + 4.0 * accel_demand_m_s2 if flying else 0.5
        self.consumed_mah += self.current_a * dt_s / 3.6
        cap = max(p["BATT_CAPACITY"], 1.0)
        rest = p["SIM_BATT_VOLTAGE"] * (1.0 - 0.15 * min(self.consumed_mah / cap, 1.0))
        self.voltage_v = rest - BATT_R_OHM * self.current_a

    @property
    def remaining_pct(self) -> int:
        """Battery remaining, % of BATT_CAPACITY."""
        cap = max(self.params["BATT_CAPACITY"], 1.0)
        return int(max(0.0, min(100.0, 100.0 * (1.0 - self.consumed_mah / cap))))
