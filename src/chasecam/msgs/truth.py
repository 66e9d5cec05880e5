"""Ground truth published by the simulator beside its outputs.

Only the scorer, the recorder and debug overlays subscribe to these; no companion stage
may (the import-linter contracts keep it so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs._check import as_array


@dataclass(frozen=True, slots=True)
class ActorTruth:
    """One actor's true state at a time.

    ``centre_ned_m`` is the centre of the actor's body (for a person ~0.9 m above the
    ground), which is the point the camera should frame. ``torso_ned_m`` is the centre of
    the torso (the shirt): the point a colour detector locates and a track estimates.
    """

    actor_id: int
    kind: str
    is_subject: bool
    centre_ned_m: NDArray[np.float64]
    vel_ned_m_s: NDArray[np.float64]
    heading_rad: float
    torso_ned_m: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_ned_m", as_array(self.centre_ned_m, (3,), "centre_ned_m"))
        object.__setattr__(self, "vel_ned_m_s", as_array(self.vel_ned_m_s, (3,), "vel_ned_m_s"))
        if self.torso_ned_m is not None:
            object.__setattr__(self, "torso_ned_m", as_array(self.torso_ned_m, (3,), "torso_ned_m"))


@dataclass(frozen=True, slots=True)
class PixelTruth:
    """Where an actor appears in one frame.

    ``centre_px`` is the projection of the actor's true centre (may lie outside the
    image); ``in_front`` is false when the centre is behind the camera, in which case
    ``centre_px`` is meaningless. ``box_xywh_px`` is the projected extent, clipped to the
    image, empty (zero size) when not visible. ``visible_fraction`` (0–1) is the share of
    the actor's projected silhouette that is seen: inside the frame and not hidden by a
    nearer actor or occluder. ``kind`` is the actor's class (walker, cyclist, car …).
    """

    actor_id: int
    is_subject: bool
    centre_px: NDArray[np.float64]
    in_front: bool
    in_image: bool
    box_xywh_px: NDArray[np.float64]
    visible_fraction: float = 1.0
    kind: str = ""

    def __post_init__(self) -> None:
        if not 0.0 <= self.visible_fraction <= 1.0:
            raise ValueError(f"PixelTruth.visible_fraction: {self.visible_fraction} not in [0, 1]")
        object.__setattr__(
            self, "centre_px", as_array(self.centre_px, (2,), "centre_px", finite=False)
        )
        object.__setattr__(self, "box_xywh_px", as_array(self.box_xywh_px, (4,), "box_xywh_px"))


@dataclass(frozen=True, slots=True)
class FrameTruth:
    """Ground truth for one rendered frame."""

    stamp_s: float
    frame_seq: int
    width_px: int
    height_px: int
    actors: tuple[PixelTruth, ...]


@dataclass(frozen=True, slots=True)
class WorldTruth:
    """The true vehicle and actors at one simulation step."""

    stamp_s: float
    vehicle_pos_ned_m: NDArray[np.float64]
    vehicle_vel_ned_m_s: NDArray[np.float64]
    vehicle_yaw_rad: float
    gimbal_pitch_rad: float
    actors: tuple[ActorTruth, ...]


@dataclass(frozen=True, slots=True)
class SetpointReceived:
    """A guided target exactly as the simulated vehicle decoded it off the wire.

    ``values`` are the raw decoded fields (lat/lon/alt or x/y/z, velocities, yaw);
    ``pos_ned_m`` is the position target converted to local NED, or None for a target
    without a position part. ``finite`` is false if any decoded field was NaN or infinite.
    """

    stamp_s: float
    msg_type: str
    finite: bool
    pos_ned_m: NDArray[np.float64] | None


@dataclass(frozen=True, slots=True)
class BeaconSent:
    """The subject's phone's packets went out at ``stamp_s`` (the truth side: the
    simulator's phone sent them; the radio may still lose them). The identity scorer
    measures from the first how long the chase took to find the subject."""

    stamp_s: float
