"""ARDUPILOT.md "Failsafes": inject each fault, check the mode change and the STATUSTEXT.

As in ArduPilot's own autotest (ArduCopter GCSFailsafe, BatteryFailsafe, MaxAltFence,
GPSGlitchLoiter), faults are injected by SIM_* parameters over PARAM_SET or by
withholding the ground station's heartbeat.
"""

from __future__ import annotations

from sitl_harness import start_sitl

RTL, LAND, GUIDED = 6, 9, 4


def _climb(g, vz=-2.0):
    g.conn.mav.set_position_target_local_ned_send(
        0, 1, 1, 1, 3527, 0, 0, 0, 0, 0, vz, 0, 0, 0, 0, 0
    )


def test_gcs_failsafe_switches_to_rtl_and_clears_when_the_gcs_returns(tmp_path):
    for s in start_sitl(tmp_path, params={"FS_GCS_ENABLE": 1}):
        g, c = s.gcs, s.comp
        g.takeoff(10)
        g.heartbeats = False  # the ground station goes quiet; the companion does not
        g.text("GCS Failsafe", timeout=20)
        g.wait_mode(RTL)
        assert g.wait("HEARTBEAT").system_status == 5  # CRITICAL
        g.heartbeats = True
        g.text("GCS Failsafe Cleared", timeout=10)
        c.wait("HEARTBEAT")


def test_gcs_failsafe_is_off_by_default(sitl):
    g = sitl.gcs
    g.takeoff(5)
    g.heartbeats = False
    g.none_within("HEARTBEAT", lambda m: m.custom_mode != GUIDED, timeout=1.5)
    assert not any("GCS Failsafe" in t for t in g.texts)


def test_battery_failsafe_reports_low_voltage_and_rtls(tmp_path):
    params = {"BATT_FS_LOW_ACT": 2, "BATT_LOW_TIMER": 2}
    for s in start_sitl(tmp_path, params=params):
        g = s.gcs
        g.takeoff(10)
        g.param_set("SIM_BATT_VOLTAGE", 10.2)
        text = g.text("Battery 1 is low", timeout=20)
        volts = float(text.split("low ")[1].split("V")[0])
        assert 9.8 < volts < 10.5
        assert " used " in text and text.endswith(" mAh")
        g.wait_mode(RTL)


def test_max_alt_fence_breach_rtls_with_the_fence_text(tmp_path):
    params = {"FENCE_ENABLE": 1, "FENCE_ALT_MAX": 15, "FENCE_TYPE": 3, "FENCE_ACTION": 1}
    for s in start_sitl(tmp_path, params=params):
        g = s.gcs
        g.takeoff(8)
        assert g.interval(162, 2) == 0
        g.wait("FENCE_STATUS", lambda m: m.breach_status == 0)
        for _ in range(30):
            _climb(g)
            if g.wait("GLOBAL_POSITION_INT").relative_alt > 16000:
                break
        g.text("Max Alt fence breached", timeout=10)
        g.wait_mode(RTL)
        st = g.wait("FENCE_STATUS", lambda m: m.breach_status == 1)
        assert st.breach_count >= 1 and st.breach_type == 2  # FENCE_BREACH_MAXALT


def test_circle_fence_breach_text_and_cleared_on_return(tmp_path):
    params = {
        "FENCE_ENABLE": 1,
        "FENCE_RADIUS": 30,
        "FENCE_TYPE": 2,
        "FENCE_ACTION": 1,
        "RTL_ALT": 800,
    }
    for s in start_sitl(tmp_path, params=params, speedup=20):
        g = s.gcs
        g.takeoff(8)
        for _ in range(40):
            g.conn.mav.set_position_target_local_ned_send(
                0, 1, 1, 1, 3527, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0
            )
            if g.wait("GLOBAL_POSITION_INT").lat > 0 and "Circle fence breached" in "".join(
                g.texts
            ):
                break
        g.text("Circle fence breached", timeout=15)
        g.wait_mode(RTL)
        g.text("Fence breach cleared", timeout=30)


def test_gps_loss_trips_the_ekf_failsafe_and_lands(sitl):
    g = sitl.gcs
    g.takeoff(10)
    g.param_set("SIM_GPS1_ENABLE", 0)
    g.text("EKF variance", timeout=30)
    g.wait_mode(LAND, timeout=10)


def test_gps_glitch_is_reported_without_a_mode_change(sitl):
    g = sitl.gcs
    g.takeoff(10)
    assert g.interval(193, 5) == 0
    g.param_set("SIM_GPS1_GLTCH_X", 0.0003)  # ~33 m north, as ArduPilot's glitch test
    g.text("GPS Glitch or Compass error", timeout=15)
    g.wait("EKF_STATUS_REPORT", lambda m: m.flags & 32768, timeout=10)
    assert g.mode() == GUIDED
    g.param_set("SIM_GPS1_GLTCH_X", 0.0)
    g.text("Glitch cleared", timeout=20)
    assert g.mode() == GUIDED
