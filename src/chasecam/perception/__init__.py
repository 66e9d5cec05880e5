"""Camera sources and detectors behind one interface (DESIGN §4 perception)."""

from chasecam.perception.base import Detector
from chasecam.perception.colour import ColourBlobDetector, HsvRange

__all__ = ["ColourBlobDetector", "Detector", "HsvRange"]
