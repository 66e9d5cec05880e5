"""ArduPilot Copter parameters the simulated vehicle honours, with Copter 4.x defaults.

Every name here is ArduPilot's, in ArduPilot's units (cm/s, cdeg, V…), and every one is
read by the model, so setting it (``--params`` file, scenario ``vehicle.params``,
PARAM_SET) changes behaviour. Values travel as float on the wire (PARAM_VALUE), as
ArduPilot sends them, with the parameter's ArduPilot type in ``param_type``.

SIM_* are the fault-injection parameters of ArduPilot's own simulator (libraries/SITL),
with its meaning: SIM_GPS1_GLTCH_X/Y are glitch offsets in degrees of latitude/longitude,
SIM_GPS1_GLTCH_Z in metres of altitude.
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
    "WPNAV_RADIUS": 200.0,  # cm
    "WP_YAW_BEHAVIOR": 2.0,  # 0 never change, 1/2 face next waypoint / direction of travel
    "PSC_POSXY_P": 1.0,
    "PSC_VELXY_P": 2.0,
    "PSC_VELXY_I": 1.0,
    "PSC_VELXY_D": 0.5,
    "PSC_POSZ_P": 1.0,
    "PSC_VELZ_P": 5.0,
    "PSC_VELXY_IMAX": 1000.0,  # cm/s/s
    "PSC_VELXY_FLTE": 5.0,  # Hz, velocity error filter
    "PSC_VELXY_FLTD": 5.0,  # Hz, velocity derivative filter
    "PSC_JERK_XY": 5.0,  # m/s/s/s
    "PSC_JERK_Z": 5.0,  # m/s/s/s
    # Take-off (takeoff.cpp) and motors (AP_MotorsMulticopter).
    "MOT_SPOOL_TIME": 0.5,  # s, ground idle to full range
    "MOT_THST_HOVER": 0.35,  # hover thrust, 0.125-0.6875
    "TKOFF_SLEW_TIME": 2.0,  # s, throttle ramp from zero to full while taking off
    "TKOFF_THR_MAX": 0.9,  # throttle at which take-off is declared regardless
    "ANGLE_MAX": 3000.0,  # cdeg
    "ATC_SLEW_YAW": 6000.0,  # cdeg/s
    "ATC_ANG_YAW_P": 4.5,
    "ATC_INPUT_TC": 0.15,  # s, attitude input shaping time constant
    "GUID_TIMEOUT": 3.0,  # s
    "DISARM_DELAY": 10.0,  # s
    "ARMING_CHECK": 1.0,
    "RTL_ALT": 1500.0,  # cm
    "RTL_LOIT_TIME": 5000.0,  # ms
    "RTL_SPEED": 0.0,  # cm/s, 0 = WPNAV_SPEED
    "LAND_SPEED": 50.0,  # cm/s (below LAND_ALT_LOW)
    "LAND_ALT_LOW": 1000.0,  # cm
    "PILOT_TKOFF_ALT": 0.0,  # cm
    # Mount (gimbal) limits, degrees.
    "MNT1_TYPE": 1.0,
    "MNT1_PITCH_MIN": -90.0,
    "MNT1_PITCH_MAX": 20.0,
    "MNT1_ROLL_MIN": -30.0,
    "MNT1_ROLL_MAX": 30.0,
    "MNT1_YAW_MIN": -180.0,
    "MNT1_YAW_MAX": 180.0,
    # Fence (AC_Fence).
    "FENCE_ENABLE": 0.0,
    "FENCE_TYPE": 7.0,  # bits: 1 max alt, 2 circle, 4 polygon, 8 min alt
    "FENCE_ACTION": 1.0,  # 0 report, 1 RTL or Land, 2 Land, 3 SmartRTL/RTL, 4 Brake/Land
    "FENCE_ALT_MAX": 100.0,  # m
    "FENCE_ALT_MIN": -10.0,  # m
    "FENCE_RADIUS": 300.0,  # m
    "FENCE_MARGIN": 2.0,  # m
    # Failsafes (Copter events.cpp, ekf_check.cpp, AP_BattMonitor).
    "FS_GCS_ENABLE": 0.0,  # 0 off, 1 RTL, 3 SmartRTL/RTL, 4 SmartRTL/Land, 5 Land, 7 Brake/Land
    "FS_GCS_TIMEOUT": 5.0,  # s
    "FS_EKF_ACTION": 1.0,  # 1 Land, 2 AltHold, 3 Land even in Stabilize
    "FS_EKF_THRESH": 0.8,
    "BATT_MONITOR": 4.0,
    "BATT_CAPACITY": 3300.0,  # mAh
    "BATT_LOW_VOLT": 10.5,  # V
    "BATT_LOW_MAH": 0.0,  # mAh remaining, 0 = off
    "BATT_LOW_TIMER": 10.0,  # s
    "BATT_CRT_VOLT": 0.0,  # V, 0 = off
    "BATT_FS_LOW_ACT": 0.0,  # 0 none, 1 Land, 2 RTL, 3 SmartRTL/RTL, 4 SmartRTL/Land, 7 Brake
    "BATT_FS_CRT_ACT": 0.0,
    # FOLLOW mode (AP_Follow).
    "FOLL_ENABLE": 0.0,
    "FOLL_SYSID": 0.0,  # 0 = the first other vehicle heard
    "FOLL_DIST_MAX": 100.0,  # m
    "FOLL_OFS_TYPE": 0.0,  # 0 NED, 1 relative to the lead's heading
    "FOLL_OFS_X": 0.0,  # m
    "FOLL_OFS_Y": 0.0,  # m
    "FOLL_OFS_Z": 0.0,  # m (down)
    "FOLL_YAW_BEHAVE": 1.0,  # 0 none, 1 face lead, 2 lead's heading, 3 direction of flight
    "FOLL_POS_P": 0.1,  # 1/s
    "FOLL_ALT_TYPE": 1.0,  # 0 AMSL, 1 relative to home
    "FOLL_OPTIONS": 0.0,  # bit 0: the mount follows the lead on entering FOLLOW
    # Simulator (SITL) faults, named as ArduPilot's simulator names them.
    "SIM_GPS1_ENABLE": 1.0,
    "SIM_GPS1_HZ": 5.0,  # Hz
    "SIM_GPS1_LAG_MS": 100.0,  # ms
    "SIM_GPS1_NOISE": 0.3,  # m (one sigma of the slowly wandering position error)
    "SIM_GPS1_NUMSATS": 10.0,
    "SIM_GPS1_GLTCH_X": 0.0,  # deg latitude
    "SIM_GPS1_GLTCH_Y": 0.0,  # deg longitude
    "SIM_GPS1_GLTCH_Z": 0.0,  # m altitude
    "SIM_WIND_SPD": 0.0,  # m/s
    "SIM_WIND_DIR": 180.0,  # deg, direction the wind comes from
    "SIM_WIND_TURB": 0.0,  # m/s, one sigma of the gusts
    "SIM_BATT_VOLTAGE": 12.6,  # V, full-charge voltage
    "SIM_SPEEDUP": 1.0,
    # Telemetry stream rates (Hz) of the stream groups, SRn_* for the channel of serial
    # port n (link n); Copter's defaults are 0: only HEARTBEAT until a client asks.
    **{
        f"SR{n}_{g}": 0.0
        for n in range(3)
        for g in ("EXT_STAT", "POSITION", "EXTRA1", "EXTRA2", "EXTRA3")
    },
}

# ArduPilot's storage type of each integer parameter (MAV_PARAM_TYPE); the rest REAL32.
_INT8 = {
    "SYSID_THISMAV",
    "SYSID_MYGCS",
    "WP_YAW_BEHAVIOR",
    "ARMING_CHECK",
    "MNT1_TYPE",
    "FENCE_ENABLE",
    "FENCE_TYPE",
    "FENCE_ACTION",
    "FS_GCS_ENABLE",
    "FS_EKF_ACTION",
    "BATT_MONITOR",
    "BATT_FS_LOW_ACT",
    "BATT_FS_CRT_ACT",
    "FOLL_ENABLE",
    "FOLL_SYSID",
    "FOLL_OFS_TYPE",
    "FOLL_YAW_BEHAVE",
    "FOLL_ALT_TYPE",
    "FOLL_OPTIONS",
    "SIM_GPS1_ENABLE",
    "SIM_GPS1_HZ",
    "SIM_GPS1_NUMSATS",
    *(
        f"SR{n}_{g}"
        for n in range(3)
        for g in ("EXT_STAT", "POSITION", "EXTRA1", "EXTRA2", "EXTRA3")
    ),
}
_INT16 = {
    "WPNAV_SPEED",
    "WPNAV_SPEED_UP",
    "WPNAV_SPEED_DN",
    "WPNAV_ACCEL",
    "WPNAV_ACCEL_Z",
    "WPNAV_RADIUS",
    "ANGLE_MAX",
    "RTL_LOIT_TIME",
    "RTL_SPEED",
    "LAND_SPEED",
    "LAND_ALT_LOW",
    "PILOT_TKOFF_ALT",
    "SIM_GPS1_LAG_MS",
}
_INT32 = {"RTL_ALT", "BATT_CAPACITY", "BATT_LOW_MAH", "ATC_SLEW_YAW"}


def param_type(name: str) -> int:
    """MAV_PARAM_TYPE of ``name`` as ArduPilot stores it (2 INT8, 4 INT16, 6 INT32, 9 REAL32)."""
    if name in _INT8:
        return 2
    if name in _INT16:
        return 4
    if name in _INT32:
        return 6
    return 9


def merged(overrides: dict[str, float] | None) -> dict[str, float]:
    """Defaults updated by ``overrides``; unknown names are an error naming the parameter."""
    params = dict(DEFAULTS)
    for name, value in (overrides or {}).items():
        if name not in DEFAULTS:
            raise KeyError(
                f"vehicle.params.{name}: not a parameter this vehicle honours "
                f"(known: {', '.join(sorted(DEFAULTS))})"
            )
        params[name] = float(value)
    return params


def read_parm_file(text: str, source: str = "params") -> dict[str, float]:
    """Parse an ArduPilot ``.parm`` file: ``NAME VALUE`` per line (comma or spaces), ``#`` comments.

    Raises
    ------
    ValueError
        Naming the file, the line and what is wrong with it.
    """
    out: dict[str, float] = {}
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 2:
            raise ValueError(f"{source}:{n}: expected 'NAME VALUE', got {raw.strip()!r}")
        name, value = parts
        if name not in DEFAULTS:
            raise ValueError(f"{source}:{n}: {name} is not a parameter this vehicle honours")
        try:
            out[name] = float(value)
        except ValueError:
            raise ValueError(f"{source}:{n}: value of {name} is not a number: {value!r}") from None
        if out[name] != out[name] or abs(out[name]) == float("inf"):
            raise ValueError(f"{source}:{n}: value of {name} must be finite, got {value}")
    return out
