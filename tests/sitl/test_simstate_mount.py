"""On the wire: SIMSTATE in EXTRA1 and SIM_STATE by interval; no gimbal with MNT1_TYPE 0."""

from __future__ import annotations

import math

from sitl_harness import start_sitl

ACCEPTED, FAILED = 0, 4


def test_simstate_streams_with_attitude_and_agrees_with_the_published_estimate(shared_sitl):
    g = shared_sitl.gcs
    g.conn.mav.request_data_stream_send(1, 1, 10, 10, 1)  # MAV_DATA_STREAM_EXTRA1 at 10 Hz
    ss = g.wait("SIMSTATE", timeout=10)
    att = g.wait("ATTITUDE")
    assert g.command(511, 33, 1e5) == ACCEPTED
    assert g.command(511, 108, 1e5) == ACCEPTED  # SIM_STATE: in no group, by interval
    gpi = g.wait("GLOBAL_POSITION_INT")
    st = g.wait("SIM_STATE")
    # the truth and the EKF's estimate differ by the estimate's small errors only
    assert abs(ss.roll - att.roll) < math.radians(1) and abs(ss.pitch - att.pitch) < math.radians(1)
    assert abs(math.remainder(ss.yaw - att.yaw, 2 * math.pi)) < math.radians(2)
    assert abs(ss.lat - gpi.lat) < 300 and abs(ss.lng - gpi.lon) < 300  # degE7: ~3 m
    assert abs(ss.zacc + 9.80665) < 0.5  # on the ground: −g along body z
    assert abs(st.lat_int - ss.lat) < 300 and abs(st.alt - gpi.alt * 1e-3) < 3.0
    g.conn.mav.request_data_stream_send(1, 1, 10, 0, 0)  # EXTRA1 off again
    assert g.command(511, 108, -1) == ACCEPTED


def test_with_mnt1_type_0_no_gimbal_status_is_on_the_wire_and_gimbal_commands_fail(tmp_path):
    gen = start_sitl(tmp_path, params={"MNT1_TYPE": 0})
    s = next(gen)
    try:
        g = s.gcs
        assert g.command(511, 285, 2e4) == ACCEPTED  # asked for at 50 Hz
        assert g.command(512, 285) == FAILED  # REQUEST_MESSAGE: nothing to send
        assert g.command(1000, -30, 0, math.nan, math.nan, 0) == FAILED
        assert g.command(205, -30, 0, 0, 0, 0, 0, 2) == FAILED
        g.none_within("GIMBAL_DEVICE_ATTITUDE_STATUS", timeout=1.0)
        g.none_within("MOUNT_STATUS", timeout=0.2)
    finally:
        gen.close()
