"""Typed messages that travel on the bus: frozen, slotted dataclasses with stamps.

Every message carries ``stamp_s`` (seconds on the pipeline's clock). Field names carry
frame and unit (``pos_ned_m``, ``yaw_rad``). Arrays are checked for shape and finiteness
on construction so that a malformed estimate fails where it is made, not downstream.
Truth from the simulator lives in :mod:`chasecam.msgs.truth` and only the scorer, the
recorder and debug overlays read it.
"""

from chasecam.msgs.core import (
    BeaconFix,
    CommandRequest,
    CommandResult,
    Detection,
    DetectionSet,
    Event,
    Frame,
    GimbalCommand,
    GimbalState,
    Observation,
    ObservationSet,
    RangeReading,
    Setpoint,
    SupervisorState,
    Track,
    TrackSet,
    Vantage,
    VehicleState,
)

__all__ = [
    "BeaconFix",
    "RangeReading",
    "CommandRequest",
    "CommandResult",
    "Detection",
    "DetectionSet",
    "ObservationSet",
    "TrackSet",
    "Event",
    "Frame",
    "GimbalCommand",
    "GimbalState",
    "Observation",
    "Setpoint",
    "SupervisorState",
    "Track",
    "Vantage",
    "VehicleState",
]
