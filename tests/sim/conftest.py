"""Shared helpers for the world and camera tests (fixtures ``clean`` and ``look_at``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from chasecam.geometry import R_NC_from_gimbal
from chasecam.sim.config import CameraConfig


def _clean(cam: CameraConfig) -> CameraConfig:
    """The same camera without noise, exposure changes or blur, with exact edges."""
    return dataclasses.replace(
        cam, noise_sigma=0.0, exposure_change=0.0, motion_blur=False, raster_edge_px=0.75
    )


def _look_at(
    target_ned_m: np.ndarray, back_m: float = 14.0, up_m: float = 10.0, from_deg: float = 200.0
) -> tuple[np.ndarray, np.ndarray]:
    """A camera pose ``back_m`` away (bearing ``from_deg``) and ``up_m`` above, aimed at it."""
    a = math.radians(from_deg)
    pos = target_ned_m + np.array([back_m * math.cos(a), back_m * math.sin(a), -up_m])
    d = target_ned_m - pos
    yaw = math.atan2(d[1], d[0])
    pitch = math.atan2(-d[2], math.hypot(d[0], d[1]))
    return pos, R_NC_from_gimbal(yaw, pitch)


@pytest.fixture
def clean():
    """Function: the camera config without noise, exposure changes or blur."""
    return _clean


@pytest.fixture
def look_at():
    """Function: a camera pose aimed at a point from behind and above."""
    return _look_at
