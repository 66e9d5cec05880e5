"""The fleet section of a deployment config: who this vehicle is and how to reach peers."""

from __future__ import annotations

from dataclasses import dataclass

from chasecam.schema import ConfigError, param


@dataclass(frozen=True)
class FleetConfig:
    """Several companions on one subject, over Zenoh (off by default: one drone)."""

    enabled: bool = param(False, doc="Join a fleet: share this vehicle's news with peers.")
    vehicle: str = param(
        "", doc="This vehicle's fleet name (letters, digits, - and _); empty: 'sys<sysid>'."
    )
    mode: str = param(
        "peer",
        choices=("peer", "client"),
        doc="peer: talk to the other companions directly; client: through a Zenoh router "
        "(zenohd) given in connect.",
    )
    listen: list[str] = param(
        default_factory=list,
        doc="Zenoh endpoints to listen on, e.g. tcp/0.0.0.0:7447; empty: Zenoh's default.",
    )
    connect: list[str] = param(
        default_factory=list,
        doc="Zenoh endpoints of peers (or the router), e.g. tcp/192.168.1.12:7447.",
    )
    multicast_scouting: bool = param(
        False,
        doc="Find peers by UDP multicast on the local network (off: only the endpoints given).",
    )
    share_hz: float = param(
        10.0, unit="Hz", lo=0.5, hi=50.0, doc="How often this vehicle's news goes out."
    )
    stale_s: float = param(
        2.0,
        unit="s",
        lo=0.1,
        hi=60.0,
        doc="A peer's news older than this when it arrives is ignored (and counted).",
    )
    peer_timeout_s: float = param(
        3.0, unit="s", lo=0.5, hi=60.0, doc="A peer silent this long is reported lost."
    )
    min_separation_m: float = param(
        5.0,
        unit="m",
        lo=1.0,
        hi=500.0,
        doc="Keep at least this far from every peer vehicle, plus 3σ of both positions "
        "and of the peer's drift since its news (planning/separation.py).",
    )
    spread_deg: float = param(
        90.0,
        unit="deg",
        lo=0.0,
        hi=180.0,
        doc="On the cone, keep at least this angle round the subject from every peer "
        "(their cameras' rays then meet at it: what triangulating the subject needs); "
        "0: each keeps its own bearing (planning/separation.py).",
    )

    def __post_init__(self) -> None:
        ok = all(c.isalnum() or c in "-_" for c in self.vehicle)
        if not ok:
            raise ConfigError(
                f"fleet.vehicle: {self.vehicle!r} may hold only letters, digits, - and _ "
                "(it is a Zenoh key segment)"
            )
        if self.mode == "client" and not self.connect:
            raise ConfigError("fleet.mode client needs fleet.connect: the router's endpoint")
