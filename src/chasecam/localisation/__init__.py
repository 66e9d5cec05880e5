"""Detections + camera model + pose → 3-D observations with honest uncertainty (DESIGN §3)."""

from chasecam.localisation.ground import FlatGroundLocaliser, GroundConfig, NoObservation
from chasecam.localisation.pose_buffer import CameraPose, PoseBuffer

__all__ = ["CameraPose", "FlatGroundLocaliser", "GroundConfig", "NoObservation", "PoseBuffer"]
