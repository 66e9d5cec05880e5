"""Configuration of the simulated world, actors, camera and vehicle (scenario sections)."""

from __future__ import annotations

from dataclasses import dataclass, field

from chasecam.schema import ConfigError, param

COLOURS_BGR: dict[str, tuple[int, int, int]] = {
    "red": (40, 30, 200),
    "blue": (190, 80, 30),
    "yellow": (40, 210, 230),
    "white": (235, 235, 235),
    "black": (30, 30, 30),
    "orange": (20, 120, 240),
    "green": (60, 160, 40),
    "grey": (128, 128, 128),
    "purple": (140, 40, 120),
    "cyan": (200, 190, 40),
    "pink": (170, 110, 235),
    "brown": (40, 70, 110),
}

MOTIONS = ("walker", "runner", "cyclist", "skier", "car", "crosser", "recorded", "static")
HEADS = ("skin", *COLOURS_BGR)  # a bare head, or a helmet, cap or hair of that colour
SHAPES = ("auto", "person", "cyclist", "skier", "car", "box")
MARKER_DICTS = ("4X4_50", "5X5_100", "APRILTAG_36h11")


@dataclass(frozen=True)
class HomeConfig:
    """Where the vehicle boots (the origin of local NED)."""

    lat_deg: float = param(-31.9804, unit="deg", lo=-90.0, hi=90.0, doc="Home latitude.")
    lon_deg: float = param(115.8175, unit="deg", lo=-180.0, hi=180.0, doc="Home longitude.")
    alt_amsl_m: float = param(20.0, unit="m", lo=-500.0, hi=9000.0, doc="Home altitude AMSL.")
    heading_deg: float = param(0.0, unit="deg", lo=-360.0, hi=360.0, doc="Initial heading.")


@dataclass(frozen=True)
class RecordedTrackConfig:
    """A real track from the Stanford Drone Dataset that an actor follows."""

    video: str = param("deathCircle/video2", doc="SDD scene/video, e.g. deathCircle/video2.")
    track_id: int = param(
        -1, lo=-1, hi=100000, doc="Annotation track id; -1 picks the longest track of the label."
    )
    label: str = param(
        "Biker",
        choices=("Pedestrian", "Biker", "Skater", "Cart", "Car", "Bus"),
        doc="Label used when track_id is -1.",
    )


@dataclass(frozen=True)
class ActorConfig:
    """One moving actor: the subject or a look-alike."""

    motion: str = param("walker", choices=MOTIONS, doc="Motion model.")
    shape: str = param("auto", choices=SHAPES, doc="Body shape; auto picks it from the motion.")
    speed_m_s: float = param(1.5, unit="m/s", lo=0.0, hi=40.0, doc="Cruise speed.")
    speed_spread_m_s: float = param(
        0.0, unit="m/s", lo=0.0, hi=20.0, doc="Cruise speed varies by up to this much at each turn."
    )
    accel_m_s2: float = param(1.5, unit="m/s/s", lo=0.1, hi=10.0, doc="Largest speed-up.")
    brake_m_s2: float = param(3.0, unit="m/s/s", lo=0.1, hi=10.0, doc="Largest braking.")
    lateral_accel_m_s2: float = param(
        3.0,
        unit="m/s/s",
        lo=0.1,
        hi=15.0,
        doc="Road followers slow down to keep under this in bends.",
    )
    turn_interval_s: float = param(
        5.0, unit="s", lo=0.5, hi=600.0, doc="Mean time between random turns."
    )
    turn_max_deg: float = param(60.0, unit="deg", lo=0.0, hi=180.0, doc="Largest random turn.")
    turn_rate_deg_s: float = param(45.0, unit="deg/s", lo=1.0, hi=720.0, doc="Turning rate.")
    carve_deg: float = param(
        45.0,
        unit="deg",
        lo=0.0,
        hi=80.0,
        doc="Skier: largest angle between the carve and the fall line.",
    )
    carve_period_s: float = param(4.0, unit="s", lo=1.0, hi=30.0, doc="Skier: one S-turn.")
    start_n_m: float = param(15.0, unit="m", lo=-5000.0, hi=5000.0, doc="Start, north of home.")
    start_e_m: float = param(0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Start, east of home.")
    start_road_m: float = param(
        0.0, unit="m", lo=0.0, hi=100000.0, doc="Cyclist/car: start this far along the road."
    )
    heading_deg: float = param(0.0, unit="deg", lo=-360.0, hi=360.0, doc="Initial heading.")
    shirt: str = param(
        "red",
        choices=tuple(COLOURS_BGR),
        doc="Shirt colour (a car's body, a bike's frame uses trousers).",
    )
    trousers: str = param("blue", choices=tuple(COLOURS_BGR), doc="Trouser colour.")
    head: str = param(
        "skin",
        choices=HEADS,
        doc="Head: skin (bare), or the colour of a helmet, cap or hair (what tells two "
        "people in the same shirt apart).",
    )
    on_road: bool = param(
        False, doc="Walker or runner: follow the world's road (as cyclists and cars do)."
    )
    lane_m: float = param(
        0.0,
        unit="m",
        lo=-10.0,
        hi=10.0,
        doc="Road followers: ride this far right of the road's centre line (left < 0).",
    )
    gap_m: float = param(
        0.0,
        unit="m",
        lo=0.0,
        hi=200.0,
        doc="Road followers: keep at least this far behind the road user ahead in the same "
        "lane (slowing to its speed), or overtake it (``overtake``); 0: ride through.",
    )
    overtake: bool = param(
        False,
        doc="Road followers with a gap: pass a slower road user ahead, moving out by "
        "overtake_offset_m while beside it, and back in once it is gap_m behind.",
    )
    overtake_offset_m: float = param(
        1.5,
        unit="m",
        lo=0.3,
        hi=10.0,
        doc="Road followers: how far left of its lane it passes another.",
    )
    carve_axis_deg: float = param(
        0.0,
        unit="deg",
        lo=-90.0,
        hi=90.0,
        doc="Skier: the carve's centre line from the fall line (0: straight down; ±70: "
        "traversing across the slope, crossing others' lines).",
    )
    height_m: float = param(1.75, unit="m", lo=0.5, hi=2.5, doc="Standing height.")
    height_spread_m: float = param(
        0.0,
        unit="m",
        lo=0.0,
        hi=0.5,
        doc="Standard deviation of the actor's height, drawn once per run (people differ: "
        "adult stature varies by about 0.07 m).",
    )
    width_m: float = param(0.5, unit="m", lo=0.1, hi=3.0, doc="Shoulder (or car) width.")
    depth_m: float = param(0.3, unit="m", lo=0.1, hi=6.0, doc="Chest depth (or car length).")
    roam_radius_m: float = param(
        120.0, unit="m", lo=5.0, hi=5000.0, doc="Turns back toward home beyond this range."
    )
    cross_pass_m: float = param(
        12.0,
        unit="m",
        lo=2.0,
        hi=200.0,
        doc="Crosser: walk on this far past the subject, then turn back.",
    )
    cross_miss_min_m: float = param(
        0.7,
        unit="m",
        lo=0.0,
        hi=20.0,
        doc="Crosser: closest it passes the subject, centre to centre (people keep their "
        "bodies apart: shoulders are 0.5 m wide; 0 walks through the subject).",
    )
    cross_miss_max_m: float = param(
        2.0,
        unit="m",
        lo=0.0,
        hi=20.0,
        doc="Crosser: farthest it passes; each crossing draws its miss distance uniformly "
        "between the two and passes ahead or behind at random.",
    )
    start_s: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=3600.0,
        doc="Crosser: walks at random until this time, then crosses.",
    )
    personal_radius_m: float = param(
        0.7,
        unit="m",
        lo=0.0,
        hi=10.0,
        doc="Walker, runner, crosser: keeps at least this far from every other actor, centre "
        "to centre (more from a car or bike by its extra size), steering and slowing around "
        "predicted collisions; a crosser passes the subject at its drawn miss all the same; "
        "0 walks through people.",
    )
    avoid_horizon_s: float = param(
        4.0,
        unit="s",
        lo=0.5,
        hi=30.0,
        doc="Walker, runner, crosser: how far ahead a predicted collision makes it steer.",
    )
    marker_id: int = param(-1, lo=-1, hi=586, doc="Fiducial id worn on the back; -1 none.")
    marker_dict: str = param("4X4_50", choices=MARKER_DICTS, doc="Fiducial family (cv2.aruco).")
    marker_size_m: float = param(0.25, unit="m", lo=0.05, hi=1.0, doc="Fiducial side length.")
    track: RecordedTrackConfig = field(default_factory=RecordedTrackConfig)
    is_subject: bool = param(True, doc="Whether this actor is the one to film.")
    kind: str = param("", doc="Class label in ground truth; default: the motion model's name.")

    def __post_init__(self) -> None:
        if self.cross_miss_min_m > self.cross_miss_max_m:
            raise ConfigError(
                f"actors[].cross_miss_min_m: {self.cross_miss_min_m} m is more than "
                f"cross_miss_max_m ({self.cross_miss_max_m} m); set min ≤ max"
            )


@dataclass(frozen=True)
class TreesConfig:
    """Trees scattered at random (the world's RNG) over a disc about a centre."""

    count: int = param(0, lo=0, hi=2000, doc="Number of trees.")
    radius_m: float = param(60.0, unit="m", lo=1.0, hi=2000.0, doc="Disc radius.")
    centre_n_m: float = param(0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Disc centre north.")
    centre_e_m: float = param(0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Disc centre east.")
    height_m: float = param(7.0, unit="m", lo=1.0, hi=40.0, doc="Mean tree height.")
    canopy_radius_m: float = param(2.2, unit="m", lo=0.3, hi=15.0, doc="Mean canopy radius.")
    clear_radius_m: float = param(
        4.0, unit="m", lo=0.0, hi=500.0, doc="No trees within this distance of home (take-off)."
    )
    at_ne_m: list[tuple[float, float]] = param(
        default_factory=list, unit="m", doc="Extra trees at these (north, east) positions."
    )


@dataclass(frozen=True)
class RoadConfig:
    """A road: a closed winding loop (radius R + wobble·sin(lobes·θ) about a centre), or
    an open trail of straight legs joined by hairpin switchbacks."""

    kind: str = param(
        "none",
        choices=("none", "loop", "trail"),
        doc="none; loop: a closed winding loop; trail: an open trail with switchbacks (road "
        "users turn round at its ends).",
    )
    radius_m: float = param(100.0, unit="m", lo=10.0, hi=140.0, doc="Mean loop radius.")
    wobble_m: float = param(10.0, unit="m", lo=0.0, hi=40.0, doc="Radial wobble amplitude.")
    lobes: int = param(5, lo=0, hi=20, doc="Wobbles per lap.")
    width_m: float = param(4.0, unit="m", lo=1.0, hi=20.0, doc="Road width.")
    centre_n_m: float = param(
        0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Loop centre (trail: its start), north."
    )
    centre_e_m: float = param(
        -100.0, unit="m", lo=-5000.0, hi=5000.0, doc="Loop centre (trail: its start), east."
    )
    legs: int = param(4, lo=1, hi=50, doc="Trail: straight legs (switchbacks: legs − 1).")
    leg_length_m: float = param(80.0, unit="m", lo=5.0, hi=2000.0, doc="Trail: length of a leg.")
    switchback_radius_m: float = param(
        8.0, unit="m", lo=2.0, hi=200.0, doc="Trail: hairpin radius (legs lie 2 r apart)."
    )
    heading_deg: float = param(
        90.0,
        unit="deg",
        lo=-360.0,
        hi=360.0,
        doc="Trail: direction of the first leg, from north; the next leg lies to its left.",
    )


@dataclass(frozen=True)
class SddConfig:
    """Where the Stanford Drone Dataset annotations are and how their scene is placed."""

    data_dir: str = param(
        "",
        doc="Folder holding estimated_scales.yaml and <scene>/<video>/; "
        "empty: ../shared/data/sdd relative to the repository.",
    )
    crowd_video: str = param("", doc="Scene/video whose tracks become crowd actors; empty none.")
    crowd_labels: list[str] = param(
        default_factory=lambda: ["Pedestrian", "Biker"],
        doc="Labels of tracks that become crowd actors.",
    )
    crowd_max: int = param(20, lo=0, hi=200, doc="At most this many crowd actors.")
    crowd_lookalikes: int = param(
        4, lo=0, hi=200, doc="This many crowd actors wear the subject's colours."
    )
    start_s: float = param(0.0, unit="s", lo=0.0, hi=3600.0, doc="Start this far into the video.")
    origin_n_m: float = param(
        0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Where the video's centre lies, north."
    )
    origin_e_m: float = param(
        0.0, unit="m", lo=-5000.0, hi=5000.0, doc="Where the video's centre lies, east."
    )
    rotation_deg: float = param(
        0.0,
        unit="deg",
        lo=-360.0,
        hi=360.0,
        doc="Rotation of the video's 'up' from north, clockwise.",
    )
    smooth_s: float = param(0.5, unit="s", lo=0.0, hi=5.0, doc="Smoothing of annotation jitter.")
    loop: bool = param(
        True,
        doc="Recorded actors walk their track back and forth after its "
        "end, so a short video fills a long scenario.",
    )


@dataclass(frozen=True)
class BeaconConfig:
    """The subject's phone GPS (a beacon): noise, a glitch, dropouts, a bias, a delay."""

    enabled: bool = param(False, doc="The subject carries a phone sending its fix (MAVLink).")
    noise_m: float = param(0.0, unit="m", lo=0.0, hi=100.0, doc="1-σ horizontal noise.")
    rate_hz: float = param(1.0, unit="Hz", lo=0.1, hi=20.0, doc="Fix rate.")
    glitch_start_s: float = param(-1.0, unit="s", lo=-1.0, hi=3600.0, doc="-1: no glitch.")
    glitch_duration_s: float = param(5.0, unit="s", lo=0.0, hi=600.0, doc="Glitch length.")
    glitch_offset_m: float = param(500.0, unit="m", lo=0.0, hi=10000.0, doc="Glitch jump.")
    message: str = param(
        "follow_target",
        choices=("follow_target", "global_position_int"),
        doc="What the phone sends: FOLLOW_TARGET (position and accuracy), or "
        "GLOBAL_POSITION_INT with velocity and course, as QGroundControl's follow-me does "
        "for ArduPilot (and what AP_Mount's SYSID_TARGET needs to point the mount).",
    )
    vel_noise_m_s: float = param(
        0.3, unit="m/s", lo=0.0, hi=10.0, doc="1-σ noise of the phone's velocity (Doppler)."
    )
    dropouts_s: list[tuple[float, float]] = param(
        default_factory=list,
        unit="s",
        lo=0.0,
        hi=1e6,
        doc="[start_s, duration_s] windows in which the phone sends no fix (a tunnel, a "
        "pocket, the app asleep).",
    )
    bias_n_m: float = param(
        0.0, unit="m", lo=-1000.0, hi=1000.0, doc="Constant offset of every fix, north."
    )
    bias_e_m: float = param(
        0.0, unit="m", lo=-1000.0, hi=1000.0, doc="Constant offset of every fix, east."
    )
    bias_wander_m: float = param(
        0.0,
        unit="m",
        lo=0.0,
        hi=100.0,
        doc="1-σ of a slowly wandering offset (Gauss–Markov, each horizontal axis) on top of "
        "the noise; its own random stream.",
    )
    bias_wander_tau_s: float = param(
        120.0, unit="s", lo=1.0, hi=36000.0, doc="Correlation time of the wandering offset."
    )
    delay_s: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=10.0,
        doc="Fix age when sent: the phone stamps the fix's time (FOLLOW_TARGET.timestamp), "
        "the packet leaves this much later.",
    )
    delay_jitter_s: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=5.0,
        doc="Extra delay of each fix, uniform in [0, this] (its own random stream).",
    )

    def __post_init__(self) -> None:
        for i, (_, d) in enumerate(self.dropouts_s):
            if not d > 0:
                raise ConfigError(
                    f"world.beacon.dropouts_s[{i}]: duration {d} s must be positive "
                    "(entries are [start_s, duration_s])"
                )


@dataclass(frozen=True)
class WorldConfig:
    """Terrain, ground texture, roads, occluders and recorded crowds."""

    terrain: str = param(
        "flat",
        choices=("flat", "slope", "hills", "bumps"),
        doc="Ground shape: flat, a plane slope, rolling hills, or a slope with bumps (moguls).",
    )
    slope_deg: float = param(20.0, unit="deg", lo=0.0, hi=35.0, doc="Slope: inclination.")
    downhill_deg: float = param(
        0.0,
        unit="deg",
        lo=-360.0,
        hi=360.0,
        doc="Slope: azimuth of the fall line (downhill), from north.",
    )
    slope_start_m: float = param(
        0.0,
        unit="m",
        lo=-1000.0,
        hi=1000.0,
        doc="Slope: the ground is at home's height this far down the fall line from home.",
    )
    hills_amplitude_m: float = param(4.0, unit="m", lo=0.0, hi=50.0, doc="Hills: amplitude.")
    hills_wavelength_m: float = param(80.0, unit="m", lo=10.0, hi=2000.0, doc="Hills: wavelength.")
    bumps_amplitude_m: float = param(
        0.6, unit="m", lo=0.0, hi=5.0, doc="Bumps: height of the bumps above and below the slope."
    )
    bumps_wavelength_m: float = param(
        10.0, unit="m", lo=2.0, hi=200.0, doc="Bumps: distance between bumps along the fall line."
    )
    ground: str = param(
        "grass", choices=("grass", "snow", "gravel", "asphalt"), doc="Ground texture."
    )
    road: RoadConfig = field(default_factory=RoadConfig)
    trees: TreesConfig = field(default_factory=TreesConfig)
    sdd: SddConfig = field(default_factory=SddConfig)
    beacon: BeaconConfig = field(default_factory=BeaconConfig)


@dataclass(frozen=True)
class CameraConfig:
    """The gimbal camera as built (the simulator renders with this)."""

    width_px: int = param(640, unit="px", lo=64, hi=4096, doc="Image width.")
    height_px: int = param(480, unit="px", lo=48, hi=4096, doc="Image height.")
    fps: float = param(30.0, unit="Hz", lo=15.0, hi=60.0, doc="Frame rate.")
    hfov_deg: float = param(70.0, unit="deg", lo=10.0, hi=150.0, doc="Horizontal field of view.")
    calibration_file: str = param(
        "",
        doc="OpenCV calibration (camera_matrix, "
        "distortion_coefficients); overrides hfov_deg and k1…k3.",
    )
    k1: float = param(0.0, lo=-1.0, hi=1.0, doc="Radial distortion k1 (OpenCV).")
    k2: float = param(0.0, lo=-1.0, hi=1.0, doc="Radial distortion k2.")
    p1: float = param(0.0, lo=-0.1, hi=0.1, doc="Tangential distortion p1.")
    p2: float = param(0.0, lo=-0.1, hi=0.1, doc="Tangential distortion p2.")
    k3: float = param(0.0, lo=-1.0, hi=1.0, doc="Radial distortion k3.")
    noise_sigma: float = param(3.0, unit="DN", lo=0.0, hi=50.0, doc="Sensor noise, grey levels.")
    raster_edge_px: float = param(
        0.75,
        unit="px",
        lo=0.0,
        hi=2.0,
        doc="Shrink drawn shapes by this much: OpenCV's antialiased fill spreads ~0.75 px past "
        "an edge, so 0.75 makes drawn area equal geometric area; 0 is the walking skeleton's.",
    )
    exposure_change: float = param(
        0.0, lo=0.0, hi=0.8, doc="Auto-exposure swings the gain by up to ±this fraction."
    )
    exposure_interval_s: float = param(
        6.0, unit="s", lo=0.5, hi=600.0, doc="Mean time between exposure changes."
    )
    motion_blur: bool = param(False, doc="Blur along the image motion during the exposure.")
    exposure_s: float = param(0.01, unit="s", lo=0.0001, hi=0.1, doc="Exposure (blur length).")
    drop_pct: float = param(0.0, unit="%", lo=0.0, hi=90.0, doc="Share of frames dropped.")
    jitter_ms: float = param(0.0, unit="ms", lo=0.0, hi=50.0, doc="1-σ frame timing jitter.")
    mount_x_m: float = param(0.0, unit="m", lo=-2.0, hi=2.0, doc="Mount offset forward (FRD).")
    mount_y_m: float = param(0.0, unit="m", lo=-2.0, hi=2.0, doc="Mount offset right (FRD).")
    mount_z_m: float = param(0.0, unit="m", lo=-2.0, hi=2.0, doc="Mount offset down (FRD).")
    mount_pitch_deg: float = param(
        0.0,
        unit="deg",
        lo=-90.0,
        hi=90.0,
        doc="Fixed mount only (vehicle.params MNT1_TYPE: 0, no gimbal): body-frame pitch of "
        "the optical axis, negative down; the view then rolls, pitches and turns with the "
        "airframe. Ignored with a gimbal.",
    )


@dataclass(frozen=True)
class FenceItemConfig:
    """One of the flight controller's fence items, as a user draws it in a ground station
    (the simulated ground station uploads them before the run)."""

    kind: str = param(
        "polygon_inclusion",
        choices=("polygon_inclusion", "polygon_exclusion", "circle_inclusion", "circle_exclusion"),
        doc="The fence item: a polygon or circle to stay inside or outside of.",
    )
    frame: str = param(
        "ned",
        choices=("ned", "latlon"),
        doc="ned: [north, east] metres from home; latlon: [lat, lon] degrees.",
    )
    vertices: list[tuple[float, float]] = param(
        default_factory=list, doc="Polygon vertices (see frame), at least 3."
    )
    centre: tuple[float, float] = param((0.0, 0.0), doc="Circle centre (see frame).")
    radius_m: float = param(20.0, unit="m", lo=0.5, hi=100000.0, doc="Circle radius.")

    def __post_init__(self) -> None:
        if self.kind.startswith("polygon") and len(self.vertices) < 3:
            raise ConfigError(f"vertices: a polygon needs at least 3, got {len(self.vertices)}")


@dataclass(frozen=True)
class VehicleConfig:
    """The simulated vehicle: ArduPilot parameters a user would set for this chase."""

    params: dict[str, float] = param(
        default_factory=dict,
        doc="ArduPilot parameter overrides (name: value, ArduPilot units), "
        "including the fault parameters SIM_GPS1_ENABLE, SIM_GPS1_GLTCH_X/Y/Z, SIM_GPS1_NOISE, "
        "SIM_GPS1_LAG_MS, SIM_WIND_SPD/DIR/TURB, SIM_BATT_VOLTAGE.",
    )
    radio_loss_pct: float = param(
        0.0,
        unit="%",
        lo=0.0,
        hi=100.0,
        doc="Simulated radio: chance that a packet is lost, each way.",
    )
    fence: list[FenceItemConfig] = param(
        default_factory=list,
        doc="The flight controller's fence items (polygons, circles), uploaded with the "
        "mission protocol by the simulated ground station before the run; enforced with "
        "FENCE_ENABLE 1 and FENCE_TYPE bit 4.",
    )
    radio_outages_s: list[tuple[float, float]] = param(
        default_factory=list,
        unit="s",
        lo=0.0,
        hi=1e6,
        doc="Simulated radio: [start, end] windows (simulated s) with no link at all.",
    )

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
                raise ConfigError(f"vehicle.radio_outages_s[{i}]: start {a} must be before end {b}")
