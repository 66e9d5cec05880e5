"""Where to be: the vantage point, camera framing, and the safety envelope (DESIGN §4, §6)."""

from chasecam.planning.envelope import Envelope, EnvelopeConfig
from chasecam.planning.vantage import ChaseConfig, cone_vantage, framing

__all__ = ["ChaseConfig", "Envelope", "EnvelopeConfig", "cone_vantage", "framing"]
