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
phone's ms since boot (the simulated time) at the fix. The packets travel over the
scenario's radio.

With ``world.beacon.message: global_position_int`` it sends what QGroundControl's
follow-me sends an ArduPilot vehicle instead: GLOBAL_POSITION_INT with the fix, the
relative altitude, the phone's velocity (the subject's, plus ``vel_noise_m_s`` of
Doppler noise from the phone's own random stream) and its course (above 0.5 m/s).
AP_Follow projects the fix by that velocity, and AP_Mount's SYSID_TARGET (FOLL_OPTIONS
bit 0) points the mount only at GLOBAL_POSITION_INT.

The phone's own faults (``world.beacon``, all off by default, so a scenario without them
sends exactly the fixes it always did):

- dropouts: in each ``[start_s, duration_s]`` window no fix is sent (the world's fix is
  still drawn, so the subject's motion does not depend on the dropouts);
- bias: every fix is offset by the constant (``bias_n_m``, ``bias_e_m``) plus a slowly
  wandering Gauss–Markov offset of σ ``bias_wander_m`` and correlation time
  ``bias_wander_tau_s`` (each horizontal axis);
- delay: the fix is stamped when it is taken, and the packet leaves ``delay_s`` later
  (plus a uniform ``[0, delay_jitter_s]``), so on arrival it is that old.

The wander and the jitter draw from the phone's own stream
(``SeedSequence([seed, PHONE_STREAM])``), so no other random sequence changes.
"""

from __future__ import annotations

import heapq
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
PHONE_STREAM = 0xF0_11E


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
        Rate, noise (the reported accuracy), dropouts, bias and delay.
    sysid : int
        The phone's MAVLink system id.
    seed : int
        The run's seed (the phone's own stream: velocity noise, bias wander, delay jitter).
    """

    def __init__(
        self,
        world: World,
        home: HomeConfig,
        cfg: BeaconConfig,
        sysid: int = PHONE_SYSID,
        seed: int = 0,
    ) -> None:
        self.world = world
        self.home = (home.lat_deg, home.lon_deg, home.alt_amsl_m)
        self.cfg = cfg
        self._sink = _Packets()
        self.mav = mavlink.MAVLink(self._sink, srcSystem=sysid, srcComponent=PHONE_COMPID)
        self._next_s = 1.0 / cfg.rate_hz
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, PHONE_STREAM]))
        self._wander_ne_m = np.zeros(2)
        self._wander_started = False
        self._queue: list[tuple[float, int, bytes]] = []  # (send time s, order, packet)
        self._order = 0
        self.sent = 0
        self.dropped = 0  # fixes not sent (dropouts)
        self.last_fix_ne_m: np.ndarray | None = None  # the last fix taken (sent or queued)
        self.fixes: list[tuple[float, float, np.ndarray]] = []  # (fix s, send s, fix n e m)

    def in_dropout(self, t_s: float) -> bool:
        """Whether ``t_s`` falls in a configured dropout window."""
        return any(a <= t_s < a + d for a, d in self.cfg.dropouts_s)

    def bias_ne_m(self) -> np.ndarray:
        """The phone's current offset (constant + wander), (n, e) m."""
        return np.array([self.cfg.bias_n_m, self.cfg.bias_e_m]) + self._wander_ne_m

    def _advance_wander(self) -> None:
        c = self.cfg
        if c.bias_wander_m <= 0.0:
            return
        if not self._wander_started:  # stationary from the first fix
            self._wander_ne_m = c.bias_wander_m * self.rng.standard_normal(2)
            self._wander_started = True
            return
        phi = math.exp(-1.0 / (c.rate_hz * c.bias_wander_tau_s))
        self._wander_ne_m = phi * self._wander_ne_m + math.sqrt(
            1.0 - phi * phi
        ) * c.bias_wander_m * self.rng.standard_normal(2)

    def step(self, t_s: float) -> list[bytes]:
        """Packets the phone sends by ``t_s`` (one FOLLOW_TARGET per due fix)."""
        if t_s + 1e-9 >= self._next_s:
            self._next_s += 1.0 / self.cfg.rate_hz
            self._take_fix(t_s)
        out = []
        while self._queue and self._queue[0][0] <= t_s + 1e-9:
            out.append(heapq.heappop(self._queue)[2])
            self.sent += 1
        return out

    def _take_fix(self, t_s: float) -> None:
        fix = self.world.beacon_fix_ne_m()
        if fix is None:
            return
        self._advance_wander()
        if self.in_dropout(t_s):
            self.dropped += 1
            return
        c = self.cfg
        fix = fix + self.bias_ne_m()
        self.last_fix_ne_m = fix
        n, e = float(fix[0]), float(fix[1])
        up = self.world.ground_height_m(n, e) + CARRIED_M
        lat, lon, alt = pymap3d.ned2geodetic(n, e, -up, *self.home)
        h = max(c.noise_m, MIN_ACC_M)
        if c.message == "global_position_int":
            self._send_gpi(t_s, float(lat), float(lon), float(alt), up)
        else:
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
        delay = c.delay_s
        if c.delay_jitter_s > 0.0:
            delay += float(self.rng.uniform(0.0, c.delay_jitter_s))
        packets, self._sink.packets = self._sink.packets, []
        for p in packets:
            heapq.heappush(self._queue, (t_s + delay, self._order, p))
            self._order += 1
        self.fixes.append((t_s, t_s + delay, fix.copy()))

    def _send_gpi(self, t_s: float, lat: float, lon: float, alt: float, up: float) -> None:
        subj = self.world.subject
        vel = np.zeros(2) if subj is None else np.array(subj.vel_ne_m_s, float)
        if self.cfg.vel_noise_m_s > 0:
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
