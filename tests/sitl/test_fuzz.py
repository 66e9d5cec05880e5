"""Bad input: ≥ 100 000 random and ≥ 100 000 hostile valid-CRC frames, in process.

The vehicle flies a valid GUIDED position target at 12 m throughout; after every burst
it must still be flying that very target (or, for hostile guided setpoints, the hold
ArduPilot answers them with), in GUIDED, airborne, with finite state, and must have sent
a heartbeat in every simulated second. This runs against ``SimVehicle.receive`` for
speed; the process-level tests cover the same code behind sockets.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import Home, SimVehicle
from chasecam.sim.vehicle import modes as M

DT = 0.01
HOME = Home(-35.363261, 149.165230, 584.0, 0.0)
_INT_RANGES = {
    "int8_t": (-128, 127),
    "uint8_t": (0, 255),
    "int16_t": (-32768, 32767),
    "uint16_t": (0, 65535),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
}
_WILD_FLOATS = (math.nan, math.inf, -math.inf, 1e30, -1e30, 3.4e38, -3.4e38, 1e-30)
# SETUP_SIGNING with any key is a *valid* command (it turns signing on); it has its own test.
_SKIP = {"SETUP_SIGNING"}
_SETPOINTS = {"SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"}


class _Sink:
    def __init__(self) -> None:
        self.buf = bytearray()

    def write(self, data: bytes) -> None:
        self.buf.extend(data)


def _wild_value(rng: random.Random, ftype: str, length: int) -> object:
    n = max(length, 1)
    if ftype == "char":
        return rng.randbytes(n)
    if ftype in ("float", "double"):
        vals: list = [rng.choice(_WILD_FLOATS) for _ in range(n)]
    else:
        lo, hi = _INT_RANGES[ftype]
        # unsigned: the top of the range (0 is an ordinary value); signed: either end
        vals = [hi] * n if lo == 0 else [rng.choice((lo, hi)) for _ in range(n)]
    return vals if length else vals[0]


def hostile_message(rng: random.Random, cls: type) -> mavlink.MAVLink_message:
    """A message of ``cls`` with every field at a wild value, addressed to us or to all."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        if name in ("target_system", "target_component"):
            args.append(rng.choice((0, 1)))
        else:
            args.append(_wild_value(rng, ftype, lengths.get(name, 0)))
    return cls(*args)


def _flying_vehicle() -> tuple[SimVehicle, np.ndarray]:
    v = SimVehicle(HOME, np.random.default_rng(7))
    for _ in range(100):
        v.step(DT)
    assert v.set_mode(M.GUIDED)
    v.arm()
    from chasecam.sim.vehicle.commands import takeoff

    assert takeoff(v, 12.0) == 0
    for _ in range(1200):
        v.step(DT)
    sink = _Sink()
    gcs = mavlink.MAVLink(sink, srcSystem=255, srcComponent=190)
    lat, lon, _ = v.geodetic(np.array([40.0, 10.0, 0.0]))
    gcs.set_position_target_global_int_send(
        0, 1, 1, 6, 2552, int(lat * 1e7), int(lon * 1e7), 12.0, 0, 0, 0, 0, 0, 0, 0.5, 0
    )
    v.receive(bytes(sink.buf))
    target = v.target.pos_ned_m.copy()
    assert abs(target[0] - 40.0) < 0.5 and abs(target[2] + 12.0) < 0.1
    return v, target


def _run(v: SimVehicle, frames: list[bytes], per_step: int) -> tuple[int, int]:
    """Feed frames, ``per_step`` per 10 ms step; returns (heartbeats, simulated whole seconds)."""
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    hb_seconds: set[int] = set()
    t0 = v.t_s
    for i in range(0, len(frames), per_step):
        v.receive(b"".join(frames[i : i + per_step]))
        v.step(DT)
        for m in rx.parse_buffer(v.drain()) or []:
            if m.get_type() == "HEARTBEAT":
                hb_seconds.add(int(v.t_s))
    s = v.body.state
    assert np.all(np.isfinite(s.pos_ned_m)) and np.all(np.isfinite(s.vel_ned_m_s))
    assert math.isfinite(s.yaw_rad) and math.isfinite(v.gimbal.pitch_rad)
    return len(hb_seconds), int(v.t_s) - int(t0)


def test_random_frames_leave_the_last_valid_command_flying_and_heartbeats_going():
    rng = np.random.default_rng(11)
    v, target = _flying_vehicle()
    frames = []
    for k in range(100_000):
        n = int(rng.integers(6, 48))
        raw = bytearray(rng.integers(0, 256, n, dtype=np.uint8).tobytes())
        if k % 2 == 0:
            raw[0] = 0xFD if k % 4 == 0 else 0xFE  # looks like a MAVLink start
            if n > 2:
                raw[1] = min(raw[1], n)
        frames.append(bytes(raw))
    hbs, secs = _run(v, frames, per_step=250)
    assert hbs >= secs >= 3
    assert np.array_equal(v.target.pos_ned_m, target)
    assert v.mode == M.GUIDED and v.armed and not v.body.on_ground
    assert v.rx_bad > 0  # the parser did see (and drop) the garbage


def test_hostile_valid_crc_frames_of_every_message_type_change_nothing():
    rng = random.Random(12)
    v, target = _flying_vehicle()
    sink = _Sink()
    enc = mavlink.MAVLink(sink, srcSystem=255, srcComponent=190)
    classes = [
        c
        for c in mavlink.mavlink_map.values()
        if c.msgname not in _SKIP and c.msgname not in _SETPOINTS
    ]
    err0 = np.linalg.norm(v.body.state.pos_ned_m - target)
    frames = []
    while len(frames) < 100_000:
        cls = rng.choice(classes)
        enc.srcSystem = rng.choice((1, 2, 255))
        enc.send(hostile_message(rng, cls))
        frames.append(bytes(sink.buf))
        sink.buf.clear()
    hbs, secs = _run(v, frames, per_step=250)
    assert hbs >= secs >= 3
    assert np.array_equal(v.target.pos_ned_m, target)
    assert v.mode == M.GUIDED and v.armed and not v.body.on_ground
    assert v.rx_count >= 100_000
    # and it is still flying that target: nearer to it than when the fuzz began
    err = np.linalg.norm(v.body.state.pos_ned_m - target)
    assert err < err0 - 5.0


@pytest.mark.parametrize("name", sorted(_SETPOINTS))
def test_hostile_guided_setpoints_are_held_as_ardupilot_does_never_followed(name):
    rng = random.Random(13)
    v, target = _flying_vehicle()
    sink = _Sink()
    enc = mavlink.MAVLink(sink, srcSystem=255, srcComponent=190)
    cls = mavlink.mavlink_map[getattr(mavlink, "MAVLINK_MSG_ID_" + name)]
    frames = []
    for _ in range(10_000):
        enc.send(hostile_message(rng, cls))
        frames.append(bytes(sink.buf))
        sink.buf.clear()
    start = v.body.state.pos_ned_m.copy()
    hbs, secs = _run(v, frames, per_step=50)
    assert hbs >= secs >= 1
    assert v.mode == M.GUIDED and v.armed and not v.body.on_ground
    t = v.target.pos_ned_m
    # the target is the last valid one, or a hold (ModeGuided::init: a zero velocity
    # target, braking to the point where the stop ends): never wild
    if t is None:
        hold = v.target.vel_ned_m_s
        assert hold is not None and np.all(np.isfinite(hold))
        assert np.linalg.norm(v.body.state.pos_ned_m - start) < 20.0
    else:
        assert np.all(np.isfinite(t))
        assert np.array_equal(t, target) or np.linalg.norm(t - start) < 20.0
    assert np.linalg.norm(v.body.state.vel_ned_m_s) < 12.0
