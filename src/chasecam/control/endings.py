"""How a chase ends: the lost subject's final action, and the low battery.

Lost subject (after the supervisor's coast, point-at-the-prediction and search): once the
subject has not been seen for ``lost_action_s`` (since its track was last updated), the
chase ends with ``lost_action``:

- ``hold``: stop searching, hover where the vehicle is, camera toward the last
  prediction; a subject seen again is followed again;
- ``rtl`` / ``land``: a mode change (RTL 6, LAND 9), asked for only with
  ``consent.mode_changes``; without it the vehicle holds and the reason says why.

Low battery: when the flight controller reports ``battery_end_pct`` remaining or less
(SYS_STATUS / BATTERY_STATUS battery_remaining), or a voltage below ``battery_end_volt``,
for ``battery_end_s`` (a sag under load is not the end), the chase ends with
``battery_action`` — set above the flight controller's own BATT_LOW_VOLT / BATT_LOW_MAH
so chasecam brings the vehicle back (or down) before ArduPilot's failsafe has to. A
battery ending latches: the chase does not resume (re-engaged by the pilot, it holds; the
mode change is asked for once).

:class:`Endings` only decides; the supervisor carries the decision out (its ENDED state)
and says it out loud (an Event and its state's reason, which goes to the ground station
as a STATUSTEXT).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from chasecam.control.consent import ConsentConfig
from chasecam.msgs import VehicleState
from chasecam.planning import ChaseConfig

MODE_RTL = 6
MODE_LAND = 9
_MODES = {"rtl": (MODE_RTL, "RTL"), "land": (MODE_LAND, "LAND")}


@dataclass(frozen=True)
class Ending:
    """A decision to end the chase.

    ``cause`` is ``lost`` or ``battery``; ``mode`` the flight mode to ask for (None: hold);
    ``mode_name`` its name; ``why`` the sentence to say.
    """

    cause: str
    action: str
    mode: int | None
    mode_name: str
    why: str


class Endings:
    """Decides when the chase ends and how.

    Parameters
    ----------
    chase : ChaseConfig
        ``lost_action``, ``lost_action_s``, ``battery_*``.
    consent : ConsentConfig
        ``mode_changes`` allows RTL and LAND.
    """

    def __init__(self, chase: ChaseConfig, consent: ConsentConfig) -> None:
        self.chase = chase
        self.consent = consent
        self._low_since: float | None = None
        self.battery_low = False  # latched once the battery ending fired
        self.battery_text = ""
        self._battery_asked = False  # the mode change is asked for once only

    def on_vehicle(self, v: VehicleState, now_s: float) -> None:
        """Watch the battery in every vehicle state."""
        c = self.chase
        pct, volt = v.battery_remaining_pct, v.battery_voltage_v
        low_pct = c.battery_end_pct > 0.0 and 0.0 <= pct <= c.battery_end_pct
        low_v = c.battery_end_volt > 0.0 and math.isfinite(volt) and 0.0 < volt < c.battery_end_volt
        if not (low_pct or low_v):
            self._low_since = None
            return
        if self._low_since is None:
            self._low_since = now_s
        if not self.battery_low and now_s - self._low_since >= c.battery_end_s:
            self.battery_low = True
            what = f"{pct:.0f} % left" if low_pct else f"{volt:.2f} V"
            self.battery_text = f"battery low ({what})"

    def battery(self) -> Ending | None:
        """The battery ending, once the battery has read low for ``battery_end_s``."""
        if not self.battery_low:
            return None
        if self._battery_asked:
            # the pilot took the vehicle back into GUIDED after our RTL/LAND: do not fight
            # them with the mode again, but do not chase either
            return Ending(
                "battery", "hold", None, "hold", f"{self.battery_text}: chase ended, holding"
            )
        end = self._ending("battery", self.chase.battery_action, self.battery_text)
        self._battery_asked = end.mode is not None
        return end

    def lost(self, last_seen_s: float | None, now_s: float) -> Ending | None:
        """The lost subject's ending, once it has been unseen for ``lost_action_s``."""
        c = self.chase
        if last_seen_s is None or c.lost_action_s <= 0.0:
            return None
        if now_s - last_seen_s < c.lost_action_s:
            return None
        return self._ending("lost", c.lost_action, f"subject lost for {now_s - last_seen_s:.0f} s")

    def _ending(self, cause: str, action: str, what: str) -> Ending:
        if action == "hold":
            return Ending(cause, "hold", None, "hold", f"{what}: chase ended, holding")
        mode, name = _MODES[action]
        if not self.consent.mode_changes:
            return Ending(
                cause,
                "hold",
                None,
                "hold",
                f"{what}: chase ended, holding ({name} needs consent.mode_changes)",
            )
        return Ending(cause, action, mode, name, f"{what}: chase ended, asking for {name}")
