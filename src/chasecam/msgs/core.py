"""The companion's messages (DESIGN §1). Frozen and slotted; arrays checked on creation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs._check import (
    as_array,
    as_array_stack,
    as_symmetric,
    as_symmetric_stack,
    check_finite,
)


@dataclass(frozen=True, slots=True)
class Frame:
    """One camera image.

    Attributes
    ----------
    stamp_s : float
        Exposure time (middle of exposure) on the pipeline's clock, s.
    image : ndarray, shape (H, W, 3), uint8
        BGR image as OpenCV holds it.
    seq : int
        Frame counter of the source; gaps mean dropped frames.
    camera_id : str
        Which camera produced it.
    """

    stamp_s: float
    image: NDArray[np.uint8]
    seq: int
    camera_id: str = "main"

    def __post_init__(self) -> None:
        check_finite(self.stamp_s, "Frame.stamp_s")
        if self.image.ndim != 3 or self.image.shape[2] != 3 or self.image.dtype != np.uint8:
            raise ValueError(
                f"Frame.image: expected (H, W, 3) uint8, got {self.image.shape} {self.image.dtype}"
            )


@dataclass(frozen=True, slots=True)
class VehicleState:
    """The flight controller's estimate of the vehicle, as read off MAVLink.

    Attributes
    ----------
    stamp_s : float
        Pipeline time of the newest sample in this state, s.
    pos_stamp_s, att_stamp_s : float
        Pipeline times of the position and attitude samples, s.
    lat_deg, lon_deg, alt_amsl_m : float
        Geodetic position (WGS84), degrees and metres above mean sea level.
    pos_ned_m : ndarray, shape (3,)
        Position in local NED about home, m.
    vel_ned_m_s : ndarray, shape (3,)
        Velocity in NED, m/s.
    pos_cov_ned_m2 : ndarray, shape (3, 3)
        Covariance of ``pos_ned_m`` (from GPS eph/epv), m².
    roll_rad, pitch_rad, yaw_rad : float
        Attitude, ZYX Euler angles as in MAVLink ATTITUDE.
    att_sigma_rad : float
        One-sigma attitude error assumed for each axis, rad.
    custom_mode : int
        ArduPilot Copter mode number (4 = GUIDED).
    armed, landed : bool
        Arming state; landed per EXTENDED_SYS_STATE.
    gps_fix_type : int
        GPS_RAW_INT fix type (3 = 3-D fix).
    battery_remaining_pct : float
        Battery remaining, % (−1 unknown).
    battery_voltage_v : float
        Battery voltage, V (SYS_STATUS voltage_battery or BATTERY_STATUS cells; NaN unknown).
    system_status : int
        HEARTBEAT system_status (MAV_STATE: 3 standby, 4 active, 5 critical = failsafe).
    ekf_flags : int
        EKF_STATUS_REPORT flags (GPS_GLITCHING 32768, POS_HORIZ_ABS 16, …); −1 not reported.
    ekf_pos_var : float
        EKF_STATUS_REPORT horizontal position variance ratio (> 0.8 bad); 0 not reported.
    landed_state : int
        EXTENDED_SYS_STATE landed_state (1 on ground, 2 in air, 3 taking off, 4 landing);
        0 not reported.
    gps_satellites : int
        GPS_RAW_INT satellites_visible; −1 not reported.
    """

    stamp_s: float
    pos_stamp_s: float
    att_stamp_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    pos_ned_m: NDArray[np.float64]
    vel_ned_m_s: NDArray[np.float64]
    pos_cov_ned_m2: NDArray[np.float64]
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    att_sigma_rad: float
    custom_mode: int
    armed: bool
    landed: bool
    gps_fix_type: int
    battery_remaining_pct: float = -1.0
    system_status: int = 0
    ekf_flags: int = -1
    ekf_pos_var: float = 0.0
    landed_state: int = 0
    gps_satellites: int = -1
    battery_voltage_v: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_ned_m", as_array(self.pos_ned_m, (3,), "pos_ned_m"))
        object.__setattr__(self, "vel_ned_m_s", as_array(self.vel_ned_m_s, (3,), "vel_ned_m_s"))
        object.__setattr__(
            self, "pos_cov_ned_m2", as_symmetric(self.pos_cov_ned_m2, 3, "pos_cov_ned_m2")
        )
        for name in ("stamp_s", "roll_rad", "pitch_rad", "yaw_rad", "att_sigma_rad"):
            check_finite(getattr(self, name), f"VehicleState.{name}")


@dataclass(frozen=True, slots=True)
class GimbalState:
    """Gimbal attitude as reported by GIMBAL_DEVICE_ATTITUDE_STATUS.

    Angles: pitch positive up (−π/2 straight down), roll positive right, yaw positive
    clockwise. ``yaw_in_vehicle_frame`` says whether yaw is relative to the vehicle's
    heading (true for a 2-axis gimbal, whose yaw is the vehicle's) or to north.
    """

    stamp_s: float
    pitch_rad: float
    roll_rad: float
    yaw_rad: float
    yaw_in_vehicle_frame: bool = True
    sigma_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("stamp_s", "pitch_rad", "roll_rad", "yaw_rad", "sigma_rad"):
            check_finite(getattr(self, name), f"GimbalState.{name}")


@dataclass(frozen=True, slots=True)
class Detection:
    """Something a detector found in one frame.

    Attributes
    ----------
    stamp_s : float
        The frame's exposure time, s.
    frame_seq : int
        The frame's sequence number.
    centre_px : ndarray, shape (2,)
        Pixel centre (u right, v down), px.
    cov_px2 : ndarray, shape (2, 2)
        Covariance of ``centre_px``, px².
    box_xywh_px : ndarray, shape (4,)
        Bounding box: left, top, width, height, px.
    score : float
        Detector confidence in [0, 1].
    detector : str
        Name of the detector.
    descriptor : ndarray, shape (D,)
        Appearance descriptor (e.g. a normalised colour histogram); may be empty.
    """

    stamp_s: float
    frame_seq: int
    centre_px: NDArray[np.float64]
    cov_px2: NDArray[np.float64]
    box_xywh_px: NDArray[np.float64]
    score: float
    detector: str
    descriptor: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_px", as_array(self.centre_px, (2,), "centre_px"))
        object.__setattr__(self, "cov_px2", as_symmetric(self.cov_px2, 2, "cov_px2"))
        object.__setattr__(self, "box_xywh_px", as_array(self.box_xywh_px, (4,), "box_xywh_px"))
        object.__setattr__(self, "descriptor", as_array(self.descriptor, (-1,), "descriptor"))
        check_finite(self.score, "Detection.score")


#: The common-mode error sources of an observation (columns of ``Observation.common_ned_m``):
#: the vehicle's position error along three independent directions (columns of the Cholesky
#: factor of its covariance), the camera's yaw, pitch and roll errors, and the tracked
#: point's height error (target height and terrain). Each is a unit-variance Gauss–Markov
#: process in time; the tracker holds their time constants.
COMMON_SOURCES: tuple[str, ...] = (
    "vehicle_pos_1",
    "vehicle_pos_2",
    "vehicle_pos_3",
    "camera_yaw",
    "camera_pitch",
    "camera_roll",
    "target_height",
)


@dataclass(frozen=True, slots=True)
class Observation:
    """A 3-D Gaussian position measurement of something, in local NED.

    Attributes
    ----------
    stamp_s : float
        Time the measurement refers to, s.
    pos_ned_m : ndarray, shape (3,)
        Mean position, NED, m.
    cov_ned_m2 : ndarray, shape (3, 3)
        Covariance, m² (proper: localisation only emits non-singular observations).
    source : str
        "camera", "beacon", "rangefinder", ...
    detection : Detection or None
        The detection it came from, if any.
    common_ned_m : ndarray, shape (3, len(COMMON_SOURCES)), or None
        The common-mode part of the error: column j is the position error, NED m, caused
        by a one-sigma error of common source ``COMMON_SOURCES[j]`` (vehicle position,
        camera attitude, the target's height), errors shared by every observation of a
        frame and correlated from frame to frame. ``cov_ned_m2`` is the *total*
        covariance, so ``cov_ned_m2 − L Lᵀ`` (L = this matrix) is the independent part.
        None (the default) means no common-mode part: all of the error is independent.
    extent_m : float
        How large the detection's box is at the point's range: its longer side, m (NaN:
        no box, or not a camera observation). The tracker's size consistency.
    """

    stamp_s: float
    pos_ned_m: NDArray[np.float64]
    cov_ned_m2: NDArray[np.float64]
    source: str
    detection: Detection | None = None
    common_ned_m: NDArray[np.float64] | None = None
    extent_m: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_ned_m", as_array(self.pos_ned_m, (3,), "pos_ned_m"))
        object.__setattr__(self, "cov_ned_m2", as_symmetric(self.cov_ned_m2, 3, "cov_ned_m2"))
        check_finite(self.stamp_s, "Observation.stamp_s")
        if self.common_ned_m is not None:
            L = as_array(self.common_ned_m, (3, len(COMMON_SOURCES)), "common_ned_m")
            object.__setattr__(self, "common_ned_m", L)


@dataclass(frozen=True, slots=True)
class Track:
    """A tracked object's 6-state estimate (position, velocity) in NED.

    Attributes
    ----------
    stamp_s : float
        Time of the estimate, s.
    track_id : int
        Identity, stable over the track's life.
    state : ndarray, shape (6,)
        [n, e, d, vn, ve, vd], m and m/s.
    cov : ndarray, shape (6, 6)
        Full covariance of ``state`` (position–velocity correlations kept).
    status : str
        "tentative", "confirmed" or "coasting".
    is_subject : bool
        Whether this is the track the drone is filming.
    box_xywh_px : ndarray, shape (4,), optional
        The image box (x, y, w, h, px) of the detection that updated the track at
        ``stamp_s``; None when no detection with a box updated it then (coasting, or
        updated by a beacon fix).
    """

    stamp_s: float
    track_id: int
    state: NDArray[np.float64]
    cov: NDArray[np.float64]
    status: str
    is_subject: bool = False
    box_xywh_px: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", as_array(self.state, (6,), "state"))
        object.__setattr__(self, "cov", as_symmetric(self.cov, 6, "cov"))
        if self.box_xywh_px is not None:
            object.__setattr__(self, "box_xywh_px", as_array(self.box_xywh_px, (4,), "box_xywh_px"))

    @classmethod
    def many(
        cls,
        stamp_s: float,
        track_ids: list[int],
        states: NDArray[np.float64],
        covs: NDArray[np.float64],
        statuses: list[str],
        is_subject: list[bool],
        boxes_px: NDArray[np.float64] | None = None,
    ) -> tuple[Track, ...]:
        """N tracks from stacked arrays: states (N, 6), covs (N, 6, 6), and N ids,
        statuses and subject flags; ``boxes_px`` (N, 4), a NaN row for none, gives each
        track's ``box_xywh_px``. The arrays get the checks of the constructor once
        for the whole stack (a tracker's step emits every live track at once), then
        each message holds read-only rows of the checked copies."""
        st = as_array_stack(states, (6,), "state")
        cv = as_symmetric_stack(covs, 6, "cov")
        if not len(st) == len(cv) == len(track_ids) == len(statuses) == len(is_subject):
            raise ValueError(
                f"Track.many: {len(st)} states, {len(cv)} covs, {len(track_ids)} ids, "
                f"{len(statuses)} statuses and {len(is_subject)} subject flags; give N of each"
            )
        # the slots' own setters (what the frozen dataclass's __init__ does, minus the
        # per-message checks just done for the stack): a tenth of the constructor's cost
        s_t, s_id, s_x, s_p, s_st, s_su, s_b = _TRACK_SLOT_SETTERS
        boxes: list[NDArray[np.float64] | None] = [None] * len(st)
        if boxes_px is not None:
            b = np.array(boxes_px, dtype=np.float64).reshape(-1, 4)
            if len(b) != len(st):
                raise ValueError(f"Track.many: {len(st)} states but {len(b)} boxes")
            b.setflags(write=False)
            boxes = [row if np.isfinite(row).all() else None for row in b]
        new = object.__new__
        out = []
        for tid, x, p, status, subj, box in zip(
            track_ids, list(st), list(cv), statuses, is_subject, boxes, strict=True
        ):
            t = new(cls)
            s_t(t, stamp_s)
            s_id(t, tid)
            s_x(t, x)
            s_p(t, p)
            s_st(t, status)
            s_su(t, subj)
            s_b(t, box)
            out.append(t)
        return tuple(out)

    @property
    def pos_ned_m(self) -> NDArray[np.float64]:
        """Position part of the state, m."""
        return self.state[:3]

    @property
    def vel_ned_m_s(self) -> NDArray[np.float64]:
        """Velocity part of the state, m/s."""
        return self.state[3:]


_TRACK_SLOT_SETTERS = tuple(
    Track.__dict__[n].__set__
    for n in ("stamp_s", "track_id", "state", "cov", "status", "is_subject", "box_xywh_px")
)


@dataclass(frozen=True, slots=True)
class Vantage:
    """Where the camera should be: the planner's wish, before the safety envelope."""

    stamp_s: float
    pos_ned_m: NDArray[np.float64]
    yaw_rad: float
    gimbal_pitch_rad: float
    target_ned_m: NDArray[np.float64]
    mode: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_ned_m", as_array(self.pos_ned_m, (3,), "pos_ned_m"))
        object.__setattr__(self, "target_ned_m", as_array(self.target_ned_m, (3,), "target_ned_m"))
        check_finite(self.yaw_rad, "Vantage.yaw_rad")
        check_finite(self.gimbal_pitch_rad, "Vantage.gimbal_pitch_rad")


@dataclass(frozen=True, slots=True)
class Setpoint:
    """A guided-mode target for the flight controller, already inside the envelope.

    ``pos_ned_m`` is local NED about home; the link converts it to the wire frame.
    ``source_stamp_s`` is the capture time of the camera frame whose tracks the target was
    planned from (None when it was not planned from a frame): the link sends it as the
    message's ``time_boot_ms`` on the vehicle's clock, so the receiver can measure the
    frame-to-setpoint delay. Construction rejects non-finite values: nothing non-finite
    can reach the link.
    """

    stamp_s: float
    pos_ned_m: NDArray[np.float64]
    yaw_rad: float | None = None
    vel_ned_m_s: NDArray[np.float64] | None = None
    source_stamp_s: float | None = None
    velocity_only: bool = False  # fly vel_ned_m_s alone (guided velocity control);
    # pos_ned_m is then where that velocity leads within the envelope's look-ahead

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_ned_m", as_array(self.pos_ned_m, (3,), "pos_ned_m"))
        if self.vel_ned_m_s is not None:
            object.__setattr__(self, "vel_ned_m_s", as_array(self.vel_ned_m_s, (3,), "vel_ned_m_s"))
        if self.yaw_rad is not None:
            check_finite(self.yaw_rad, "Setpoint.yaw_rad")


@dataclass(frozen=True, slots=True)
class GimbalCommand:
    """Gimbal target: pitch earth-frame (positive up), yaw relative to the vehicle."""

    stamp_s: float
    pitch_rad: float
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        check_finite(self.pitch_rad, "GimbalCommand.pitch_rad")
        check_finite(self.yaw_rad, "GimbalCommand.yaw_rad")


@dataclass(frozen=True, slots=True)
class SupervisorState:
    """The supervisor's state machine state and why it is there."""

    stamp_s: float
    state: str
    reason: str = ""
    subject_track_id: int | None = None


@dataclass(frozen=True, slots=True)
class Event:
    """Something worth telling the operator: failsafes, lost subject, camera trouble.

    ``severity`` is one of "info", "warning", "error".
    """

    stamp_s: float
    kind: str
    text: str
    severity: str = "info"


@dataclass(frozen=True, slots=True)
class DetectionSet:
    """All detections of one frame (possibly none: a missed detection is a value too)."""

    stamp_s: float
    frame_seq: int
    detections: tuple[Detection, ...]
    width_px: int = 0
    height_px: int = 0


@dataclass(frozen=True, slots=True)
class ObservationSet:
    """All observations made from one frame (or one beacon fix)."""

    stamp_s: float
    observations: tuple[Observation, ...]
    rejected: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class TrackSet:
    """Every live track at one time."""

    stamp_s: float
    tracks: tuple[Track, ...]

    def subject(self) -> Track | None:
        """The track marked as the subject, if any."""
        return next((t for t in self.tracks if t.is_subject), None)


@dataclass(frozen=True, slots=True)
class CommandRequest:
    """Ask the link to command the flight controller.

    ``kind``: "set_mode" (value = Copter mode number), "arm", "disarm", "takeoff"
    (value = altitude above home, m), "land", "rtl", "set_param" (``name`` = the
    parameter, value = its new value; accepted once the vehicle's PARAM_VALUE echoes it).
    """

    stamp_s: float
    kind: str
    value: float = 0.0
    name: str = ""


@dataclass(frozen=True, slots=True)
class CommandResult:
    """The outcome of a :class:`CommandRequest`: accepted, refused (MAV_RESULT) or timed out."""

    stamp_s: float
    kind: str
    accepted: bool
    result: int | None
    text: str = ""


@dataclass(frozen=True, slots=True)
class BeaconFix:
    """A GPS fix of the subject's own device (phone, watch, tracker).

    ``h_acc_m`` / ``v_acc_m`` are the receiver's one-sigma horizontal and vertical
    accuracies. ``stamp_s`` is when the fix arrived; ``device_time_s`` is the time the
    device stamped on it (its own clock, e.g. s since its boot; NaN when it sends none):
    only differences between fixes mean anything, since the device's clock is not ours.
    """

    stamp_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    h_acc_m: float
    v_acc_m: float
    source: str = "beacon"
    vel_ned_m_s: tuple[float, float, float] | None = None  # as the device reports it
    heading_rad: float | None = None  # the device's heading, when it reports one
    device_time_s: float = math.nan


@dataclass(frozen=True, slots=True)
class RangeReading:
    """A rangefinder return along the camera's optical axis.

    ``sigma_m`` is the range noise; ``beam_half_angle_rad`` the beam's half width.
    """

    stamp_s: float
    range_m: float
    sigma_m: float
    beam_half_angle_rad: float
