"""ArduPilot Copter mode numbers (ardupilotmega.xml COPTER_MODE) and their properties."""

from __future__ import annotations

STABILIZE = 0
ALT_HOLD = 2
AUTO = 3
GUIDED = 4
LOITER = 5
RTL = 6
LAND = 9
POSHOLD = 16
BRAKE = 17
SMART_RTL = 21
FOLLOW = 23

NAMES: dict[int, str] = {
    STABILIZE: "STABILIZE",
    ALT_HOLD: "ALT_HOLD",
    POSHOLD: "POSHOLD",
    FOLLOW: "FOLLOW",
    GUIDED: "GUIDED",
    LOITER: "LOITER",
    RTL: "RTL",
    LAND: "LAND",
    BRAKE: "BRAKE",
}
# Modes whose heartbeat carries GUIDED_ENABLED (position-controlled).
POSITION_CONTROLLED = frozenset({AUTO, GUIDED, LOITER, RTL, POSHOLD, BRAKE, SMART_RTL, FOLLOW})
# Modes that refuse to engage without a position estimate.
NEEDS_POSITION = frozenset({AUTO, GUIDED, LOITER, RTL, POSHOLD, BRAKE, SMART_RTL, FOLLOW})
ARMABLE = frozenset({STABILIZE, ALT_HOLD, GUIDED, LOITER, POSHOLD})
