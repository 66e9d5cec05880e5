"""Where to be: the vantage point, camera framing, and the safety envelope (DESIGN §4, §6)."""

from chasecam.planning.envelope import Envelope, EnvelopeConfig
from chasecam.planning.vantage import (
    ChaseConfig,
    cone_vantage,
    framing,
    predict_on_ground,
    vantage_velocity,
)

__all__ = [
    "ChaseConfig",
    "Envelope",
    "EnvelopeConfig",
    "cone_vantage",
    "framing",
    "predict_on_ground",
    "vantage_velocity",
]
