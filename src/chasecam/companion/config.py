"""The companion's configuration: one deployment file (``chasecam fly --config``).

:class:`DeploymentConfig` holds every section a drone's companion needs — the link, the
camera and its mount, the consent keys, and the stages' own configs. It is loaded
strictly like the scenario files (:func:`chasecam.schema.load`): every key has a unit,
a range and a doc line, and ``chasecam config --print`` shows the effective values and
where each came from (file < environment ``CHASECAM_*`` < command line).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from chasecam.control import ConsentConfig
from chasecam.fleet.config import FleetConfig
from chasecam.localisation import GroundConfig
from chasecam.perception.registry import DETECTORS
from chasecam.planning import ChaseConfig, EnvelopeConfig
from chasecam.schema import ConfigError, param
from chasecam.tracking import TrackerConfig
from chasecam.tracking.phone import PhoneConfig

FOLLOW_MODES = ("vision", "beacon", "fc-follow", "fused")


@dataclass(frozen=True)
class CompanionConfig:
    """The companion's own inputs: what it follows by, terrain map, the subject's beacon,
    EKF resets."""

    mode: str = param(
        "vision",
        choices=FOLLOW_MODES,
        doc="What the chase follows: vision (the camera's track of the subject; the phone's "
        "fixes only while the camera sees nothing); beacon (the phone's fixes, as "
        "ArduPilot's AP_Follow would: the GPS follow-me baseline); fc-follow (the flight "
        "controller's own FOLLOW mode with the phone as lead; chasecam only watches); "
        "fused (camera and phone fixes in one track, the phone's offset estimated).",
    )
    terrain_file: str = param(
        "",
        doc="Terrain map (.npz: height_amsl_m, origin_lat_deg, origin_lon_deg, spacing_m); "
        "'world': the simulator surveys the scenario's terrain into one first; empty: flat "
        "ground at home's height.",
    )
    terrain_sigma_m: float = param(
        0.5, unit="m", lo=0.0, hi=50.0, doc="One-sigma height error of the terrain map."
    )
    terrain_spacing_m: float = param(
        5.0, unit="m", lo=0.5, hi=100.0, doc="Grid step of a map surveyed from the world."
    )
    beacon_sysid: int = param(
        0, lo=-1, hi=255, doc="MAVLink system id of the subject's phone; 0 any other; -1 none."
    )
    beacon_h_acc_m: float = param(
        5.0, unit="m", lo=0.1, hi=1000.0, doc="Accuracy assumed for fixes that carry none."
    )
    beacon_gate_prob: float = param(
        0.999, lo=0.5, hi=0.999999, doc="χ² gate of a fix against the subject's prediction."
    )
    beacon_speed_max_m_s: float = param(
        20.0,
        unit="m/s",
        lo=0.5,
        hi=100.0,
        doc="With no recent track, a fix farther from the last good one than this speed "
        "allows (plus 3σ) is refused.",
    )
    split_merged_blobs: bool = param(
        True,
        doc="Cut a colour blob that looks like several people into one detection each "
        "(perception/blobsplit.py; look-alikes in a crowd). Off for a subject wearing a "
        "marker on the shirt: the marker's hole makes the splitter cut the subject itself "
        "(run, seed 1, 40 s: the column rule fired on 125 of 994 blobs, the notch rule on 106).",
    )
    detector: str = param(
        "default",
        doc="Detector from the registry (see chasecam detect --help); default: red colour "
        "blobs with merged-blob splitting.",
    )
    marker_ids: list[int] = param(
        default_factory=lambda: [7], doc="Fiducial detectors: the subject's marker ids."
    )
    marker_size_m: float = param(
        0.36, unit="m", lo=0.02, hi=2.0, doc="Fiducial detectors: the marker's side length."
    )
    position_jump_m: float = param(
        5.0,
        unit="m",
        lo=0.5,
        hi=1000.0,
        doc="A vehicle position step this far beyond its velocity is an EKF reset.",
    )

    gcs_camera: bool = param(
        True,
        doc="Answer ground stations as a MAVLink camera (component 100): camera "
        "information, the video stream, TRACK_POINT/TRACK_RECTANGLE, tracking status.",
    )
    video_stream_uri: str = param(
        "",
        doc="The video a ground station is told to show (an RTSP URL); empty: the web "
        "page's MJPEG when the page runs.",
    )
    follow_target_hz: float = param(
        0.0,
        unit="Hz",
        lo=0.0,
        hi=10.0,
        doc="Send the subject's estimate as FOLLOW_TARGET this often (for a second "
        "vehicle's FOLLOW mode or a ground station's map); 0: never.",
    )
    phone: PhoneConfig = field(default_factory=PhoneConfig)  # the subject's phone

    def __post_init__(self) -> None:
        if self.detector != "default" and self.detector not in DETECTORS:
            raise ConfigError(
                f"detector: {self.detector!r} is not one of default, {', '.join(DETECTORS)}"
            )


@dataclass(frozen=True)
class MountConfig:
    """How the camera sits on the vehicle and how it is pointed."""

    kind: str = param(
        "gimbal",
        choices=("gimbal", "fixed"),
        doc="gimbal: a stabilised gimbal that reports its attitude; fixed: the camera is "
        "rigidly on the frame (the vehicle yaws to frame, the pitch is the boresight's).",
    )
    gimbal_protocol: str = param(
        "v2",
        choices=("v2", "mount_control", "none"),
        doc="v2: Gimbal Protocol v2 (DO_GIMBAL_MANAGER_PITCHYAW); mount_control: the older "
        "DO_MOUNT_CONTROL; none: never command a gimbal.",
    )
    pitch_deg: float = param(
        -35.0,
        unit="deg",
        lo=-90.0,
        hi=30.0,
        doc="Fixed mount: the optical axis' pitch relative to the body, negative down.",
    )
    yaw_deg: float = param(
        0.0, unit="deg", lo=-180.0, hi=180.0, doc="Fixed mount: boresight yaw, right positive."
    )
    roll_deg: float = param(0.0, unit="deg", lo=-180.0, hi=180.0, doc="Fixed mount: roll.")
    lever_arm_frd_m: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0),
        unit="m",
        doc="Camera position from the vehicle's centre, body forward-right-down.",
    )


@dataclass(frozen=True)
class ConnectionConfig:
    """The MAVLink link to the flight controller."""

    url: str = param(
        "udpin:0.0.0.0:14550",
        doc="Connection string: /dev/ttyAMA0,921600 (serial), udpin:0.0.0.0:14550, "
        "udpout:HOST:PORT, tcp:HOST:PORT or tcpin:0.0.0.0:PORT.",
    )
    baud: int = param(57600, lo=1200, hi=12_000_000, doc="Serial baud when the URL gives none.")
    vehicle_sysid: int = param(
        0, lo=0, hi=254, doc="The flight controller's system id; 0: the first autopilot heard."
    )
    signing_key_file: str = param(
        "",
        doc="MAVLink2 signing key file (64 hex digits, 32 bytes, or a passphrase); empty: "
        "unsigned.",
    )
    timesync: bool = param(True, doc="Map the vehicle's clock with TIMESYNC.")
    statustext: bool = param(
        True, doc="Tell the ground station every state change in a STATUSTEXT."
    )


@dataclass(frozen=True)
class CameraSetup:
    """The camera: where its frames come from and its lens."""

    uri: str = param(
        "/dev/video0",
        doc="Camera URI: /dev/video0, v4l2:0, rtsp://…, http://…/camera.mjpg (MJPEG with "
        "X-Timestamp parts), a video file, or 'gst:… ! appsink'.",
    )
    calibration_file: str = param(
        "", doc="Intrinsics and distortion (ROS camera_info or OpenCV YAML); empty: hfov_deg."
    )
    width_px: int = param(640, unit="px", lo=64, hi=8192, doc="Image width without a file.")
    height_px: int = param(480, unit="px", lo=48, hi=8192, doc="Image height without a file.")
    hfov_deg: float = param(
        70.0, unit="deg", lo=10.0, hi=170.0, doc="Horizontal field of view without a file."
    )
    stall_timeout_s: float = param(
        2.0, unit="s", lo=0.2, hi=60.0, doc="A camera silent this long is reported as lost."
    )


@dataclass(frozen=True)
class DeploymentConfig:
    """Everything ``chasecam fly`` needs, in one file."""

    connection: ConnectionConfig = field(default_factory=ConnectionConfig)
    camera: CameraSetup = field(default_factory=CameraSetup)
    mount: MountConfig = field(default_factory=MountConfig)
    consent: ConsentConfig = field(default_factory=ConsentConfig)
    chase: ChaseConfig = field(default_factory=ChaseConfig)
    envelope: EnvelopeConfig = field(default_factory=EnvelopeConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    companion: CompanionConfig = field(default_factory=CompanionConfig)
    fleet: FleetConfig = field(default_factory=FleetConfig)
    log_level: str = param(
        "info", choices=("debug", "info", "warning", "error"), doc="Log level on stderr."
    )
