"""Scoring runs from ground truth, and benchmark reports. Never part of the companion."""

from chasecam.bench.scorer import Metrics, Scorer

__all__ = ["Metrics", "Scorer"]
