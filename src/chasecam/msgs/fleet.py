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
    """

    vehicle: str
    stamp_s: float
    vehicle_pos_ned_m: NDArray[np.float64]
    vehicle_vel_ned_m_s: NDArray[np.float64]
    vehicle_pos_sigma_m: float
    state: str
    subject: Track | None = None
    sees_subject: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "vehicle_pos_ned_m", as_array(self.vehicle_pos_ned_m, (3,), "vehicle_pos_ned_m")
        )
        object.__setattr__(
            self,
            "vehicle_vel_ned_m_s",
            as_array(self.vehicle_vel_ned_m_s, (3,), "vehicle_vel_ned_m_s"),
        )
