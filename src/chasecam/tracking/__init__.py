"""Multi-target tracking: 6-state (position, velocity) tracks with full covariance (DESIGN §3).

Gating, global assignment (scipy's Hungarian), M-of-N birth, deletion, covariance
intersection of duplicates, an appearance cue, and the subject's identity (operator
choice, re-identification after occlusion). See docs/tracking.md.
"""

from chasecam.tracking.config import TrackerConfig
from chasecam.tracking.kalman import kalman_update, kalman_update_batch
from chasecam.tracking.models import ConstantAcceleration, ConstantVelocity, make_model
from chasecam.tracking.single import SingleTargetTracker, SingleTrackerConfig
from chasecam.tracking.tracker import MultiTargetTracker, StepReport

__all__ = [
    "ConstantAcceleration",
    "ConstantVelocity",
    "MultiTargetTracker",
    "SingleTargetTracker",
    "SingleTrackerConfig",
    "StepReport",
    "TrackerConfig",
    "kalman_update",
    "kalman_update_batch",
    "make_model",
]
