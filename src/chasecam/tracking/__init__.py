"""Tracks: 6-state (position, velocity) estimates with full covariance (DESIGN §3)."""

from chasecam.tracking.kalman import ConstantVelocity, kalman_update
from chasecam.tracking.single import SingleTargetTracker, TrackerConfig

__all__ = ["ConstantVelocity", "SingleTargetTracker", "TrackerConfig", "kalman_update"]
