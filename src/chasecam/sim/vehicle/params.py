"""ArduPilot Copter parameters the simulated vehicle honours, with Copter 4.x defaults.

Values travel as float on the wire (PARAM_VALUE), as ArduPilot sends them.
"""

from __future__ import annotations

DEFAULTS: dict[str, float] = {
    "SYSID_THISMAV": 1,
    "SYSID_MYGCS": 255,
    # Position controller and navigation limits (AC_PosControl, AC_WPNav).
    "WPNAV_SPEED": 1000.0,  # cm/s
    "WPNAV_SPEED_UP": 250.0,  # cm/s
    "WPNAV_SPEED_DN": 150.0,  # cm/s
    "WPNAV_ACCEL": 250.0,  # cm/s/s
    "WPNAV_ACCEL_Z": 100.0,  # cm/s/s
    "PSC_POSXY_P": 1.0,
    "PSC_VELXY_P": 2.0,
    "PSC_VELXY_I": 1.0,
    "PSC_VELXY_D": 0.5,
    "PSC_POSZ_P": 1.0,
    "PSC_VELZ_P": 5.0,
    "PSC_JERK_XY": 5.0,  # m/s/s/s
    "ANGLE_MAX": 3000.0,  # cdeg
    "ATC_SLEW_YAW": 6000.0,  # cdeg/s
    "ATC_ANG_YAW_P": 4.5,
    "GUID_TIMEOUT": 3.0,  # s
    "DISARM_DELAY": 10.0,  # s
    "RTL_ALT": 1500.0,  # cm
    "LAND_SPEED": 50.0,  # cm/s
    # Mount (gimbal) limits, degrees.
    "MNT1_TYPE": 1.0,
    "MNT1_PITCH_MIN": -90.0,
    "MNT1_PITCH_MAX": 20.0,
    "MNT1_ROLL_MIN": -30.0,
    "MNT1_ROLL_MAX": 30.0,
    # Fence.
    "FENCE_ENABLE": 0.0,
    "FENCE_TYPE": 7.0,
    "FENCE_ACTION": 1.0,
    "FENCE_ALT_MAX": 100.0,
    "FENCE_RADIUS": 300.0,
    "FENCE_MARGIN": 2.0,
    # Simulator (SITL) faults, named as ArduPilot's simulator names them.
    "SIM_GPS1_ENABLE": 1.0,
    "SIM_GPS1_NOISE": 0.3,  # m (one sigma of the slowly wandering position error)
    "SIM_WIND_SPD": 0.0,  # m/s
    "SIM_WIND_DIR": 180.0,  # deg, direction the wind comes from
    "SIM_BATT_VOLTAGE": 12.6,  # V
}


def merged(overrides: dict[str, float] | None) -> dict[str, float]:
    """Defaults updated by ``overrides``; unknown names are an error naming the parameter."""
    params = dict(DEFAULTS)
    for name, value in (overrides or {}).items():
        if name not in DEFAULTS:
            raise KeyError(f"vehicle.params.{name}: not a parameter this vehicle honours")
        params[name] = float(value)
    return params
