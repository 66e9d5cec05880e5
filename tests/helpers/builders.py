"""Shared builders for tests: vehicle states, supervisors, tracks."""

from __future__ import annotations

import numpy as np

from chasecam.control import ConsentConfig, Supervisor
from chasecam.msgs import Track, TrackSet, VehicleState
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig

GUIDED, LOITER, STABILIZE = 4, 5, 0


def vehicle(
    t: float,
    mode: int = GUIDED,
    alt: float = 0.0,
    armed: bool = False,
    landed: bool = True,
    status: int = 3,
    landed_state: int = 0,
    pos_ne: tuple[float, float] = (0.0, 0.0),
    fix: int = 3,
) -> VehicleState:
    """A vehicle state at ``t`` with the fields the supervisor reads."""
    return VehicleState(
        t,
        t,
        t,
        0.0,
        0.0,
        20.0 + alt,
        np.array([pos_ne[0], pos_ne[1], -alt]),
        np.zeros(3),
        np.eye(3),
        0.0,
        0.0,
        0.0,
        0.01,
        mode,
        armed,
        landed,
        fix,
        system_status=status,
        landed_state=landed_state or (1 if landed else 2),
    )


def flying(t: float, mode: int = GUIDED, alt: float = 12.0, **kw: object) -> VehicleState:
    """Armed, in the air, ``alt`` m above home."""
    return vehicle(t, mode=mode, alt=alt, armed=True, landed=False, **kw)  # type: ignore[arg-type]


def supervisor(consent: ConsentConfig | None = None, **chase: object) -> Supervisor:
    """A supervisor with a 12 m chase inside the default envelope."""
    cfg = ChaseConfig(**{"altitude_m": 12.0, **chase})  # type: ignore[arg-type]
    return Supervisor(cfg, Envelope(EnvelopeConfig()), consent=consent)


def subject_tracks(t: float, n: float = 20.0, e: float = 0.0, track_id: int = 1) -> TrackSet:
    """One confirmed subject track at (n, e) on the ground, still."""
    trk = Track(t, track_id, np.array([n, e, -1.15, 0, 0, 0]), np.eye(6) * 0.1, "confirmed", True)
    return TrackSet(t, (trk,))
