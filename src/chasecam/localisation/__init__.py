"""Detections + camera model + pose → 3-D observations with honest uncertainty (DESIGN §3).

Also beacon GPS fixes and rangefinder returns as observations, and triangulation of
bearings from two or more poses without any ground model.
"""

from chasecam.localisation.ground import (
    GroundConfig,
    GroundLocaliser,
    NoObservation,
    Terrain,
)
from chasecam.localisation.pose_buffer import CameraPose, PoseBuffer

__all__ = [
    "CameraPose",
    "GroundConfig",
    "GroundLocaliser",
    "NoObservation",
    "PoseBuffer",
    "Terrain",
]
