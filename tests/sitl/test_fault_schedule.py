"""``chasecam sitl --scenario``: the scenario's fault schedule is set in flight, over MAVLink."""

from sitl_harness import start_sitl

SCENARIO = """\
name: fault-schedule-test
duration_s: 60
faults:
  - {at_s: 15, param: SIM_GPS1_GLTCH_X, value: 0.0003}
"""


def test_the_scenarios_fault_is_set_at_its_time_and_the_vehicle_reports_the_glitch(tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text(SCENARIO)
    for s in start_sitl(tmp_path, extra=["--scenario", str(path)]):
        g = s.gcs
        assert g.interval(2, 5) == 0  # SYSTEM_TIME, to read the vehicle's clock
        pv = g.wait("PARAM_VALUE", lambda m: m.param_id == "SIM_GPS1_GLTCH_X", timeout=15)
        assert abs(pv.param_value - 0.0003) < 1e-7 and pv.param_index == 65535
        boot_s = g.wait("SYSTEM_TIME").time_boot_ms / 1000.0
        assert 15.0 <= boot_s < 18.0
        g.text("GPS Glitch or Compass error", timeout=10)
