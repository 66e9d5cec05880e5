"""The detector interface."""

from __future__ import annotations

from typing import Protocol

from chasecam.msgs import DetectionSet, Frame


class Detector(Protocol):
    """Finds candidate subjects in a frame. Pure: no clock, no I/O."""

    name: str

    def detect(self, frame: Frame) -> DetectionSet:
        """All detections in ``frame`` (possibly none)."""
        ...
