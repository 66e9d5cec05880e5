"""The bus's topic names and types: the pipeline's wiring diagram in one place (DESIGN §1)."""

from __future__ import annotations

from chasecam.bus import Topic
from chasecam.msgs.core import (
    BeaconFix,
    CommandRequest,
    CommandResult,
    DetectionSet,
    Event,
    Frame,
    GimbalCommand,
    GimbalState,
    ObservationSet,
    Setpoint,
    SupervisorState,
    TrackSet,
    Vantage,
    VehicleState,
)
from chasecam.msgs.fence import FcFence
from chasecam.msgs.fleet import PeerState
from chasecam.msgs.truth import BeaconSent, FrameTruth, SetpointReceived, WorldTruth

FRAME = Topic("camera/frame", Frame)
VEHICLE_STATE = Topic("vehicle/state", VehicleState)
GIMBAL_STATE = Topic("vehicle/gimbal", GimbalState)
DETECTIONS = Topic("perception/detections", DetectionSet)
OBSERVATIONS = Topic("localisation/observations", ObservationSet)
TRACKS = Topic("tracking/tracks", TrackSet)
VANTAGE = Topic("planning/vantage", Vantage)
SETPOINT = Topic("control/setpoint", Setpoint)
GIMBAL_COMMAND = Topic("control/gimbal", GimbalCommand)
COMMAND_REQUEST = Topic("control/command", CommandRequest)
COMMAND_RESULT = Topic("link/command_result", CommandResult)
SUPERVISOR = Topic("control/supervisor", SupervisorState)
EVENT = Topic("events", Event)
# The subject's own GPS (its phone, over MAVLink from its own system id).
BEACON = Topic("sensors/beacon", BeaconFix)
# The flight controller's fence, read once over the mission protocol (link/fence.py).
FC_FENCE = Topic("link/fence", FcFence)
# A fleet peer's news, in this vehicle's frame and clock (chasecam.fleet).
FLEET_PEER = Topic("fleet/peer", PeerState)

# Ground truth from the simulator: for the scorer, recorder and debug overlays only.
TRUTH_WORLD = Topic("truth/world", WorldTruth)
TRUTH_FRAME = Topic("truth/frame", FrameTruth)
TRUTH_SETPOINT_RX = Topic("truth/setpoint_received", SetpointReceived)
TRUTH_BEACON_SENT = Topic("truth/beacon_sent", BeaconSent)
