"""The battery off the wire: SYS_STATUS and BATTERY_STATUS into VehicleState."""

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.link.clock_sync import ClockSync
from chasecam.link.telemetry import Telemetry
from chasecam.msgs import topics as T


def _telemetry():
    bus, clock = Bus(), SimClock()
    tel = Telemetry(bus, clock, ClockSync())
    states = []
    bus.subscribe(T.VEHICLE_STATE, states.append)
    tel.home = (-35.0, 149.0, 600.0)
    return tel, states


def _state(tel, states, t_ms):
    tel.handle(mavlink.MAVLink_attitude_message(t_ms, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0))
    tel.handle(
        mavlink.MAVLink_global_position_int_message(
            t_ms, -350000000, 1490000000, 612000, 12000, 0, 0, 0, 0
        )
    )
    return states[-1]


def _sys_status(mv, pct):
    return mavlink.MAVLink_sys_status_message(0, 0, 0, 200, mv, 1200, pct, 0, 0, 0, 0, 0, 0)


def _battery_status(cells_mv, pct, batt_id=0):
    cells = list(cells_mv) + [65535] * (10 - len(cells_mv))
    return mavlink.MAVLink_battery_status_message(batt_id, 0, 1, 32767, cells, 1200, 500, -1, pct)


def test_sys_status_gives_the_remaining_percentage_and_the_voltage():
    tel, states = _telemetry()
    assert math.isnan(_state(tel, states, 100).battery_voltage_v)
    tel.handle(_sys_status(11850, 42))
    s = _state(tel, states, 200)
    assert s.battery_remaining_pct == 42.0 and s.battery_voltage_v == 11.85
    tel.handle(_sys_status(65535, -1))  # unknown
    s = _state(tel, states, 300)
    assert s.battery_remaining_pct == -1.0 and math.isnan(s.battery_voltage_v)


def test_battery_status_of_battery_1_sums_its_cells_and_others_are_ignored():
    tel, states = _telemetry()
    tel.handle(_battery_status([3700, 3710, 3690], 35))
    s = _state(tel, states, 100)
    assert s.battery_remaining_pct == 35.0 and abs(s.battery_voltage_v - 11.1) < 1e-9
    tel.handle(_battery_status([4200, 4200, 4200], 99, batt_id=1))  # a second pack
    s = _state(tel, states, 200)
    assert s.battery_remaining_pct == 35.0 and abs(s.battery_voltage_v - 11.1) < 1e-9
    tel.handle(_battery_status([], 30))
    assert math.isnan(_state(tel, states, 300).battery_voltage_v)
