"""SIMSTATE and SIM_STATE carry the simulated vehicle's true state, as ArduPilot's SITL."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import Home, SimVehicle


def _fly(v: SimVehicle) -> None:
    """Lean and turn the airframe as in flight (true state away from the estimate)."""
    s = v.body.state
    s.pos_ned_m[:] = [40.0, -25.0, -12.0]
    s.vel_ned_m_s[:] = [3.0, -1.0, 0.5]
    s.acc_ned_m_s2[:] = [1.0, 0.5, 0.0]
    s.roll_rad, s.pitch_rad, s.yaw_rad, s.yaw_rate_rad_s = 0.1, -0.15, 3.5, 0.4


def test_simstate_and_sim_state_decode_to_the_vehicles_true_state():
    v = SimVehicle(Home(-35.363261, 149.165230, 584.0), np.random.default_rng(0))
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    extra1 = mavlink.MAV_DATA_STREAM_EXTRA1
    v.receive(gcs.request_data_stream_encode(1, 1, extra1, 100, 1).pack(gcs))
    v.receive(gcs.command_long_encode(1, 1, 511, 0, 108, 1e4, 0, 0, 0, 0, 0).pack(gcs))
    v.step(0.01)
    _fly(v)
    v.drain()
    v.body.step = lambda *a, **k: None  # hold the airframe where _fly put it
    v.step(0.01)  # every stream at 100 Hz: one of each now
    msgs = mavlink.MAVLink(None).parse_buffer(v.drain()) or []
    by = {m.get_type(): m for m in msgs}
    assert {"ATTITUDE", "SIMSTATE", "SIM_STATE"} <= set(by)
    s = v.body.state
    lat, lon, alt = v.geodetic(s.pos_ned_m)
    ss, st = by["SIMSTATE"], by["SIM_STATE"]
    yaw = 3.5 - 2 * math.pi  # ±180° as ArduPilot's DCM
    for m in (ss, st):
        assert (m.roll, m.pitch, m.yaw) == pytest.approx((0.1, -0.15, yaw), abs=1e-6)
        assert m.zgyro == pytest.approx(0.4 * math.cos(0.1) * math.cos(-0.15), abs=1e-6)
        # specific force in the body frame: −g along body z when level, here leaning
        f = np.array([m.xacc, m.yacc, m.zacc])
        assert np.linalg.norm(f) == pytest.approx(math.sqrt(1.0 + 0.25 + 9.80665**2), abs=1e-3)
    assert (ss.lat, ss.lng) == (round(lat * 1e7), round(lon * 1e7))
    assert (st.lat_int, st.lon_int) == (round(lat * 1e7), round(lon * 1e7))
    assert st.alt == pytest.approx(alt, abs=1e-3)
    assert (st.vn, st.ve, st.vd) == pytest.approx((3.0, -1.0, 0.5), abs=1e-6)
    w, x, y, z = st.q1, st.q2, st.q3, st.q4
    assert math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) == pytest.approx(yaw, abs=1e-6)
