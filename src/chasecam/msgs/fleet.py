"""What the companions of a fleet tell each other (``chasecam.fleet``).

Positions are in the *receiver's* NED frame once on its bus: the fleet link converts a
peer's positions from the peer's home to its own (:mod:`chasecam.fleet.frames`), and its
times from the peer's clock to its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs._check import as_array
from chasecam.msgs.core import Track


@dataclass(frozen=True, slots=True)
class PeerSighting:
    """One camera's bearing to the subject: the thesis's cone (apex, axis, angular
    covariance in the ``basis`` perpendicular to the axis), and the camera position's
    covariance — nothing known along the ray, so no height assumption.

    Attributes
    ----------
    stamp_s : float
        When the frame was taken (receiver's clock once on its bus).
    apex_ned_m : ndarray (3,)
        The camera centre.
    axis : ndarray (3,)
        Unit direction of the bearing.
    ang_cov_rad2 : ndarray (2, 2)
        Angular covariance across the ray (pixel noise and pointing error), rad².
    basis : ndarray (3, 2)
        Orthonormal directions perpendicular to ``axis`` that ``ang_cov_rad2`` refers to.
    apex_cov_ned_m2 : ndarray (3, 3)
        The camera position's covariance.
    """

    stamp_s: float
    apex_ned_m: NDArray[np.float64]
    axis: NDArray[np.float64]
    ang_cov_rad2: NDArray[np.float64]
    basis: NDArray[np.float64]
    apex_cov_ned_m2: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name, shape in (
            ("apex_ned_m", (3,)),
            ("axis", (3,)),
            ("ang_cov_rad2", (2, 2)),
            ("basis", (3, 2)),
            ("apex_cov_ned_m2", (3, 3)),
        ):
            object.__setattr__(self, name, as_array(getattr(self, name), shape, name))


@dataclass(frozen=True, slots=True)
class PeerState:
    """One peer's news: where it is and what it knows of the subject.

    Attributes
    ----------
    vehicle : str
        The peer's fleet name.
    stamp_s : float
        When the peer's estimates hold, on the receiver's clock (s).
    vehicle_pos_ned_m, vehicle_vel_ned_m_s : ndarray, shape (3,)
        The peer vehicle's position and velocity (receiver's NED).
    vehicle_pos_sigma_m : float
        One-sigma horizontal uncertainty of that position (m).
    state : str
        The peer's supervisor state (FOLLOW, LOST, …).
    subject : Track or None
        The peer's subject track (receiver's NED), if it has one.
    sees_subject : bool
        Whether the peer's camera updated that track in its last frame.
    sighting : PeerSighting or None
        The peer camera's last bearing to its subject (for triangulation).
    """

    vehicle: str
    stamp_s: float
    vehicle_pos_ned_m: NDArray[np.float64]
    vehicle_vel_ned_m_s: NDArray[np.float64]
    vehicle_pos_sigma_m: float
    state: str
    subject: Track | None = None
    sees_subject: bool = False
    sighting: PeerSighting | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "vehicle_pos_ned_m", as_array(self.vehicle_pos_ned_m, (3,), "vehicle_pos_ned_m")
        )
        object.__setattr__(
            self,
            "vehicle_vel_ned_m_s",
            as_array(self.vehicle_vel_ned_m_s, (3,), "vehicle_vel_ned_m_s"),
        )
