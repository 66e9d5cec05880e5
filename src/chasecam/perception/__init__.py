"""Camera sources and detectors behind one interface (DESIGN §4 perception)."""

from chasecam.perception.base import Detector
from chasecam.perception.colour import ColourBlobDetector, HsvRange, learn_hsv
from chasecam.perception.features import FeatureDetector
from chasecam.perception.fiducial import FiducialDetector
from chasecam.perception.grabber import CameraNode, Grabber
from chasecam.perception.roi import RoiSearch
from chasecam.perception.sources import (
    CameraError,
    CameraSource,
    MjpegHttpSource,
    SimSource,
    open_source,
)
from chasecam.perception.trackers import OpenCvTracker, ReseededTracker

__all__ = [
    "CameraError",
    "CameraNode",
    "CameraSource",
    "ColourBlobDetector",
    "Detector",
    "FeatureDetector",
    "FiducialDetector",
    "Grabber",
    "HsvRange",
    "MjpegHttpSource",
    "OpenCvTracker",
    "ReseededTracker",
    "RoiSearch",
    "SimSource",
    "learn_hsv",
    "open_source",
]
