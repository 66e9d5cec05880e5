"""What chasecam may do to the aircraft by itself: the deployment config's consent keys.

On a real drone chasecam never arms, takes off or changes the flight mode unless these
allow it (DESIGN §6). By default the pilot arms and climbs and engages chasecam by
switching the flight controller to GUIDED, as selecting FOLLOW engages ArduPilot's own
follow mode; any other mode change yields at once, and switching back re-engages.
"""

from __future__ import annotations

from dataclasses import dataclass

from chasecam.schema import param


@dataclass(frozen=True)
class ConsentConfig:
    """The deployment's consent to autonomous actions."""

    takeoff: bool = param(
        False,
        doc="Switch to GUIDED, arm and take off by itself once the GPS has a 3-D fix (the "
        "simulator's scenarios do; on a real drone only where the pilot has said so).",
    )
    mode_changes: bool = param(
        False,
        doc="Change the flight controller's mode (RTL, LAND) when asked by the operator, "
        "and, in companion.mode fc-follow, write the FOLL_* parameters and switch to FOLLOW.",
    )
    engage_alt_min_m: float = param(
        2.0,
        unit="m",
        lo=0.5,
        hi=100.0,
        doc="GUIDED engages chasecam only once the vehicle is this high above home, "
        "armed and done taking off.",
    )

    def commands(self) -> frozenset[str]:
        """The command kinds the link may send under this consent."""
        out: set[str] = set()
        if self.takeoff:
            out |= {"set_mode", "arm", "takeoff"}
        if self.mode_changes:
            out |= {"set_mode", "rtl", "land", "set_param"}
        return frozenset(out)
