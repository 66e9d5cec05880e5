"""The subject's phone: its GPS fix sent as MAVLink, as a follow-me app does.

A follow-me app (QGroundControl's, or a dedicated beacon app) sends the phone's position
as FOLLOW_TARGET (msgid 144) from its own MAVLink system id; ArduPilot's FOLLOW mode
takes it from FOLL_SYSID (0: the first other sender). The phone here sends one
FOLLOW_TARGET per fix at ``world.beacon.rate_hz``: the world's beacon fix
(:meth:`chasecam.sim.world.World.beacon_fix_ne_m` — wandering noise and the glitch)
converted to WGS84 with pymap3d, at the phone's height (ground under the fix + where it
is carried), ``est_capabilities`` = POS, and its own accuracy estimate in
``position_cov`` = (eph, epv, 0) m — the receiver's noise, which a glitch does not change
(a glitch is exactly a fix worse than its reported accuracy). ``timestamp`` is the
phone's ms since boot (the simulated time). The packets travel over the scenario's radio.

With ``world.beacon.message: global_position_int`` it sends what QGroundControl's
follow-me sends an ArduPilot vehicle instead: GLOBAL_POSITION_INT with the fix, the
relative altitude, the phone's velocity (the subject's, plus ``vel_noise_m_s`` of
Doppler noise from the phone's own random stream) and its course (above 0.5 m/s).
AP_Follow projects the fix by that velocity, and AP_Mount's SYSID_TARGET (FOLL_OPTIONS
bit 0) points the mount only at GLOBAL_POSITION_INT.
"""

from __future__ import annotations

import math

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.config import BeaconConfig, HomeConfig
from chasecam.sim.world import World

PHONE_SYSID = 42
PHONE_COMPID = mavlink.MAV_COMP_ID_USER1
CARRIED_M = 1.0  # phone height above the ground (a pocket)
MIN_ACC_M = 0.5


class _Packets:
    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.packets.append(bytes(data))


class Phone:
    """The subject's phone.

    Parameters
    ----------
    world : World
        Its beacon fix and terrain.
    home : HomeConfig
        The NED origin.
    cfg : BeaconConfig
        Rate and noise (the reported accuracy).
    sysid : int
        The phone's MAVLink system id.
    rng : numpy.random.Generator, optional
        The phone's own stream (velocity noise); none: a noiseless velocity.
    """

    def __init__(
        self,
        world: World,
        home: HomeConfig,
        cfg: BeaconConfig,
        sysid: int = PHONE_SYSID,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.rng = rng
        self.world = world
        self.home = (home.lat_deg, home.lon_deg, home.alt_amsl_m)
        self.cfg = cfg
        self._sink = _Packets()
        self.mav = mavlink.MAVLink(self._sink, srcSystem=sysid, srcComponent=PHONE_COMPID)
        self._next_s = 1.0 / cfg.rate_hz
        self.sent = 0
        self.last_fix_ne_m: np.ndarray | None = None

    def step(self, t_s: float) -> list[bytes]:
        """Packets the phone sends by ``t_s`` (one FOLLOW_TARGET per due fix)."""
        if t_s + 1e-9 < self._next_s:
            return []
        self._next_s += 1.0 / self.cfg.rate_hz
        fix = self.world.beacon_fix_ne_m()
        if fix is None:
            return []
        self.last_fix_ne_m = fix
        n, e = float(fix[0]), float(fix[1])
        up = self.world.ground_height_m(n, e) + CARRIED_M
        lat, lon, alt = pymap3d.ned2geodetic(n, e, -up, *self.home)
        h = max(self.cfg.noise_m, MIN_ACC_M)
        if self.cfg.message == "global_position_int":
            self._send_gpi(t_s, float(lat), float(lon), float(alt), up)
            out, self._sink.packets = self._sink.packets, []
            self.sent += 1
            return out
        self.mav.follow_target_send(
            int(t_s * 1000),
            1,  # est_capabilities: POS
            int(round(float(lat) * 1e7)),
            int(round(float(lon) * 1e7)),
            float(alt),
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [h, 1.5 * h, 0.0],
            0,
        )
        self.sent += 1
        out, self._sink.packets = self._sink.packets, []
        return out

    def _send_gpi(self, t_s: float, lat: float, lon: float, alt: float, up: float) -> None:
        subj = self.world.subject
        vel = np.zeros(2) if subj is None else np.array(subj.vel_ne_m_s, float)
        if self.rng is not None and self.cfg.vel_noise_m_s > 0:
            vel = vel + self.rng.standard_normal(2) * self.cfg.vel_noise_m_s
        speed = math.hypot(vel[0], vel[1])
        hdg = int(round(math.degrees(math.atan2(vel[1], vel[0])) % 360.0 * 100)) % 36000
        self.mav.global_position_int_send(
            int(t_s * 1000),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            int(round(up * 1000)),
            int(round(vel[0] * 100)),
            int(round(vel[1] * 100)),
            0,
            hdg if speed > 0.5 else 65535,
        )
