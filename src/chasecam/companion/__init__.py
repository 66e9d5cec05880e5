"""The companion computer's program: the pipeline wired from the stages, its config, and
the live runner behind ``chasecam fly`` (transport, real clock, camera grabber)."""

from chasecam.companion.config import CompanionConfig
from chasecam.companion.pipeline import Companion

__all__ = ["Companion", "CompanionConfig"]
