"""Configuration of the simulated world, actors, camera and vehicle (scenario sections)."""

from __future__ import annotations

from dataclasses import dataclass

from chasecam.schema import ConfigError, param

COLOURS_BGR: dict[str, tuple[int, int, int]] = {
    "red": (40, 30, 200),
    "blue": (190, 80, 30),
    "yellow": (40, 210, 230),
    "white": (235, 235, 235),
    "black": (30, 30, 30),
    "orange": (20, 120, 240),
}


@dataclass(frozen=True)
class HomeConfig:
    """Where the vehicle boots (the origin of local NED)."""

    lat_deg: float = param(-31.9804, unit="deg", lo=-90.0, hi=90.0, doc="Home latitude.")
    lon_deg: float = param(115.8175, unit="deg", lo=-180.0, hi=180.0, doc="Home longitude.")
    alt_amsl_m: float = param(20.0, unit="m", lo=-500.0, hi=9000.0, doc="Home altitude AMSL.")
    heading_deg: float = param(0.0, unit="deg", lo=-360.0, hi=360.0, doc="Initial heading.")


@dataclass(frozen=True)
class ActorConfig:
    """One moving actor: the subject or a look-alike."""

    motion: str = param("walker", choices=("walker",), doc="Motion model.")
    speed_m_s: float = param(1.5, unit="m/s", lo=0.0, hi=40.0, doc="Cruise speed.")
    turn_interval_s: float = param(
        5.0, unit="s", lo=0.5, hi=600.0, doc="Mean time between random turns."
    )
    turn_max_deg: float = param(60.0, unit="deg", lo=0.0, hi=180.0, doc="Largest random turn.")
    turn_rate_deg_s: float = param(45.0, unit="deg/s", lo=1.0, hi=720.0, doc="Turning rate.")
    start_n_m: float = param(15.0, unit="m", lo=-5000.0, hi=5000.0, doc="Start, north of home.")
    start_e_m: float = param(0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Start, east of home.")
    heading_deg: float = param(0.0, unit="deg", lo=-360.0, hi=360.0, doc="Initial heading.")
    shirt: str = param("red", choices=tuple(COLOURS_BGR), doc="Shirt colour.")
    trousers: str = param("blue", choices=tuple(COLOURS_BGR), doc="Trouser colour.")
    height_m: float = param(1.75, unit="m", lo=0.5, hi=2.5, doc="Standing height.")
    roam_radius_m: float = param(
        120.0, unit="m", lo=5.0, hi=5000.0, doc="Turns back toward home beyond this range."
    )
    is_subject: bool = param(True, doc="Whether this actor is the one to film.")


@dataclass(frozen=True)
class CameraConfig:
    """The gimbal camera as built (the simulator renders with this)."""

    width_px: int = param(640, unit="px", lo=64, hi=4096, doc="Image width.")
    height_px: int = param(480, unit="px", lo=48, hi=4096, doc="Image height.")
    fps: float = param(30.0, unit="Hz", lo=1.0, hi=120.0, doc="Frame rate.")
    hfov_deg: float = param(70.0, unit="deg", lo=10.0, hi=150.0, doc="Horizontal field of view.")
    noise_sigma: float = param(3.0, unit="DN", lo=0.0, hi=50.0, doc="Sensor noise, grey levels.")


@dataclass(frozen=True)
class VehicleConfig:
    """The simulated vehicle: ArduPilot parameters a user would set for this chase."""

    params: dict[str, float] = param(
        default_factory=dict, doc="ArduPilot parameter overrides (name: value, ArduPilot units), "
        "including the fault parameters SIM_GPS1_ENABLE, SIM_GPS1_GLTCH_X/Y/Z, SIM_GPS1_NOISE, "
        "SIM_GPS1_LAG_MS, SIM_WIND_SPD/DIR/TURB, SIM_BATT_VOLTAGE."
    )
    radio_loss_pct: float = param(0.0, unit="%", lo=0.0, hi=100.0,
                                  doc="Simulated radio: chance that a packet is lost, each way.")
    radio_outages_s: list[tuple[float, float]] = param(
        default_factory=list, unit="s", lo=0.0, hi=1e6, doc="Simulated radio: [start, end] "
        "windows (simulated s) with no link at all.")

    def __post_init__(self) -> None:
        from chasecam.sim.vehicle.params import DEFAULTS

        unknown = sorted(set(self.params) - set(DEFAULTS))
        if unknown:
            raise ConfigError(
                f"vehicle.params.{unknown[0]}: not a parameter the simulated "
                f"vehicle honours (see chasecam/sim/vehicle/params.py)"
            )
        for i, (a, b) in enumerate(self.radio_outages_s):
            if not a < b:
                raise ConfigError(f"vehicle.radio_outages_s[{i}]: start {a} must be before "
                                  f"end {b}")
