"""The GPS follow-me baselines: ``beacon`` and ``fc-follow`` (issue #16).

Both follow the subject's phone, not the camera; they are what chasecam is measured
against, so each is the follow-me a user of ArduPilot gets, not a weaker one.

- :class:`BeaconFollow` (``companion.mode: beacon``): the companion runs ArduPilot 4.5's
  AP_Follow + ModeFollow law itself (:mod:`chasecam.follow_law`, the very functions the
  simulated vehicle's FOLLOW runs) on the phone's fixes — every fix, ungated, as
  AP_Follow takes them — and sends the resulting velocity as GUIDED velocity targets
  (the guided velocity controller ModeFollow flies), with the yaw of FOLL_YAW_BEHAVE 1
  (face the lead) and the gimbal pitched at the projected fix. No estimate (no fix for
  3 s, or one farther than FOLL_DIST_MAX) → a zero velocity: the vehicle stops and holds,
  as ModeFollow does.
- :class:`FcFollow` (``companion.mode: fc-follow``): chasecam writes the FOLL_*
  parameters (each checked against its PARAM_VALUE echo), switches the flight controller
  to FOLLOW and then only watches: no setpoints, no gimbal commands (FOLL_OPTIONS bit 0
  has the mount follow the lead). Writing parameters and changing the mode need
  ``consent.mode_changes``; without it chasecam holds in GUIDED and says what to set.

Standoff (both): the chase's cone offset, fixed in NED when the chase engages — the
vantage at ``chase.altitude_m`` on the cone above the phone's fix, on the bearing the
vehicle is on — as FOLL_OFS_X/Y/Z (FOLL_OFS_TYPE 0). That is what a follow-me user who
sets the offsets of the shot they want gets, and it makes the standoff comparable
between the modes; FOLL_OFS_* left at zero would capture wherever the take-off left
the vehicle instead.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from chasecam.follow_law import OPTION_MOUNT_FOLLOW_ON_ENTER, FollowParams, LeadTracker
from chasecam.msgs import CommandRequest, CommandResult, Event, Setpoint
from chasecam.planning import ChaseConfig, cone_vantage, framing
from chasecam.planning.vantage import GroundFn

if TYPE_CHECKING:
    from chasecam.control.supervisor import Supervisor
    from chasecam.msgs import VehicleState

GUIDED, FOLLOW = 4, 23
LOOKAHEAD_S = 3.0  # GUID_TIMEOUT: how far a velocity target carries the vehicle unattended
RETRY_S = 2.0


def cone_offset(
    lead_ned_m: NDArray[np.float64],
    vehicle_ned_m: NDArray[np.float64],
    chase: ChaseConfig,
    ground_fn: GroundFn | None,
) -> NDArray[np.float64]:
    """The chase's vantage of ``lead_ned_m`` minus the lead (NED m): FOLL_OFS_X/Y/Z."""
    lead = np.asarray(lead_ned_m, float)
    return cone_vantage(lead, vehicle_ned_m, chase, ground_fn) - lead


def send_velocity(
    sup: Supervisor, v: VehicleState, vel: NDArray[np.float64], yaw: float, now_s: float
) -> None:
    """A velocity-only target, projected ``LOOKAHEAD_S`` ahead and kept in the envelope
    (DESIGN §6): a velocity that would leave it is cut to the one that ends at its edge."""
    pos = np.asarray(v.pos_ned_m, float)
    vel = np.asarray(vel, float)
    ahead = pos + vel * LOOKAHEAD_S
    safe = sup.envelope.clamp(ahead)
    if safe is None or not np.all(np.isfinite(vel)) or not math.isfinite(yaw):
        here = sup.envelope.clamp(pos)
        if here is None:
            return
        safe, vel, yaw = here, np.zeros(3), v.yaw_rad
    elif not np.allclose(safe, ahead, atol=0.01):
        vel = (safe - pos) / LOOKAHEAD_S
    sup._emit(Setpoint(now_s, safe, yaw, vel, None, True))


class BeaconFollow:
    """``beacon`` mode: AP_Follow + ModeFollow on the phone's fixes, in the companion.

    Parameters
    ----------
    chase : ChaseConfig
        The shot (altitude, cone) that sets the offset; the control rate.
    ground_fn : callable, optional
        Terrain height above home (up, m) at (north, east).
    params : FollowParams, optional
        FOLL_* and limits (default: ArduPilot 4.5's defaults, no horizontal speed cap).
    """

    name = "beacon"

    def __init__(
        self,
        chase: ChaseConfig,
        ground_fn: GroundFn | None = None,
        params: FollowParams | None = None,
    ) -> None:
        self.chase = chase
        self.ground_fn = ground_fn
        # no horizontal speed cap of its own (0): the companion does not know the flight
        # controller's WPNAV_SPEED, which ModeFollow would cap at; the vehicle's guided
        # velocity controller applies its own limits
        self.params = params or FollowParams(speed_xy_m_s=0.0)
        self.lead = LeadTracker(self.params)
        self._offset_set = False
        self.fixes = 0

    @property
    def own_modes(self) -> frozenset[int]:
        """Flight modes that are chasecam's while engaged."""
        return frozenset({GUIDED})

    def on_fix(
        self,
        pos_ned_m: NDArray[np.float64],
        vel_ned_m_s: NDArray[np.float64] | None,
        heading_rad: float | None,
        now_s: float,
    ) -> None:
        """A phone fix (NED m about home), as received: AP_Follow gates nothing."""
        self.fixes += 1
        self.lead.on_report(now_s, pos_ned_m, vel_ned_m_s, heading_rad)

    def on_command_result(self, r: CommandResult) -> bool:
        """Nothing asked: never consumes a result."""
        del r
        return False

    def run(self, sup: Supervisor, v: VehicleState, now_s: float) -> None:
        """One control step while engaged."""
        if not self._offset_set:
            est = self.lead.estimate(now_s)
            if est is None:
                sup._set("ACQUIRE", "beacon: waiting for the phone's fix", now_s)
                send_velocity(sup, v, np.zeros(3), v.yaw_rad, now_s)
                return
            ofs = cone_offset(est[0], v.pos_ned_m, self.chase, self.ground_fn)
            self.lead.params = dataclasses.replace(self.params, ofs_ned_m=tuple(ofs))
            self.lead.reset_offset()
            self._offset_set = True
        out = self.lead.command(now_s, v.pos_ned_m, 1.0 / self.chase.setpoint_hz)
        if out is None:
            sup._set("LOST", "beacon: no fresh phone fix within 100 m: holding", now_s)
            send_velocity(sup, v, np.zeros(3), v.yaw_rad, now_s)
            return
        vel, yaw, lead = out
        sup._set("FOLLOW", "beacon: following the phone (AP_Follow)", now_s)
        send_velocity(sup, v, vel, v.yaw_rad if yaw is None else yaw, now_s)
        sup._point(framing(v.pos_ned_m, lead)[1], now_s)


class FcFollow:
    """``fc-follow`` mode: FOLL_* written, the flight controller's FOLLOW engaged, watched.

    Parameters
    ----------
    chase : ChaseConfig
        The shot that sets FOLL_OFS_*.
    mode_changes : bool
        ``consent.mode_changes``: without it nothing is written or switched.
    phone_sysid : int
        FOLL_SYSID (the phone's MAVLink system id; 0 the first other sender).
    ground_fn : callable, optional
        Terrain height above home (up, m) at (north, east).
    """

    name = "fc-follow"

    def __init__(
        self,
        chase: ChaseConfig,
        mode_changes: bool,
        phone_sysid: int,
        ground_fn: GroundFn | None = None,
    ) -> None:
        self.chase = chase
        self.mode_changes = mode_changes
        self.phone_sysid = max(phone_sysid, 0)
        self.ground_fn = ground_fn
        self.step = "wait_fix"
        self._fix: tuple[float, NDArray[np.float64]] | None = None
        self._todo: list[tuple[str, float]] = []
        self._awaiting: str | None = None
        self._retry_at = 0.0
        self._hold: NDArray[np.float64] | None = None
        self._said = False
        self._events: list[Event] = []
        self.written: list[str] = []

    @property
    def own_modes(self) -> frozenset[int]:
        """Flight modes that are chasecam's while engaged (FOLLOW once asked for)."""
        # GUIDED stays ours while watching: the pilot who selects it hands the flight back
        # to chasecam, which switches to FOLLOW again; any other mode yields
        return (
            frozenset({GUIDED, FOLLOW}) if self.step in ("switch", "watch") else frozenset({GUIDED})
        )

    def on_fix(
        self,
        pos_ned_m: NDArray[np.float64],
        vel_ned_m_s: NDArray[np.float64] | None,
        heading_rad: float | None,
        now_s: float,
    ) -> None:
        """A phone fix: only the latest is kept (for the offset and the framing meanwhile)."""
        del vel_ned_m_s, heading_rad
        self._fix = (now_s, np.asarray(pos_ned_m, float).copy())

    def parameters(self, offset_ned_m: NDArray[np.float64]) -> list[tuple[str, float]]:
        """The FOLL_* writes, in order (FOLL_ENABLE first: the others exist only then)."""
        o = [float(round(x, 2)) for x in offset_ned_m]
        return [
            ("FOLL_ENABLE", 1.0),
            ("FOLL_SYSID", float(self.phone_sysid)),
            ("FOLL_OFS_TYPE", 0.0),
            ("FOLL_OFS_X", o[0]),
            ("FOLL_OFS_Y", o[1]),
            ("FOLL_OFS_Z", o[2]),
            ("FOLL_YAW_BEHAVE", 1.0),
            ("FOLL_ALT_TYPE", 1.0),
            ("FOLL_OPTIONS", float(OPTION_MOUNT_FOLLOW_ON_ENTER)),
        ]

    def on_command_result(self, r: CommandResult) -> bool:
        """A result of our PARAM_SET or DO_SET_MODE; True when it was ours."""
        if self._awaiting is None or r.kind != self._awaiting:
            return False
        self._awaiting = None
        if not r.accepted:
            self._events.append(
                Event(
                    r.stamp_s,
                    "command_refused",
                    f"fc-follow: {r.kind} refused: {r.text}",
                    "warning",
                )
            )
            return True
        self._retry_at = 0.0
        if r.kind == "set_param":
            self.written.append(self._todo.pop(0)[0])
            if not self._todo:
                self.step = "switch"
        elif r.kind == "set_mode":
            self.step = "watch"
        return True

    def run(self, sup: Supervisor, v: VehicleState, now_s: float) -> None:
        """One control step while engaged."""
        for e in self._events:
            sup._emit(e)
        self._events = []
        if self.step == "watch" and v.custom_mode == GUIDED:
            self.step = "switch"  # back in GUIDED (re-engaged): hand it to FOLLOW again
        if self.step == "watch":
            age = now_s - self._fix[0] if self._fix is not None else math.inf
            why = "fc-follow: the flight controller's FOLLOW flies (chasecam watching)"
            if age > 3.0:
                why = f"fc-follow: FOLLOW holds, no phone fix for {age:.0f} s (chasecam watching)"
            sup._set("FOLLOW", why, now_s)
            return
        if self._hold is None:
            self._hold = np.asarray(v.pos_ned_m, float).copy()
        fix = self._fix
        yaw, pitch = v.yaw_rad, math.radians(self.chase.search_pitch_deg)
        if fix is not None:
            yaw, pitch = framing(v.pos_ned_m, fix[1])
        sup._send_position(self._hold, yaw, now_s)
        sup._point(pitch, now_s)
        if not self.mode_changes:
            why = (
                "fc-follow needs consent.mode_changes: true (to write FOLL_* and switch "
                "to FOLLOW): holding"
            )
            if not self._said:
                sup._emit(Event(now_s, "consent", why, "error"))
                self._said = True
            # the state's reason goes out as STATUSTEXT: 50 characters with "chasecam: "
            sup._set("ACQUIRE", "fc-follow: set consent.mode_changes true", now_s)
            return
        if self.step == "wait_fix":
            if fix is None or now_s - fix[0] > 3.0:
                sup._set("ACQUIRE", "fc-follow: waiting for the phone's fix", now_s)
                return
            self._todo = self.parameters(
                cone_offset(fix[1], v.pos_ned_m, self.chase, self.ground_fn)
            )
            self.step = "params"
        if self._awaiting is not None or now_s < self._retry_at:
            return
        self._retry_at = now_s + RETRY_S
        if self.step == "params":
            name, value = self._todo[0]
            sup._set("ACQUIRE", f"fc-follow: setting {name} = {value:g}", now_s)
            self._awaiting = "set_param"
            sup._emit(CommandRequest(now_s, "set_param", value, name))
        elif self.step == "switch":
            sup._set("ACQUIRE", "fc-follow: switching the flight controller to FOLLOW", now_s)
            self._awaiting = "set_mode"
            sup._emit(CommandRequest(now_s, "set_mode", float(FOLLOW)))
