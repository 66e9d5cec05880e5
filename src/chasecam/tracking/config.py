"""Tracker tuning: every field with its unit, range and meaning (scenario key ``tracker``)."""

from __future__ import annotations

from dataclasses import dataclass

from chasecam.schema import param

SUBJECT_POLICIES = ("oldest", "centre", "phone")


@dataclass(frozen=True)
class TrackerConfig:
    """Multi-target tracker tuning."""

    motion_model: str = param(
        "cv", choices=("cv", "ca"), doc="Motion model: constant velocity or constant acceleration."
    )
    accel_sigma_m_s2: float = param(
        1.5,
        unit="m/s²",
        lo=0.01,
        hi=50.0,
        doc="Process noise: white acceleration σ (CV), or σ of "
        "the acceleration change over 1 s (CA).",
    )
    common_mode: bool = param(
        True,
        doc="Treat the common-mode part of each observation's error (vehicle position, camera "
        "attitude, target height: Observation.common_ned_m) as considered Gauss–Markov "
        "sources (Schmidt filter); false treats all of it as independent from frame to "
        "frame, which is over-confident when frames share their errors.",
    )
    vehicle_position_error_tau_s: float = param(
        30.0,
        unit="s",
        lo=0.1,
        hi=1e6,
        doc="Correlation time of the vehicle's published position error (GPS: tens of s).",
    )
    vehicle_position_error_smoothing_s: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=60.0,
        doc="Time constant with which the autopilot's position estimate follows its GPS "
        "(the simulated EKF: 0.46 s); > 0 models the published position error as that lag "
        "of the GPS error, smooth with a rate, instead of white increments "
        "(models.CommonModeModel); 0: first-order Gauss–Markov.",
    )
    detection_error_white_share: float = param(
        1.0,
        lo=0.0,
        hi=1.0,
        doc="Share of each observation's independent covariance (the detector's claim) "
        "that is new in every frame; the rest is an error of the tracked object's detection "
        "that persists (detection_error_tau_s), carried per track (models.CommonModeModel). "
        "1: all white.",
    )
    detection_error_tau_s: float = param(
        1e4,
        unit="s",
        lo=0.01,
        hi=1e6,
        doc="Correlation time of the persistent part of the detection error.",
    )
    camera_attitude_error_tau_s: float = param(
        3.0,
        unit="s",
        lo=0.01,
        hi=1e6,
        doc="Correlation time of the camera's heading, pitch and roll errors.",
    )
    target_height_error_tau_s: float = param(
        1e4,
        unit="s",
        lo=0.1,
        hi=1e6,
        doc="Correlation time of the tracked point's height error (one person's height: constant).",
    )
    distance: str = param(
        "bhattacharyya",
        choices=("bhattacharyya", "mahalanobis"),
        doc="Association cost between a prediction and an observation.",
    )
    gate_prob: float = param(
        0.999,
        lo=0.5,
        hi=0.999999,
        doc="χ²₃ gate probability on the innovation's Mahalanobis distance.",
    )
    appearance_weight: float = param(
        2.0,
        lo=0.0,
        hi=100.0,
        doc="Weight of the squared Hellinger appearance distance added to the geometric cost.",
    )
    appearance_gate: float = param(
        0.6,
        lo=0.0,
        hi=1.0,
        doc="Pairs with squared Hellinger distance above this never "
        "associate (a different-looking object).",
    )
    appearance_rate: float = param(
        0.1, lo=0.0, hi=1.0, doc="Rate of the running mean of a track's descriptor."
    )
    confirm_hits: int = param(3, lo=1, hi=50, doc="M of M-of-N confirmation.")
    confirm_window: int = param(5, lo=1, hi=64, doc="N of M-of-N confirmation, steps.")
    max_coast_s: float = param(
        3.0, unit="s", lo=0.1, hi=120.0, doc="Delete a track not updated for this long."
    )
    subject_max_coast_s: float = param(
        12.0, unit="s", lo=0.1, hi=600.0, doc="The subject's track survives longer, for re-id."
    )
    max_pos_sigma_m: float = param(
        25.0, unit="m", lo=1.0, hi=1000.0, doc="Delete a track whose position σ grows past this."
    )
    init_vel_sigma_m_s: float = param(
        4.0, unit="m/s", lo=0.1, hi=100.0, doc="Horizontal velocity σ of a new track."
    )
    init_vert_vel_sigma_m_s: float = param(
        0.5, unit="m/s", lo=0.01, hi=100.0, doc="Vertical velocity σ of a new track."
    )
    birth_exclusion_prob: float = param(
        0.9,
        lo=0.0,
        hi=0.999999,
        doc="No birth from an observation inside this χ²₃ "
        "region of a confirmed track's prediction.",
    )
    merge_prob: float = param(
        0.5,
        lo=0.0,
        hi=0.999,
        doc="Two tracks whose positions are this close (χ²₃ of the "
        "difference, both updated) are one: fused by covariance "
        "intersection into the older.",
    )
    reid_appearance_gate: float = param(
        0.25,
        lo=0.0,
        hi=1.0,
        doc="Re-identification: a new track takes over the lost subject's identity only if "
        "its appearance distance to the subject's template is at most this (tighter than "
        "appearance_gate: on rendered look-alike scenes the same person's distances have "
        "p90 0.15–0.22, a look-alike in the same shirt's median 0.22–0.32).",
    )
    reid_gate_prob: float = param(
        0.9999,
        lo=0.5,
        hi=0.9999999,
        doc="χ²₃ region of the lost subject's prediction in which a "
        "new track may take over the subject's identity.",
    )
    merged_blob: str = param(
        "hold",
        choices=("hold", "widen"),
        doc="An observation that is probably two look-alikes seen as one blob: 'hold' "
        "updates neither track (both keep their predictions and count as seen), "
        "'widen' updates the assigned one with a widened covariance (tracking/merge.py).",
    )
    merge_radius_m: float = param(
        2.0,
        unit="m",
        lo=0.0,
        hi=50.0,
        doc="A blob is taken for two objects only if the unassigned track's prediction "
        "is this close to it (horizontally).",
    )
    min_extent_ratio: float = param(
        0.4,
        lo=0.0,
        hi=1.0,
        doc="Size consistency: an observation whose box spans (its longer side at its "
        "range, m) less than this fraction of a track's usual size does not update that "
        "track, nor births one next to it: a speck of clutter, a sliver of a person "
        "hidden behind something (its small box's σ claims a precision it does not "
        "have; trail-run seed 1: a 4 × 2 px speck pulled the hidden subject's track to a "
        "look-alike). 0: off.",
    )
    max_observations: int = param(
        256,
        lo=1,
        hi=100000,
        doc="Observations used per step; extra ones (nearest a "
        "track first) are dropped and reported.",
    )
    max_tracks: int = param(200, lo=1, hi=100000, doc="Live tracks at most; births stop there.")
    auto_subject: bool = param(
        True, doc="Without an operator's choice, subject_policy chooses the subject."
    )
    subject_policy: str = param(
        "oldest",
        choices=SUBJECT_POLICIES,
        doc="Who is the subject without an operator: oldest (the oldest confirmed track), "
        "centre (the confirmed track detected nearest the image centre when the choice is "
        "made; ties within subject_tie_px are ambiguous and the group is framed), phone "
        "(none until the phone's fixes pick a track through SubjectKeeper.switch_to).",
    )
    subject_tie_px: float = param(
        40.0,
        unit="px",
        lo=0.0,
        hi=10000.0,
        doc="centre policy: candidates this close to the nearest's distance from the image "
        "centre fit equally: the subject is ambiguous.",
    )
